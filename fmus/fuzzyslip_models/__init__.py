"""Math core of fuzzyslip: plant, trajectory and controllers as plain Python.

Importable without pythonfmu or fmpy. :mod:`fuzzyslip_models.components` adapts the
math to the FMI co-simulation lifecycle; the FMU slaves and the in-process runner both
drive those components.
"""
__version__ = "0.1.0"
