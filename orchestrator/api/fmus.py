"""Our FMUs from Python: build them, build a slave script of your own, export a scenario as SSP."""

from __future__ import annotations

from pathlib import Path

from ..models.build import build_fmus, build_slave_fmu, buildable_models
from ..models.fmu_dirs import DEFAULT_FMU_DIR, versioned_fmu_dir
from ..paper.run import fmu_paths
from .scenario import Scenario, as_scenario


def build(
    models=None, *, fmu_dir: str | Path | None = None, fmi_version: int = 2, force: bool = False
) -> dict[str, Path]:
    """Build our models' FMUs (``models``: names, default all that can be built here: MujocoPlant
    needs the mujoco-core wheel) for FMI ``fmi_version`` where
    missing or stale (``force``: always), into ``fmu_dir`` (default ``~/.cache/fuzzyslip/fmus``
    or ``$FUZZYSLIP_FMU_DIR``; FMI 3.0 ones into its ``fmi3`` folder); returns name -> FMU path."""
    folder = versioned_fmu_dir(fmu_dir or DEFAULT_FMU_DIR, fmi_version)
    names = tuple(models) if models is not None else buildable_models()
    return build_fmus(folder, names, force, fmi_version=fmi_version)


def build_fmu(script: str | Path, out: str | Path | None = None) -> Path:
    """Build a pythonfmu slave script (your plant, written with
    ``fuzzyslip_models.slave.PlantSlave``) into an FMU with units and the status shim, as
    ``fuzzyslip build-fmu`` does; written to ``out`` (default: the script's folder) as
    ``<ClassName>.fmu``, whose path is returned."""
    return build_slave_fmu(script, out)


def export_ssp(
    scenario: Scenario | str | Path, path: str | Path, *, native: bool = False, fmu_dir: str | Path | None = None
) -> Path:
    """Write ``scenario`` (or a scenario file or shipped name) as an SSP 1.0 archive with its
    FMUs, as ``fuzzyslip export-ssp`` does (``native``: the native C twins inside; events are
    kept in a fuzzyslip annotation, SSP 1.0 has none); returns the archive's path."""
    from ..cosim.ssp import export_ssp as write_archive

    chosen = as_scenario(scenario)
    if native:
        chosen = chosen.with_native()
    return write_archive(chosen, Path(path), fmu_paths(chosen, Path(fmu_dir or DEFAULT_FMU_DIR)))
