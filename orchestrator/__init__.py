"""fuzzyslip: co-simulation of an adaptive fuzzy controller for a skid-steered robot with slip.

The orchestrator (this package) loads scenario files, runs them in process on the math
core (:mod:`fuzzyslip_models`) or as FMI 2.0 co-simulation, and computes the paper's
quality indices.
"""
from .errors import FuzzyslipError
from .inprocess import RunResult, run_in_process
from .scenario import Scenario, load_scenario

__version__ = "0.1.0"
__all__ = ["FuzzyslipError", "RunResult", "Scenario", "load_scenario", "run_in_process", "__version__"]
