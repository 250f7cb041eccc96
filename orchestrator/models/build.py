"""``fuzzyslip build``: package the components as FMI 2.0 co-simulation FMUs.

pythonfmu builds each FMU from a four-line slave script and embeds the math core
(``fuzzyslip_models``) in ``resources/``. pythonfmu 0.7 leaves the modelDescription
incomplete for tool use, so the build completes it: ``unit`` attributes and
``UnitDefinitions`` (SI base-unit exponents), ``InitialUnknowns``, ``canGetAndSetFMUstate``.
An FMU is rebuilt only when a source it is made of changed (a stamp beside it).
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import io
import re
import shutil
import tempfile
import zipfile
from importlib import metadata
from pathlib import Path

import fmpy

# Imported here, before any FMU is loaded: pythonfmu's (and pythonfmu3's) C loader puts each
# FMU's resources folder (with a partial copy of the package, without its binaries) first on
# sys.path, and a later first import would pick that copy and build FMUs without binaries.
from pythonfmu.builder import FmuBuilder
from pythonfmu3 import FmuBuilder as Fmu3Builder

import fuzzyslip_models
from fuzzyslip_models.component import output_dependencies
from fuzzyslip_models.components import COMPONENTS

from ..cosim.errors import FuzzyslipError
from .catalogue import MODEL_NAMES
from .controller import CONTROLLER, composed_sources
from .exit_guard import INNER_NAME as EXIT_GUARD_INNER_NAME
from .exit_guard import build_exit_guard
from .fmu_dirs import DEFAULT_FMU_DIR, FMI_VERSIONS
from .model_description import complete_model_description, publish_fmu
from .mujoco import MUJOCO_DISTRIBUTION, MUJOCO_PLANT, MUJOCO_SOURCES, installed_mujoco_version
from .native import NATIVE_SOURCES, NATIVE_TWINS, build_native_fmu, native_guid

# the models built from C: the twins, the composed controller and MujocoPlant
NATIVE_MODELS = {**NATIVE_TWINS, CONTROLLER.name: CONTROLLER, MUJOCO_PLANT.name: MUJOCO_PLANT}
CORE_DIR = Path(fuzzyslip_models.__file__).parent
SLAVE_DIR = CORE_DIR / "slaves"


def source_digest() -> str:
    """Hash of everything an FMU is made of: the math core, this builder, pythonfmu's version."""
    digest = hashlib.sha256()
    native = [
        *NATIVE_SOURCES,
        *composed_sources(),
        *MUJOCO_SOURCES,
        SHIM_SOURCE,
        *(
            Path(__file__).with_name(name)
            for name in ("native.py", "model_description.py", "exit_guard.py", "mujoco.py")
        ),
    ]
    for path in sorted(CORE_DIR.rglob("*.py")) + [Path(__file__)] + [p for p in native if p.exists()]:
        digest.update(path.relative_to(path.parents[1]).as_posix().encode())
        digest.update(path.read_bytes())
    digest.update(metadata.version("pythonfmu").encode())
    digest.update(f"{MUJOCO_DISTRIBUTION} {installed_mujoco_version()}".encode())
    return digest.hexdigest()


def component_units(model: str) -> dict:
    return {v.name: v.unit for v in COMPONENTS[model].variables}


def component_dependencies(model: str) -> dict:
    """Output -> the inputs it depends on, as the component declares (the ModelStructure's)."""
    component = COMPONENTS[model]
    return output_dependencies(component.variables, component.feedthrough)


SHIM_SOURCE = CORE_DIR / "shim" / "status_shim.c"
SHIM_INNER_NAME = "pythonfmu_export.so"


def build_status_shim(folder: Path) -> Path | None:
    """Compile the status shim (fmus/fuzzyslip_models/shim/status_shim.c), or None without a C compiler."""
    from ..cosim.c_build import c_compiler, compile_c

    if c_compiler() is None or not SHIM_SOURCE.exists():
        return None
    # -z nodelete: the shim's exit handler must outlive a host's dlclose (status_shim.c)
    return compile_c(
        SHIM_SOURCE,
        folder / "status_shim.so",
        "the status shim",
        flags=("-shared", "-fPIC", "-Wl,-z,nodelete"),
        libraries=("-ldl",),
    )


