"""Where our FMUs are built and found, per FMI version (no FMU is built here: the command line
reads these before it imports the builders)."""

from __future__ import annotations

import os
from pathlib import Path


def default_fmu_dir() -> Path:
    """Where our FMUs are built and found when no folder is named: ``$FUZZYSLIP_FMU_DIR``, else
    ``$XDG_CACHE_HOME/fuzzyslip/fmus`` (``~/.cache/fuzzyslip/fmus``): one place, whatever the
    current folder."""
    if os.environ.get("FUZZYSLIP_FMU_DIR"):
        return Path(os.environ["FUZZYSLIP_FMU_DIR"])
    cache = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(cache) / "fuzzyslip" / "fmus"


DEFAULT_FMU_DIR = default_fmu_dir()

FMI_VERSIONS = (2, 3)


def versioned_fmu_dir(fmu_dir: Path | str, fmi_version: int) -> Path:
    """Where a run finds our FMUs of FMI ``fmi_version``: ``fmu_dir`` (2.0), ``fmu_dir/fmi3`` (3.0)."""
    return Path(fmu_dir) if fmi_version == 2 else Path(fmu_dir) / f"fmi{fmi_version}"
