"""Math core of fuzzyslip: plant, trajectory and controllers as plain Python.

Importable without pythonfmu or fmpy. :mod:`fuzzyslip_models.components` adapts the
math to the FMI co-simulation lifecycle; the FMU slaves and the in-process runner both
drive those components.
"""

from importlib import metadata

try:
    __version__ = metadata.version("fuzzyslip")  # the one version: the package metadata
except metadata.PackageNotFoundError:  # the copy inside an FMU, in a Python without fuzzyslip installed
    __version__ = "unknown"
