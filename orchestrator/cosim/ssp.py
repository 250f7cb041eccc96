"""SSP 1.0: export a scenario as an archive other tools open, and run SSP archives.

``export_ssp`` writes ``SystemStructure.ssd`` (validated against the schema fmpy ships),
the FMUs under ``resources/`` and the start values as ``resources/start_values.ssv``
bound to the system. SSP 1.0 has no events, step size or algorithm: we keep them in an
annotation of type ``org.fuzzyslip.scenario`` that other tools ignore and our runner reads.

``scenario_from_ssp`` turns an archive (ours or another tool's) into a Scenario: the
components become FMU instances, connections keep their linear transformations, and the
parameter bindings' values become start values. fmpy reads the SSD and the SSV.
"""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path

from fmpy.ssp.ssd import read_ssd, validate_tree
from lxml import etree

from .archives import checked_xml, open_archive, safe_extract
from .errors import FuzzyslipError, close_match_hint, folder_failure
from .fmu_info import load_model_description
from .scenario import (
    ALGORITHMS,
    DEFAULT_LOOP_BOUND,
    DEFAULT_LOOP_MAX_ITERATIONS,
    DEFAULT_LOOP_TOLERANCE,
    EVENT_ACTIONS,
    FLOAT_TYPES,
    FMU_FILES_ONLY,
    INTEGER_RANGES,
    Catalogue,
    Connection,
    Event,
    InstanceSpec,
    LoggingSpec,
    Scenario,
    check_instance_steps,
    check_time_grid,
)
from .scenario_reader import check_loop_options, check_single_driver
from .units import UNITS

SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
FUZZYSLIP_NS = "https://fuzzyslip.invalid/ssp/1"
ANNOTATION_TYPE = "org.fuzzyslip.scenario"
SSV_PATH = "resources/start_values.ssv"

# SSP 1.0 Component implementation attribute for each of our interfaces
IMPLEMENTATIONS = {"cs": "CoSimulation", "me": "ModelExchange"}


def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


def _type_element(parent, ns, variable, value=None):
    """``ssc:Real unit=..`` (connector) or ``ssv:Real value=..`` (parameter value)."""
    attributes = {}
    if value is not None:
        attributes["value"] = (
            str(value).lower() if isinstance(value, bool) else repr(value) if isinstance(value, float) else str(value)
        )
    kind = ssp_type(variable)
    if kind == "Real" and variable.unit and value is None:
        attributes["unit"] = variable.unit
    return etree.SubElement(parent, _q(ns, kind), attributes)


def ssp_type(variable) -> str:
    """SSP 1.0's type for an FMI 2.0 or 3.0 variable (``Float64`` -> ``Real``, ``UInt8`` -> ``Integer``).

    An Enumeration is written as an ``Integer``: SSP 1.0's ``Enumeration`` names an enumeration
    the SSD would have to declare again, and its values are the FMU's integers either way."""
    if variable.type in FLOAT_TYPES:
        return "Real"
    if variable.type in INTEGER_RANGES:
        return "Integer"
    return variable.type