def rewrite_model_description(
    fmu: Path, units: dict, shim: Path | None = None, dependencies=None, fmi_version: int = 2
) -> None:
    """Complete the modelDescription.xml inside a pythonfmu-built ``fmu`` in place (units, and
    the outputs' ``dependencies`` where given: :func:`complete_model_description`).

    With ``shim``, the platform library becomes the shim (FMI 2.0: the status shim, FMI 3.0: the
    exit guard, :mod:`.exit_guard`) and pythonfmu's library moves beside it as
    ``pythonfmu_export.so`` (``pythonfmu3_export.so``; docs/fmus.md).
    """
    buffer = io.BytesIO()
    platform_dir = f"binaries/{fmpy.platform if fmi_version == 2 else fmpy.platform_tuple}/"
    inner_name = SHIM_INNER_NAME if fmi_version == 2 else EXIT_GUARD_INNER_NAME
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as target:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = complete_model_description(data, units, dependencies)
            elif (
                shim is not None
                and item.filename.startswith(platform_dir)
                and item.filename.endswith(fmpy.sharedLibraryExtension)
            ):
                target.writestr(platform_dir + inner_name, data)
                data = shim.read_bytes()
            target.writestr(item, data)
    fmu.write_bytes(buffer.getvalue())


# what of the math core package a pythonfmu FMU does not need: the slave scripts (each FMU
# gets its own) and the C sources of the native twins, the shim and the C host
NOT_IN_PYTHON_FMUS = shutil.ignore_patterns("__pycache__", "*.pyc", "slaves", "native", "shim", "c_host")


# The slave script of an FMI 3.0 FMU: pythonfmu3's loader finds the class by "class X(Fmi3Slave):".
FMI3_SLAVE_SCRIPT = '''"""{model} FMI 3.0 slave: registers the component's variables and delegates (fmi3_slave.py)."""
from fuzzyslip_models.fmi3_slave import ComponentSlave3 as Fmi3Slave


class {model}(Fmi3Slave):
    component = "{model}"
'''


def build_fmu(model: str, out_dir: Path, digest: str, fmi_version: int = 2) -> Path:
    """Build one FMU into ``out_dir`` (atomically replaced) and stamp it with ``digest``:
    FMI 2.0 with pythonfmu and the status shim, or FMI 3.0 with pythonfmu3."""
    target = out_dir / f"{model}.fmu"
    with tempfile.TemporaryDirectory(prefix="fuzzyslip_build_") as tmp:
        tmp = Path(tmp)
        core = tmp / "fuzzyslip_models"
        shutil.copytree(CORE_DIR, core, ignore=NOT_IN_PYTHON_FMUS)
        if fmi_version == 3:
            # the FMU's Python module is named after the script: not <model>, which the FMI 2.0
            # FMU of the model uses, so that both load in one interpreter (sys.modules is shared)
            script = tmp / f"{model}_fmi3.py"
            script.write_text(FMI3_SLAVE_SCRIPT.format(model=model))
            with contextlib.redirect_stdout(io.StringIO()):
                built = Fmu3Builder.build_FMU(
                    script,
                    dest=tmp / "out",
                    project_files=[core],
                    canGetAndSetFMUState=True,
                    canSerializeFMUState=True,
                    canHandleVariableCommunicationStepSize=True,
                    needsExecutionTool=True,
                )
            rewrite_model_description(
                Path(built), component_units(model), build_exit_guard(tmp), component_dependencies(model), 3
            )
        else:
            # pythonfmu prints its progress; keep the CLI's output clean.
            with contextlib.redirect_stdout(io.StringIO()):
                built = FmuBuilder.build_FMU(
                    SLAVE_DIR / f"{model}.py",
                    dest=tmp / "out",
                    project_files=[core],
                    canGetAndSetFMUstate=True,
                    needsExecutionTool=True,
                )
            rewrite_model_description(
                Path(built), component_units(model), build_status_shim(tmp), component_dependencies(model)
            )
        publish_fmu(Path(built), target)
    target.with_suffix(".fmu.stamp").write_text(digest)
    return target


# pythonfmu's C loader finds the slave class by this text (PySlaveInstance.cpp, findClassName)
SLAVE_CLASS_LINE = re.compile(r"^class (\w+)\(\s*Fmi2Slave\s*\)\s*:", re.MULTILINE)


def slave_units(script: Path, class_name: str) -> dict:
    """The ``units()`` a slave class declares (fuzzyslip_models.slave.PlantSlave), else none."""
    spec = importlib.util.spec_from_file_location(f"_fuzzyslip_slave_{class_name}", script)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # the user's code: report what it raised, in one line
        raise FuzzyslipError(f"{script}: importing the slave script failed: {type(exc).__name__}: {exc}") from None
    slave = getattr(module, class_name, None)
    return dict(slave.units()) if hasattr(slave, "units") else {}


