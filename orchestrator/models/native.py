"""Build the native C FMUs, the Python-free twins of our components, with gcc.

Each twin takes its variable table from a header generated here from its Python
component (``fuzzyslip_models.components``), so a twin and its pythonfmu original have the
same names, value references, units, start values and descriptions; the modelDescription
is written from the same table. The twins share one skeleton (``native/component.c``)
with an API per FMI version (``native/fmi2.c``, ``native/fmi3.c``) and have one model file
each (``native/<model>.c``, all inside ``fmus/fuzzyslip_models``). Where the mingw-w64
cross compiler is installed, every twin also carries a win64 DLL.
"""

from __future__ import annotations

import shutil
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

import fmpy
import numpy as np

import fuzzyslip_models
from fuzzyslip_models.component import INPUT, OUTPUT, PARAMETER, output_dependencies
from fuzzyslip_models.components import COMPONENTS

from ..cosim.c_build import WIN64_COMPILER, compile_c, win64_compiler
from ..cosim.errors import FuzzyslipError
from .model_description import declare_dependencies, description_root, publish_fmu, unit_definitions

FMUS_DIR = Path(fuzzyslip_models.__file__).parent  # the C sources ship inside the math core package
SKELETON = FMUS_DIR / "native" / "component.c"
# the FMI API over the skeleton, per FMI version, and the compiler flags that select it
FMI_API = {2: FMUS_DIR / "native" / "fmi2.c", 3: FMUS_DIR / "native" / "fmi3.c"}
# the FMI 3.0 functions no native FMU of ours offers, shared by the twins and the ME test models
FMI3_NOT_OFFERED = FMUS_DIR / "native" / "fmi3_not_offered.h"
FMI_FLAGS = {2: (), 3: ("-DFUZZYSLIP_FMI3",)}
# binaries/<platform> folder names: FMI 2.0's and FMI 3.0's platform tuples
PLATFORMS = {
    2: {"linux": fmpy.platform, "windows": "win64"},
    3: {"linux": fmpy.platform_tuple, "windows": "x86_64-windows"},
}


@dataclass(frozen=True)
class NativeTwin:
    """A native FMU: the Python component it twins, its C sources and its state header.

    Any object with ``name``, ``variables`` (:class:`fuzzyslip_models.component.Variable`),
    ``origin`` (where the table comes from, for the generated header's comment),
    ``sources``, ``model_header``, ``description`` and ``serializable`` builds the same way
    (:func:`build_native_fmu`; e.g. :mod:`fuzzyslip.models.trivial_fmus`).
    """

    name: str
    component: str
    sources: tuple
    model_header: Path | None
    description: str
    serializable: bool
    states: tuple = ()  # Model Exchange too: the outputs that are its continuous states, in C order

    @property
    def variables(self) -> tuple:
        return tuple(COMPONENTS[self.component].variables)

    @property
    def feedthrough(self):
        return COMPONENTS[self.component].feedthrough

    @property
    def origin(self) -> str:
        return f"fuzzyslip_models.components.{self.component}"


NATIVE_TWINS = {
    twin.name: twin
    for twin in (
        NativeTwin(
            "NativePlant",
            "RobotPlant",
            (FMUS_DIR / "native" / "plant.c",),
            FMUS_DIR / "native" / "plant.h",
            "Full slip model (spec plant.md sections 1-5) in C: no Python needed at run time; "
            "co-simulation (its own error-controlled ROS2 integrator) and Model Exchange.",
            True,
            (
                "x",
                "y",
                "phi",
                "v_x",
                "v_y",
                "omega",
                "omega_wheel_left",
                "omega_wheel_right",
                "theta_left",
                "theta_right",
            ),
        ),
        NativeTwin(
            "NativeReferenceTrajectory",
            "ReferenceTrajectory",
            (FMUS_DIR / "native" / "trajectory.c",),
            FMUS_DIR / "native" / "trajectory.h",
            "Reference trajectory in C (paper, straight, circle, figure eight): no Python needed at run time.",
            True,
        ),
        NativeTwin(
            "NativeKinematicController",
            "KinematicController",
            (FMUS_DIR / "native" / "kinematic.c",),
            FMUS_DIR / "native" / "kinematic.h",
            "Kinematic controller (paper eq. 5-6) in C: no Python needed at run time.",
            True,
        ),
        NativeTwin(
            "NativeAdaptiveFuzzyController",
            "AdaptiveFuzzyController",
            (FMUS_DIR / "native" / "fuzzy.c",),
            FMUS_DIR / "native" / "fuzzy.h",
            "Adaptive fuzzy velocity controller (paper eq. 12-35) in C: no Python needed at run time.",
            True,
        ),
    )
}
# the model each of our components has a native twin as
TWIN_OF = {twin.component: twin.name for twin in NATIVE_TWINS.values()}
# everything a native FMU is built from (for the build's source digest)
NATIVE_SOURCES = tuple(
    sorted(
        {path for twin in NATIVE_TWINS.values() for path in twin.sources}
        | {SKELETON, *FMI_API.values()}
        | {twin.model_header for twin in NATIVE_TWINS.values() if twin.model_header}
        | {SKELETON.with_suffix(".h"), FMI3_NOT_OFFERED}
    )
)
GL_POINTS = 16  # Gauss-Legendre nodes of the trajectory quadrature (trajectory.py)