def export_ssp(scenario: Scenario, out: Path, paths: dict) -> Path:
    """Write ``scenario`` as an SSP 1.0 archive at ``out`` with the FMU files ``paths``
    (instance -> path); returns the path."""
    out = Path(out)
    descriptions = {name: load_model_description(paths[name]) for name in scenario.order}
    variables = {name: {v.name: v for v in md.modelVariables} for name, md in descriptions.items()}

    def variable(inst, name, where):
        if name not in variables[inst]:
            raise FuzzyslipError(
                f"{where}: instance '{inst}' has no variable '{name}'{close_match_hint(name, variables[inst])}"
            )
        return variables[inst][name]

    used: dict[str, dict] = {name: {} for name in scenario.order}
    for c in scenario.connections:
        used[c.source][c.source_variable] = variable(c.source, c.source_variable, f"connection '{c}'")
        used[c.target][c.target_variable] = variable(c.target, c.target_variable, f"connection '{c}'")
    for name, spec in scenario.instances.items():
        for var in spec.start:
            used[name][var] = variable(name, var, f"[instances.{name}.start]")
    for name, used_variables in used.items():
        for var, v in used_variables.items():
            if v.dimensions:  # SSP 1.0's connectors and parameter values are scalars
                raise FuzzyslipError(
                    f"{scenario.source}: '{name}.{var}' is an FMI 3.0 array, which SSP 1.0 cannot connect or "
                    f"parameterize; run the scenario file itself"
                )

    root = etree.Element(
        _q(SSD, "SystemStructureDescription"), nsmap={"ssd": SSD, "ssc": SSC}, version="1.0", name=scenario.name
    )
    system = etree.SubElement(
        root, _q(SSD, "System"), name=scenario.name, description=scenario.description or scenario.name
    )
    bindings = etree.SubElement(system, _q(SSD, "ParameterBindings"))
    etree.SubElement(bindings, _q(SSD, "ParameterBinding"), source=SSV_PATH)
    elements = etree.SubElement(system, _q(SSD, "Elements"))
    units = set()
    for name in scenario.order:
        attributes = {
            "name": name,
            "source": f"resources/{paths[name].name}",
            "type": "application/x-fmu-sharedlibrary",
        }
        interface = scenario.instances[name].interface
        if interface:  # SSP 1.0's choice of an FMU's interface (default "any": the tool picks)
            attributes["implementation"] = IMPLEMENTATIONS[interface]
        component = etree.SubElement(elements, _q(SSD, "Component"), attributes)
        if used[name]:  # the schema wants at least one Connector in a Connectors element
            connectors = etree.SubElement(component, _q(SSD, "Connectors"))
        for var_name, v in used[name].items():
            connector = etree.SubElement(connectors, _q(SSD, "Connector"), name=var_name, kind=v.causality)
            _type_element(connector, SSC, v)
            if ssp_type(v) == "Real" and v.unit:
                units.add(v.unit)
    if scenario.connections:  # the schema wants at least one Connection in a Connections element
        connections = etree.SubElement(system, _q(SSD, "Connections"))
        for c in scenario.connections:
            connection = etree.SubElement(
                connections,
                _q(SSD, "Connection"),
                startElement=c.source,
                startConnector=c.source_variable,
                endElement=c.target,
                endConnector=c.target_variable,
            )
            if c.transformed:
                etree.SubElement(
                    connection, _q(SSC, "LinearTransformation"), factor=repr(c.factor), offset=repr(c.offset)
                )
    if units:
        unit_root = etree.SubElement(root, _q(SSD, "Units"))
        for unit in sorted(units):
            base = UNITS.get(unit)
            if base is None:
                continue
            u = etree.SubElement(unit_root, _q(SSC, "Unit"), name=unit)
            etree.SubElement(u, _q(SSC, "BaseUnit"), {k: str(e) for k, e in base.items()})
    etree.SubElement(
        root, _q(SSD, "DefaultExperiment"), startTime=repr(scenario.start_time), stopTime=repr(scenario.stop_time)
    )
    annotations = etree.SubElement(root, _q(SSD, "Annotations"))
    annotation = etree.SubElement(annotations, _q(SSC, "Annotation"), type=ANNOTATION_TYPE)
    etree.SubElement(
        annotation,
        _q(FUZZYSLIP_NS, "Scenario"),
        nsmap={"fz": FUZZYSLIP_NS},
        json=json.dumps(
            {
                "step": scenario.step,
                "algorithm": scenario.algorithm,
                "order": list(scenario.order),
                "roles": scenario.roles(),
                "report": scenario.report,
                "steps": {name: spec.step for name, spec in scenario.instances.items() if spec.step is not None},
                "events": [e.__dict__ for e in scenario.events],
                # the [run] loop options, under their scenario-file names
                "loops": scenario.loops,
                "loop_tolerance": scenario.loop_tolerance,
                "loop_max_iterations": scenario.loop_max_iterations,
                "loop_bound": scenario.loop_bound,
            }
        ),
    )
    validate_tree(root, "SystemStructureDescription.xsd")

    ssv = etree.Element(_q(SSV, "ParameterSet"), nsmap={"ssv": SSV, "ssc": SSC}, version="1.0", name="start_values")
    parameters = etree.SubElement(ssv, _q(SSV, "Parameters"))
    for name, spec in scenario.instances.items():
        for var, value in spec.start.items():
            kind = ssp_type(variables[name][var])
            low, high = INTEGER_RANGES["Integer"]  # SSP 1.0's Integer is a 32-bit xs:int
            if kind == "Binary" or (kind == "Integer" and not low <= value <= high):
                raise FuzzyslipError(
                    f"{scenario.source}: [instances.{name}.start].{var} = {value!r} has no SSP 1.0 parameter "
                    f"value (its Integer is 32-bit, it has no Binary values); run the scenario file itself"
                )
            parameter = etree.SubElement(parameters, _q(SSV, "Parameter"), name=f"{name}.{var}")
            _type_element(parameter, SSV, variables[name][var], value)
    validate_tree(ssv, "SystemStructureParameterValues.xsd")

    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FuzzyslipError(f"{out}: cannot write the SSP archive ({folder_failure(exc)})") from None
    try:
        archive = zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED)
    except OSError as exc:
        raise FuzzyslipError(f"{out}: cannot write the SSP archive ({exc.strerror})") from None
    with archive:
        archive.writestr(
            "SystemStructure.ssd", etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")
        )
        archive.writestr(SSV_PATH, etree.tostring(ssv, pretty_print=True, xml_declaration=True, encoding="UTF-8"))
        for name in scenario.order:
            archive.write(paths[name], f"resources/{paths[name].name}")
    return out