def build_slave_fmu(script: Path | str, out_dir: Path | str | None = None, report=None) -> Path:
    """Build any pythonfmu slave script into an FMU with our modelDescription completion.

    Units (from ``signals`` of a :class:`fuzzyslip_models.slave.PlantSlave`) with their
    UnitDefinitions, initial unknowns, the status shim; the math core travels along, so the
    script may import ``fuzzyslip_models``. The FMU is written to ``out_dir`` (default: the
    script's folder) as ``<ClassName>.fmu``.
    """
    script = Path(script)
    if not script.is_file():
        raise FuzzyslipError(f"{script}: slave script not found")
    if script.suffix != ".py":
        raise FuzzyslipError(f"{script}: not a Python slave script (.py)")
    try:
        text = script.read_text()
    except UnicodeDecodeError:
        raise FuzzyslipError(f"{script}: not a Python slave script (not UTF-8 text)") from None
    match = SLAVE_CLASS_LINE.search(text)
    if match is None:
        raise FuzzyslipError(
            f"{script}: has no line 'class <Name>(Fmi2Slave):', which pythonfmu's loader needs "
            f"(import our base as Fmi2Slave: from fuzzyslip_models.slave import PlantSlave as "
            f"Fmi2Slave)"
        )
    class_name = match.group(1)
    units = slave_units(script, class_name)
    from ..cosim.units import UnitError, resolve_unit

    for name, unit in units.items():
        try:
            resolve_unit(unit)
        except UnitError as exc:
            raise FuzzyslipError(
                f"{script}: variable '{name}': {exc}; give an SI symbol such as m, N.m, rad/s "
                f"or one pint knows (mm, deg, km/h)"
            ) from None
    out_dir = Path(out_dir) if out_dir is not None else script.parent
    target = out_dir / f"{class_name}.fmu"
    with tempfile.TemporaryDirectory(prefix="fuzzyslip_build_") as tmp:
        tmp = Path(tmp)
        core = tmp / "fuzzyslip_models"
        shutil.copytree(CORE_DIR, core, ignore=shutil.ignore_patterns("__pycache__", "slaves", "*.pyc"))
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                built = FmuBuilder.build_FMU(
                    script, dest=tmp / "out", project_files=[core], canGetAndSetFMUstate=True, needsExecutionTool=True
                )
        except Exception as exc:  # pythonfmu's builder runs the user's class
            raise FuzzyslipError(f"{script}: pythonfmu could not build it: {type(exc).__name__}: {exc}") from None
        rewrite_model_description(Path(built), units, build_status_shim(tmp))
        existed = target.exists()
        publish_fmu(Path(built), target)
    if report:
        report(f"{'replaced' if existed else 'wrote'} {target} ({len(units)} variables with units)")
    return target


def buildable_models(report=None) -> tuple[str, ...]:
    """Every model whose build needs nothing that is not installed (MujocoPlant needs the
    mujoco-core wheel: without it, ``report`` is told so and the others are built)."""
    if installed_mujoco_version() is not None:
        return MODEL_NAMES
    if report:
        report(
            f"{MUJOCO_PLANT.name}: not built, it needs the {MUJOCO_DISTRIBUTION} wheel "
            "(pip install 'fuzzyslip[mujoco]')"
        )
    return tuple(model for model in MODEL_NAMES if model != MUJOCO_PLANT.name)


def build_fmus(
    out_dir: Path | str = DEFAULT_FMU_DIR,
    models=MODEL_NAMES,
    force: bool = False,
    report=None,
    report_unchanged: bool = False,
    fmi_version: int = 2,
) -> dict[str, Path]:
    """Build the named models' FMUs for FMI ``fmi_version`` (2 or 3) into ``out_dir`` where
    missing or stale; returns name -> path.

    ``report`` (optional callable) receives one line per FMU built (and, with
    ``report_unchanged``, per FMU found up to date).
    """
    out_dir = Path(out_dir)
    if fmi_version not in FMI_VERSIONS:
        raise FuzzyslipError(f"--fmi-version: {fmi_version} is not one of {', '.join(map(str, FMI_VERSIONS))}")
    digest = f"{source_digest()} fmi{fmi_version}"
    paths = {}
    for model in models:
        if model not in MODEL_NAMES:
            raise FuzzyslipError(f"no model named '{model}'; models are {', '.join(MODEL_NAMES)}")
        target = out_dir / f"{model}.fmu"
        stamp = target.with_suffix(".fmu.stamp")
        fresh = target.exists() and stamp.exists() and stamp.read_text() == digest
        if force or not fresh:
            if model in NATIVE_MODELS:
                build_native_fmu(NATIVE_MODELS[model], out_dir, native_guid(model, digest), report, fmi_version)
                target.with_suffix(".fmu.stamp").write_text(digest)
            else:
                build_fmu(model, out_dir, digest, fmi_version)
            if report:
                report(f"built {target}")
        elif report and report_unchanged:
            report(f"up to date {target}")
        paths[model] = target
    return paths