def native_guid(name: str, digest: str) -> str:
    return str(uuid.uuid5(uuid.NAMESPACE_URL, f"fuzzyslip:{name}:{digest}"))


def _bound(value, unbounded: str) -> str:
    """A parameter's range bound as C (``unbounded`` where the table declares none)."""
    return unbounded if value is None else repr(float(value))


def _range(v) -> dict:
    """The FMI ``min``/``max`` attributes of a Real variable with a declared range."""
    bounds = {"min": v.minimum, "max": v.maximum}
    return {key: repr(float(value)) for key, value in bounds.items() if value is not None}


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def generate_header(twin: NativeTwin, guid: str) -> str:
    """``variables.h``: the variable table of the twin's Python component, as C arrays."""
    variables = twin.variables
    n = len(variables)

    def array(ctype, name, values):
        return f"FUZZYSLIP_TABLE {ctype} {name}[{n}] = {{{', '.join(values)}}};"

    def flags(name, test):
        return array("int", name, ["1" if test(v) else "0" for v in variables])

    lines = [
        f"/* generated by fuzzyslip.models.native from {twin.origin} */",
        "#if defined(__GNUC__)  /* every file includes the tables; not every file reads all of them */",
        "#define FUZZYSLIP_TABLE static const __attribute__((unused))",
        "#else",
        "#define FUZZYSLIP_TABLE static const",
        "#endif",
        "#include <math.h> /* HUGE_VAL: no bound */",
        f"#define NVARS {n}",
        f'#define GUID "{guid}"',
        f'#define MODEL_IDENTIFIER "{twin.name}"',
    ]
    lines += [f"#define VR_{v.name} {i}" for i, v in enumerate(variables)]
    lines.append(
        array("double", "START_REAL", [repr(float(v.start)) if v.type_name == "Real" else "0.0" for v in variables])
    )
    lines.append(array("double", "MIN_REAL", [_bound(v.minimum, "-HUGE_VAL") for v in variables]))
    lines.append(array("double", "MAX_REAL", [_bound(v.maximum, "HUGE_VAL") for v in variables]))
    lines.append(array("int", "START_INT", [str(v.start) if v.type_name == "Integer" else "0" for v in variables]))
    lines.append(array("int", "START_BOOL", ["1" if v.type_name == "Boolean" and v.start else "0" for v in variables]))
    lines.append(
        array("char *", "START_STRING", [_c_string(v.start if v.type_name == "String" else "") for v in variables])
    )
    for type_name in ("Real", "Integer", "Boolean", "String"):
        lines.append(flags(f"IS_{type_name.upper()}", lambda v, t=type_name: v.type_name == t))
    lines.append(flags("IS_OUTPUT", lambda v: v.causality == OUTPUT))
    lines.append(flags("IS_PARAMETER", lambda v: v.causality == PARAMETER))
    lines.append(flags("IS_TUNABLE", lambda v: v.causality == PARAMETER and v.tunable))
    lines.append(flags("IS_INPUT", lambda v: v.causality == INPUT))
    lines.append(array("char *", "NAMES", [f'"{v.name}"' for v in variables]))
    if getattr(twin, "component", None) == "ReferenceTrajectory":
        nodes, weights = np.polynomial.legendre.leggauss(GL_POINTS)
        lines.append(f"#define GL_POINTS {GL_POINTS}")
        lines.append(f"FUZZYSLIP_TABLE double GL_NODES[{GL_POINTS}] = {{{', '.join(map(repr, map(float, nodes)))}}};")
        lines.append(
            f"FUZZYSLIP_TABLE double GL_WEIGHTS[{GL_POINTS}] = {{{', '.join(map(repr, map(float, weights)))}}};"
        )
    return "\n".join(lines) + "\n"