def _parse_value(parameter):
    if parameter.type == "Real":
        return float(parameter.value)
    if parameter.type in ("Integer", "Enumeration"):
        return int(parameter.value)
    if parameter.type == "Boolean":
        return parameter.value.strip().lower() in ("true", "1")
    return parameter.value


LOOP_KEYS = ("loops", "loop_tolerance", "loop_max_iterations", "loop_bound")


def _loop_options(extra: dict) -> tuple:
    """The annotation's ``[run]`` loop options (the defaults where absent), as read."""
    defaults = ("solve", DEFAULT_LOOP_TOLERANCE, DEFAULT_LOOP_MAX_ITERATIONS, DEFAULT_LOOP_BOUND)
    return tuple(extra.get(key, default) for key, default in zip(LOOP_KEYS, defaults, strict=True))


def _check_annotation(path: Path, extra: dict, names: list, events, start_time: float) -> None:
    """The fuzzyslip annotation's values are of their kinds (an archive is a user's file: its
    annotation may have been edited by hand or damaged); one line naming the archive and the key."""
    where = f"{path}: the fuzzyslip annotation's"
    algorithm = extra.get("algorithm", "jacobi")
    if algorithm not in ALGORITHMS:
        raise FuzzyslipError(f"{where} algorithm {algorithm!r} is not one of {', '.join(ALGORITHMS)}")
    order = extra.get("order", names)
    if not isinstance(order, list) or sorted(map(str, order)) != sorted(names) or len(set(order)) != len(order):
        raise FuzzyslipError(f"{where} order {order!r} is not every component once ({', '.join(names)})")
    for role, instance in extra.get("roles", {}).items():
        if instance not in names:
            raise FuzzyslipError(f"{where} role {role!r} names no component ({instance!r})")
    for name, step in extra.get("steps", {}).items():
        if name not in names or isinstance(step, bool) or not isinstance(step, int | float) or not step > 0:
            raise FuzzyslipError(f"{where} steps[{name!r}] = {step!r} is not a step > 0 of a component")
    options = _loop_options(extra)
    for key, value, kind in zip(LOOP_KEYS, options, (str, int | float, int, int | float)):
        if isinstance(value, bool) or not isinstance(value, kind):
            raise FuzzyslipError(f"{where} {key} = {value!r} is not of its kind")
    mode, tolerance, max_iterations, bound = options
    check_loop_options(mode, tolerance, max_iterations, bound, f"{where} ")
    for i, event in enumerate(events):
        if not (isinstance(event.time, int | float) and math.isfinite(event.time) and event.time >= start_time):
            raise FuzzyslipError(f"{where} events[{i}].time = {event.time!r} is not a time of the run")
        if event.action not in EVENT_ACTIONS or event.instance not in names:
            raise FuzzyslipError(f"{where} events[{i}] ({event.action!r} of {event.instance!r}) does not read")


