"""What our builders add to a modelDescription.xml (units with their SI definitions, the
initial unknowns: pythonfmu's and our native builder's descriptions alike), and the check
every FMU we build passes before it is published (fmpy's ``validate_fmu``)."""

from __future__ import annotations

import re
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from fmpy import read_model_description
from fmpy.validation import validate_fmu

from ..cosim.errors import FuzzyslipError
from ..cosim.units import UnitError, resolve_unit


def description_root(fmi_version: int, name: str, token: str, description: str, tool: str, **attributes) -> ET.Element:
    """The ``<fmiModelDescription>`` element of one of our FMUs of FMI ``fmi_version`` (2 or 3):
    ``token`` is FMI 2.0's guid or FMI 3.0's instantiationToken; ``attributes``: more of its own."""
    identity = (
        {"fmiVersion": "3.0", "instantiationToken": token} if fmi_version == 3 else {"fmiVersion": "2.0", "guid": token}
    )
    return ET.Element(
        "fmiModelDescription",
        **identity,
        modelName=name,
        description=description,
        generationTool=tool,
        variableNamingConvention="structured",
        author="fuzzyslip",
        license="MIT",
        **attributes,
    )


def unit_definitions(units) -> ET.Element:
    """``<UnitDefinitions>`` for the named units: SI base-unit exponents, factor and offset."""
    definitions = ET.Element("UnitDefinitions")
    for unit in sorted(units):
        si = resolve_unit(unit)
        attributes = {k: str(e) for k, e in si.exponents}
        if si.factor != 1.0:
            attributes["factor"] = repr(si.factor)
        if si.offset != 0.0:
            attributes["offset"] = repr(si.offset)
        ET.SubElement(ET.SubElement(definitions, "Unit", name=unit), "BaseUnit", attributes)
    return definitions


def declare_dependencies(root: ET.Element, dependencies: dict) -> None:
    """Write ``dependencies`` (output name -> the input names it depends on) as the ``dependencies``
    attribute of the outputs' ``Outputs`` and ``InitialUnknowns`` entries of the modelDescription
    ``root`` (FMI 2.0: ScalarVariable indices from 1; FMI 3.0: value references)."""
    fmi3 = root.get("fmiVersion") == "3.0"
    variables = list(root.find("ModelVariables"))
    if fmi3:
        reference = {v.get("name"): v.get("valueReference") for v in variables}
        entries = [e for e in root.find("ModelStructure") if e.tag in ("Output", "InitialUnknown")]
        key = "valueReference"
    else:
        reference = {v.get("name"): str(i + 1) for i, v in enumerate(variables)}
        structure = root.find("ModelStructure")
        entries = [e for tag in ("Outputs", "InitialUnknowns") if (n := structure.find(tag)) is not None for e in n]
        key = "index"
    output_of = {reference[name]: name for name in dependencies}
    for entry in entries:
        name = output_of.get(entry.get(key))
        if name is not None:
            entry.set("dependencies", " ".join(reference[i] for i in dependencies[name]))


def complete_model_description(xml: bytes, units: dict, dependencies: dict | None = None) -> bytes:
    """Add units (``units``: variable name -> unit), unit definitions, initial unknowns and the
    outputs' ``dependencies`` (output name -> input names, :func:`declare_dependencies`) to an
    FMI 2.0 or 3.0 modelDescription.xml."""
    root = ET.fromstring(xml)
    fmi3 = root.get("fmiVersion") == "3.0"
    used_units = ["s"] if fmi3 else []  # FMI 3.0: the independent variable time
    if fmi3:
        reals = [(v.get("name"), v) for v in root.find("ModelVariables") if v.tag == "Float64"]
    else:
        reals = [
            (sv.get("name"), sv.find("Real"))
            for sv in root.find("ModelVariables").findall("ScalarVariable")
            if sv.find("Real") is not None
        ]
    for name, real in reals:
        unit = "s" if fmi3 and real.get("causality") == "independent" else units.get(name, "")
        if unit:
            try:
                resolve_unit(unit)
            except UnitError as exc:
                raise FuzzyslipError(
                    f"variable '{name}': {exc}; give an SI symbol such as m, "
                    f"N.m, rad/s or one pint knows (mm, deg, km/h)"
                ) from None
            real.set("unit", unit)
            if unit not in used_units:
                used_units.append(unit)
    if used_units:  # the schema wants at least one Unit in a UnitDefinitions element
        children = list(root)
        position = next(
            i
            for i, child in enumerate(children)
            if child.tag in ("TypeDefinitions", "LogCategories", "DefaultExperiment", "ModelVariables")
        )
        root.insert(position, unit_definitions(used_units))

    structure = root.find("ModelStructure")
    if fmi3:
        if structure.find("InitialUnknown") is None:
            for output in structure.findall("Output"):
                ET.SubElement(structure, "InitialUnknown", valueReference=output.get("valueReference"))
        if dependencies is not None:
            declare_dependencies(root, dependencies)
        ET.indent(root)
        return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    outputs = structure.find("Outputs")
    if outputs is not None and structure.find("InitialUnknowns") is None:
        initial = ET.SubElement(structure, "InitialUnknowns")
        for unknown in outputs.findall("Unknown"):
            ET.SubElement(initial, "Unknown", index=unknown.get("index"))
    if dependencies is not None:
        declare_dependencies(root, dependencies)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