def _variability(v) -> str:
    if v.causality == PARAMETER:
        return "tunable" if v.tunable else "fixed"
    return "continuous" if v.type_name == "Real" else "discrete"


def _start_text(v) -> str:
    """A variable's start value as modelDescription.xml writes it."""
    if v.type_name == "Real":
        return repr(float(v.start))
    return ("true" if v.start else "false") if v.type_name == "Boolean" else str(v.start)


def twin_dependencies(twin) -> dict:
    """Output -> the inputs it depends on, as the twin's component (or model) declares its
    ``feedthrough`` (:func:`fuzzyslip_models.component.output_dependencies`)."""
    return output_dependencies(twin.variables, twin.feedthrough)


def model_description(twin: NativeTwin, guid: str, fmi_version: int = 2) -> bytes:
    """The twin's modelDescription.xml for FMI ``fmi_version`` (2 or 3)."""
    if fmi_version == 3:
        return model_description_3(twin, guid)
    root = description_root(2, twin.name, guid, twin.description, "fuzzyslip native_build")
    states = continuous_states(twin)
    if states:
        ET.SubElement(
            root,
            "ModelExchange",
            modelIdentifier=twin.name,
            needsExecutionTool="false",
            completedIntegratorStepNotNeeded="true",
            canGetAndSetFMUstate="true",
            canSerializeFMUstate="true" if twin.serializable else "false",
            canNotUseMemoryManagementFunctions="true",
        )
    ET.SubElement(
        root,
        "CoSimulation",
        modelIdentifier=twin.name,
        needsExecutionTool="false",
        canHandleVariableCommunicationStepSize="true",
        canGetAndSetFMUstate="true",
        canSerializeFMUstate="true" if twin.serializable else "false",
        canNotUseMemoryManagementFunctions="true",
    )
    variables = twin.variables
    units = {v.unit for v in variables if v.type_name == "Real" and v.unit} | {d.unit for d in states}
    root.append(unit_definitions(units))
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime="23.0", stepSize="0.001")
    model_variables = ET.SubElement(root, "ModelVariables")
    outputs = []
    for i, v in enumerate(variables):
        variability = _variability(v)
        sv = ET.SubElement(
            model_variables,
            "ScalarVariable",
            name=v.name,
            valueReference=str(i),
            description=v.description,
            causality=v.causality,
            variability=variability,
        )
        attributes = {}
        if v.causality != OUTPUT:
            attributes["start"] = _start_text(v)
        if v.type_name == "Real" and v.unit:
            attributes["unit"] = v.unit
        if v.type_name == "Real":
            attributes.update(_range(v))
        ET.SubElement(sv, v.type_name, attributes)
        if v.causality == OUTPUT:
            outputs.append(i + 1)
    derivatives = []
    for k, d in enumerate(states):  # after the model's variables: value references NVARS + k
        sv = ET.SubElement(
            model_variables,
            "ScalarVariable",
            name=d.name,
            valueReference=str(len(variables) + k),
            description=d.description,
            causality="local",
            variability="continuous",
        )
        ET.SubElement(sv, "Real", derivative=str(d.state_index + 1), unit=d.unit)
        derivatives.append(len(variables) + k + 1)
    _declare_enumerations(root, twin)
    structure = ET.SubElement(root, "ModelStructure")
    for tag, indices in (
        ("Outputs", outputs),
        ("Derivatives", derivatives),
        ("InitialUnknowns", outputs + derivatives),
    ):
        if indices:
            node = ET.SubElement(structure, tag)
            for index in indices:
                ET.SubElement(node, "Unknown", index=str(index))
    declare_dependencies(root, twin_dependencies(twin))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _declare_enumerations(root: ET.Element, twin) -> None:
    """FMI 2.0: the Integer variables a model names in ``enumerations`` (variable -> {value: item})
    become Enumerations of a declared type each (the C code sees integers, as fmi2GetInteger does)."""
    enumerations = getattr(twin, "enumerations", None) or {}
    if not enumerations:
        return
    types = ET.Element("TypeDefinitions")
    root.insert(list(root).index(root.find("DefaultExperiment")), types)
    for sv in root.find("ModelVariables"):
        items = enumerations.get(sv.get("name"))
        if items is None:
            continue
        name = f"{twin.name}.{sv.get('name')}"
        enum = ET.SubElement(ET.SubElement(types, "SimpleType", name=name), "Enumeration")
        for value, item in sorted(items.items()):
            ET.SubElement(enum, "Item", name=item, value=str(value))
        integer = sv.find("Integer")
        integer.tag = "Enumeration"
        integer.set("declaredType", name)