def _component_fmu(path: Path, folder: Path, element) -> Path:
    """The extracted FMU of an SSD component: inside the archive, and readable (an error names
    the archive and the member, not the temporary folder it was extracted to)."""
    fmu = (folder / str(element.source)).resolve()
    if not fmu.is_relative_to(folder.resolve()):
        raise FuzzyslipError(f"{path}: component '{element.name}' names {element.source!r}, outside the archive")
    member = fmu.relative_to(folder.resolve()).as_posix()
    try:
        load_model_description(fmu)
    except FuzzyslipError as exc:
        message = str(exc).replace(f"{fmu}: ", "", 1).replace(str(fmu), member)
        raise FuzzyslipError(f"{path}: {member} (component '{element.name}'): {message}") from None
    return fmu


def _finite_number(path: Path, text: str, where: str) -> float:
    """``text`` as a finite float, or a one-line error naming the archive and ``where``."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise FuzzyslipError(f"{path}: {where} = {text!r} is not a finite number")
    return value


def _time_attribute(path: Path, experiment, name: str, default):
    """A DefaultExperiment time attribute as a finite float (``default`` if absent)."""
    text = experiment.get(name) if experiment is not None else None
    if not text:
        return default
    return _finite_number(path, text, f"DefaultExperiment {name}")


def _linear_transformations(path: Path, root) -> dict:
    """(start element, start connector, end element, end connector) -> (factor, offset) of each
    connection's ``LinearTransformation``. Read here: the standard puts the element in the
    SystemStructureCommon namespace (``ssc:``), where fmpy's reader (which looks for ``ssd:``) does
    not see it (an ``ssd:`` one is refused by the schema validation before)."""
    found = {}
    for c in root.iterfind(f"{{{SSD}}}System/{{{SSD}}}Connections/{{{SSD}}}Connection"):
        t = c.find(f"{{{SSC}}}LinearTransformation")
        if t is None:
            continue
        key = (c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
        where = f"connection {key[0]}.{key[1]} -> {key[2]}.{key[3]}: LinearTransformation"
        found[key] = (
            _finite_number(path, t.get("factor", "1.0"), f"{where} factor"),
            _finite_number(path, t.get("offset", "0.0"), f"{where} offset"),
        )
    return found


def scenario_from_ssp(
    path: Path,
    extract_root: Path,
    step: float | None = None,
    stop_time: float | None = None,
    catalogue: Catalogue = FMU_FILES_ONLY,
) -> Scenario:
    """A Scenario running the SSP archive at ``path`` (extracted into ``extract_root``);
    the roles and ``[report]`` table our annotation carries are kept if ``catalogue`` has them."""
    path = Path(path)
    with open_archive(path, "SystemStructure.ssd", "SSP archive") as archive:
        root = checked_xml(archive, path, "SystemStructure.ssd")
    try:
        ssd = read_ssd(str(path), validate=True)
    except Exception as exc:  # fmpy raises bare Exceptions with the schema errors
        first = str(exc).strip().splitlines()
        raise FuzzyslipError(
            f"{path}: invalid SystemStructure.ssd ({first[-1] if first else type(exc).__name__})"
        ) from None
    folder = safe_extract(path, Path(extract_root) / "ssp")
    system = ssd.system
    annotation = root.find(
        f"{{{SSD}}}Annotations/{{{SSC}}}Annotation[@type='{ANNOTATION_TYPE}']/{{{FUZZYSLIP_NS}}}Scenario"
    )
    try:
        extra = json.loads(annotation.get("json", "{}")) if annotation is not None else {}
    except ValueError as exc:
        raise FuzzyslipError(f"{path}: the fuzzyslip annotation of SystemStructure.ssd is not JSON ({exc})") from None
    if not isinstance(extra, dict):
        raise FuzzyslipError(f"{path}: the fuzzyslip annotation of SystemStructure.ssd is not a JSON object")
    for key in ("roles", "steps", "report"):  # read before the rest is checked
        if not isinstance(extra.get(key, {}), dict):
            raise FuzzyslipError(f"{path}: the fuzzyslip annotation's {key} is not a table")
    experiment = root.find(f"{{{SSD}}}DefaultExperiment")
    start_time = _time_attribute(path, experiment, "startTime", 0.0)
    stop = stop_time if stop_time is not None else _time_attribute(path, experiment, "stopTime", None)
    h = step if step is not None else extra.get("step")
    if h is not None and (isinstance(h, bool) or not isinstance(h, int | float)):
        raise FuzzyslipError(f"{path}: the annotation's step {h!r} is not a number")
    if stop is None or h is None:
        raise FuzzyslipError(
            f"{path}: the archive gives no {'stop time' if stop is None else 'step size'}; pass --stop-time and --step"
        )

    names = [e.name for e in system.elements]
    starts: dict[str, dict] = {name: {} for name in names}
    for binding in system.parameterBindings:
        for parameter_set in binding.parameterValues:
            for parameter in parameter_set.parameters:
                inst, _, var = parameter.name.partition(".")
                if inst not in starts:
                    raise FuzzyslipError(
                        f"{path}: parameter '{parameter.name}' names no component{close_match_hint(inst, starts)}"
                    )
                starts[inst][var] = _parse_value(parameter)
    roles = {role: inst for role, inst in extra.get("roles", {}).items() if role in catalogue.roles}
    # archives written by 0.1 carry paper_case at the top of the annotation
    report = extra.get("report", {"paper_case": extra["paper_case"]} if extra.get("paper_case") else {})
    report = {key: value for key, value in report.items() if key in catalogue.report_keys}
    steps = extra.get("steps", {})
    instances = {}
    for element in system.elements:
        if getattr(element, "source", None) is None:  # fmpy's nested System has no source at all
            raise FuzzyslipError(
                f"{path}: element '{element.name}' is not an FMU component (nested systems "
                f"and signal dictionaries are not supported)"
            )
        role = next((r for r, inst in roles.items() if inst == element.name), None)
        written = root.find(f"{{{SSD}}}System/{{{SSD}}}Elements/{{{SSD}}}Component[@name='{element.name}']")
        implementation = written.get("implementation") if written is not None else None
        interface = next((kind for kind, word in IMPLEMENTATIONS.items() if word == implementation), None)
        instances[element.name] = InstanceSpec(
            element.name,
            None,
            _component_fmu(path, folder, element),
            role,
            starts[element.name],
            step=steps.get(element.name),
            interface=interface,
        )
    transformations = _linear_transformations(path, root)
    connections = []
    for c in system.connections:
        for element in (c.startElement, c.endElement):
            if element not in instances:
                raise FuzzyslipError(
                    f"{path}: connection {c.startElement}.{c.startConnector} -> "
                    f"{c.endElement}.{c.endConnector} names no component '{element}'"
                    f"{close_match_hint(element or '', instances)} (dangling connection)"
                )
        factor, offset = transformations.get(
            (c.startElement, c.startConnector, c.endElement, c.endConnector), (1.0, 0.0)
        )
        connections.append(Connection(c.startElement, c.startConnector, c.endElement, c.endConnector, factor, offset))
    check_single_driver(connections, str(path))
    try:
        events = tuple(Event(**e) for e in extra.get("events", ()))
    except TypeError as exc:
        raise FuzzyslipError(f"{path}: the fuzzyslip annotation's events do not read ({exc})") from None
    order = tuple(extra.get("order", names))
    _check_annotation(path, extra, list(instances), events, start_time)
    check_time_grid(start_time, stop, h, str(path))
    loops, tolerance, max_iterations, bound = _loop_options(extra)
    scenario = Scenario(
        name=ssd.name or path.stem,
        source=path,
        start_time=start_time,
        stop_time=stop,
        step=h,
        algorithm=extra.get("algorithm", "jacobi"),
        order=order,
        instances=instances,
        connections=tuple(connections),
        events=events,
        logging=LoggingSpec(),
        report=report,
        description=system.description or "",
        loops=loops,
        loop_tolerance=float(tolerance),
        loop_max_iterations=max_iterations,
        loop_bound=float(bound),
        catalogue=catalogue,
    )
    check_instance_steps(scenario, str(path))
    return scenario
