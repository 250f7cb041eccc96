"""fuzzyslip: co-simulation of an adaptive fuzzy controller for a skid-steered robot with slip.

The generic co-simulation engine is :mod:`fuzzyslip.cosim` (FMI 2.0 and 3.0, any FMUs);
this package adds the paper's layer on top: our models and roles, the in-process oracle on
the math core (:mod:`fuzzyslip_models`), the plant contract and the quality indices.
"""
from importlib import metadata

from .cosim.errors import FuzzyslipError
from .cosim.scenario import Scenario
from .paper.inprocess import RunResult, run_in_process
from .paper.run import run_fmi
from .paper.scenarios import load_scenario

__version__ = metadata.version("fuzzyslip")
__all__ = ["FuzzyslipError", "RunResult", "Scenario", "load_scenario", "run_fmi", "run_in_process", "__version__"]