@dataclass(frozen=True)
class StateDerivative:
    """The derivative variable of continuous state ``state`` (a twin's output, the
    ``state_index``-th of its variables, 0-based: its FMI 2.0 index less one, its value reference)."""

    name: str
    description: str
    unit: str
    state_index: int


def continuous_states(twin) -> list[StateDerivative]:
    """The derivative variables of a twin that offers Model Exchange (none for the others)."""
    names = [v.name for v in twin.variables]
    derivatives = []
    for state in getattr(twin, "states", ()):
        index = names.index(state)
        unit = twin.variables[index].unit
        unit = unit + "2" if unit.endswith("/s") else f"{unit}/s"
        derivatives.append(StateDerivative(f"der({state})", f"time derivative of {state}", unit, index))
    return derivatives


# our components' FMI 2.0 types in FMI 3.0
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


def model_description_3(twin: NativeTwin, token: str) -> bytes:
    """The FMI 3.0 modelDescription.xml of a twin: the same variables (Real -> Float64,
    Integer -> Int32) plus the independent variable ``time`` after them."""
    root = description_root(3, twin.name, token, twin.description, "fuzzyslip native_build")
    states = continuous_states(twin)
    if states:
        ET.SubElement(
            root,
            "ModelExchange",
            modelIdentifier=twin.name,
            needsExecutionTool="false",
            needsCompletedIntegratorStep="false",
            canGetAndSetFMUState="true",
            canSerializeFMUState="true" if twin.serializable else "false",
        )
    ET.SubElement(
        root,
        "CoSimulation",
        modelIdentifier=twin.name,
        needsExecutionTool="false",
        canHandleVariableCommunicationStepSize="true",
        canGetAndSetFMUState="true",
        canSerializeFMUState="true" if twin.serializable else "false",
        hasEventMode="false",
        providesIntermediateUpdate="false",
    )
    variables = twin.variables
    units = {"s"} | {v.unit for v in variables if v.type_name == "Real" and v.unit} | {d.unit for d in states}
    root.append(unit_definitions(units))
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime="23.0", stepSize="0.001")
    model_variables = ET.SubElement(root, "ModelVariables")
    outputs = []
    for i, v in enumerate(variables):
        variability = _variability(v)
        attributes = {
            "name": v.name,
            "valueReference": str(i),
            "description": v.description,
            "causality": v.causality,
            "variability": variability,
        }
        if v.type_name == "Real" and v.unit:
            attributes["unit"] = v.unit
        if v.type_name == "Real":
            attributes.update(_range(v))
        if v.causality != OUTPUT and v.type_name != "String":
            attributes["start"] = _start_text(v)
        element = ET.SubElement(model_variables, FMI3_TYPES[v.type_name], attributes)
        if v.causality != OUTPUT and v.type_name == "String":
            ET.SubElement(element, "Start", value=str(v.start))
        if v.causality == OUTPUT:
            outputs.append(i)
    ET.SubElement(
        model_variables,
        "Float64",
        name="time",
        valueReference=str(len(variables)),
        causality="independent",
        variability="continuous",
        unit="s",
        description="simulation time",
    )
    derivatives = []
    for k, d in enumerate(states):  # after time: value references NVARS + 1 + k
        vr = len(variables) + 1 + k
        ET.SubElement(
            model_variables,
            "Float64",
            name=d.name,
            valueReference=str(vr),
            description=d.description,
            causality="local",
            variability="continuous",
            unit=d.unit,
            derivative=str(d.state_index),
        )
        derivatives.append(vr)
    structure = ET.SubElement(root, "ModelStructure")
    for tag, references in (
        ("Output", outputs),
        ("ContinuousStateDerivative", derivatives),
        ("InitialUnknown", outputs + derivatives),
    ):
        for vr in references:
            ET.SubElement(structure, tag, valueReference=str(vr))
    declare_dependencies(root, twin_dependencies(twin))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def build_native_fmu(twin, out_dir: Path, guid: str, report=None, fmi_version: int = 2) -> Path:
    """Compile a native model (a :class:`NativeTwin` or alike) on the FMI ``fmi_version``
    skeleton and package it as ``out_dir/<name>.fmu``."""
    name = twin.name
    sources = (SKELETON, FMI_API[fmi_version], *twin.sources)
    platforms = PLATFORMS[fmi_version]
    target = out_dir / f"{name}.fmu"
    with tempfile.TemporaryDirectory(prefix="fuzzyslip_native_") as tmp:
        tmp = Path(tmp)
        (tmp / "variables.h").write_text(generate_header(twin, guid))
        if twin.model_header is not None:
            shutil.copyfile(twin.model_header, tmp / "model.h")
        includes = ("-I", str(tmp), "-I", str(SKELETON.parent), *FMI_FLAGS[fmi_version])
        # a composed model (models.controller) writes its headers and compiles its parts itself
        composed = hasattr(twin, "objects")
        if composed:
            twin.prepare(tmp, fmi_version)
        # a model that drives a library (models.mujoco) adds flags and ships the library beside its own
        flags = getattr(twin, "compile_flags", lambda platform: ())
        links = getattr(twin, "link_libraries", lambda platform: ())
        shipped = getattr(twin, "library_files", lambda platform: {})
        library = tmp / "linux" / f"{name}.so"
        library.parent.mkdir()
        parts = twin.objects(tmp, None, fmi_version, "") if composed else []
        compile_c(
            (*sources, *parts),
            library,
            name,
            flags=("-Wextra", "-shared", "-fPIC", *includes, *flags("linux")),
            libraries=("-lm", *links("linux")),
        )
        binaries = {platforms["linux"]: {f"{name}.so": library, **shipped("linux")}}
        for file_name, path in binaries[platforms["linux"]].items():
            if path.parent != library.parent:
                shutil.copyfile(path, library.parent / file_name)
        windows_files, no_windows = {}, None
        if win64_compiler() is None:
            no_windows = f"no {WIN64_COMPILER} on PATH (apt-get install gcc-mingw-w64-x86-64)"
        else:
            try:
                windows_files = shipped("windows")
            except FuzzyslipError as error:  # the library it ships for Windows cannot be had here
                no_windows = str(error)
        if no_windows is None:
            parts = twin.objects(tmp, win64_compiler(), fmi_version, "_win64") if composed else []
            dll = compile_c(
                (*sources, *parts),
                tmp / f"{name}.dll",
                f"{name} (win64)",
                flags=("-Wextra", "-shared", "-static-libgcc", *includes, *flags("windows")),
                libraries=("-lm", *links("windows")),
                compiler=win64_compiler(),
            )
            binaries[platforms["windows"]] = {f"{name}.dll": dll, **windows_files}
        elif report:
            report(f"{name}: linux64 only: {no_windows}")
        resources = twin.resources(library) if hasattr(twin, "resources") else {}
        built = tmp / f"{name}.fmu"
        with zipfile.ZipFile(built, "w", zipfile.ZIP_DEFLATED) as fmu:
            fmu.writestr("modelDescription.xml", model_description(twin, guid, fmi_version))
            for platform, files in binaries.items():
                for file_name, path in files.items():
                    fmu.write(path, f"binaries/{platform}/{file_name}")
            for file_name, data in resources.items():
                fmu.writestr(f"resources/{file_name}", data)
            for source in sources:
                fmu.write(source, f"sources/{source.name}")
            if fmi_version == 3:
                fmu.write(FMI3_NOT_OFFERED, f"sources/{FMI3_NOT_OFFERED.name}")
            if twin.model_header is not None:
                fmu.write(SKELETON.with_suffix(".h"), "sources/component.h")
                fmu.write(twin.model_header, "sources/model.h")
            fmu.write(tmp / "variables.h", "sources/variables.h")
        publish_fmu(built, target)
    return target
