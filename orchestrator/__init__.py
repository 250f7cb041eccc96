"""fuzzyslip: co-simulation of an adaptive fuzzy controller for a skid-steered robot with slip.

The public API is the names in ``__all__``, importable from ``fuzzyslip`` (docs/api.md);
everything else is internal and may move in any release. The generic co-simulation engine
:mod:`fuzzyslip.cosim` has its own public surface (its ``__all__``).

Examples
--------
>>> import fuzzyslip
>>> scenario = fuzzyslip.Scenario.load("paper_case1").with_stop_time(1.0)
>>> result = fuzzyslip.run(scenario, native=True)      # doctest: +SKIP
>>> result.indices["rmse"]["e_x"]                      # doctest: +SKIP
"""

from importlib import metadata

from .api.fmus import build, build_fmu, export_ssp
from .api.result import Result, Signal
from .api.run import read_log, run
from .api.scenario import Scenario
from .api.studies import CalibrationResult, calibrate, compare_plants, sweep
from .cosim.errors import FuzzyslipError, RunStopped

__version__ = metadata.version("fuzzyslip")
__all__ = [
    "CalibrationResult",
    "FuzzyslipError",
    "Result",
    "RunStopped",
    "Scenario",
    "Signal",
    "__version__",
    "build",
    "build_fmu",
    "calibrate",
    "compare_plants",
    "export_ssp",
    "read_log",
    "run",
    "sweep",
]