_INITIAL_UNKNOWNS = re.compile(
    r"ModelStructure/InitialUnknowns does not contain .* Expected \{(.*)\} but was \{(.*)\}\.$"
)


def _alias_false_positive(problem: str, fmu: Path) -> bool:
    """Whether ``problem`` is fmpy's validator wanting FMI 3.0 ``<Alias>`` names among the initial
    unknowns (which are listed by value reference: an alias has its variable's). fmpy 0.3 leaves
    aliases out of the expected outputs but not out of the expected initial unknowns."""
    match = _INITIAL_UNKNOWNS.match(problem)
    if match is None:
        return False
    expected, actual = (set(filter(None, names.split(", "))) for names in match.groups())
    aliases = {v.name for v in read_model_description(str(fmu), validate=False).modelVariables if v.alias}
    return actual <= expected and expected - actual <= aliases


def build_test_fmu(
    name: str,
    skeleton: Path,
    header: tuple,
    source: str,
    description: bytes,
    fmi_version: int,
    out_dir: Path,
    shipped=(),
) -> Path:
    """Compile one of the engine's small test FMUs (a skeleton, a generated header ``(file name,
    text)`` and the model's C ``source``) with gcc, package it with ``description`` and its
    sources (and the ``shipped`` files the skeleton includes), and publish it as
    ``out_dir/<name>.fmu`` (:func:`publish_fmu`: fmpy validates it)."""
    import fmpy

    from ..cosim.c_build import compile_c

    with tempfile.TemporaryDirectory(prefix="fuzzyslip_test_fmu_") as tmp:
        tmp = Path(tmp)
        (tmp / header[0]).write_text(header[1])
        model_source = tmp / f"{name}.c"
        model_source.write_text(source)
        library = compile_c(
            (skeleton, model_source),
            tmp / f"{name}.so",
            name,
            flags=("-Wextra", "-shared", "-fPIC", "-I", str(tmp), "-I", str(skeleton.parent)),
            libraries=("-lm",),
        )
        built = tmp / f"{name}.fmu"
        platform = fmpy.platform_tuple if fmi_version == 3 else fmpy.platform
        with zipfile.ZipFile(built, "w", zipfile.ZIP_DEFLATED) as fmu:
            fmu.writestr("modelDescription.xml", description)
            fmu.write(library, f"binaries/{platform}/{name}.so")
            for path in (skeleton, *shipped, model_source, tmp / header[0]):
                fmu.write(path, f"sources/{path.name}")
        return publish_fmu(built, Path(out_dir) / f"{name}.fmu")


def publish_fmu(built: Path, target: Path) -> Path:
    """Move the FMU ``built`` (in a temporary folder) to ``target``, atomically, once fmpy's
    ``validate_fmu`` (schema and model structure, FMI 2.0 and 3.0) finds nothing wrong with
    it; otherwise a build error naming the first rule broken (an earlier ``target`` stays)."""
    problems = [p for p in validate_fmu(str(built)) if not _alias_false_positive(p, built)]
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise FuzzyslipError(
            f"{target.name}: the built FMU breaks a rule of the FMI standard (fmpy's validate_fmu): {problems[0]}{more}"
        )
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_suffix(".fmu.partial")
    shutil.copyfile(built, partial)
    partial.replace(target)
    return target
