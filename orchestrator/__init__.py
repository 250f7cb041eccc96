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

from typing import TYPE_CHECKING

from .cosim.errors import FuzzyslipError, RunStopped
from .cosim.lazy import lazy_names

if TYPE_CHECKING:  # the names below are imported on first use (a command line starts quicker)
    from .api.fmus import build, build_fmu, export_ssp
    from .api.result import Result, Signal
    from .api.run import read_log, run
    from .api.scenario import Scenario
    from .api.studies import CalibrationResult, calibrate, compare_plants, sweep
    from .version import __version__

# public name -> the module that defines it, imported when the name is first used
_LAZY = {
    "__version__": ".version",
    **dict.fromkeys(("build", "build_fmu", "export_ssp"), ".api.fmus"),
    **dict.fromkeys(("Result", "Signal"), ".api.result"),
    **dict.fromkeys(("read_log", "run"), ".api.run"),
    "Scenario": ".api.scenario",
    **dict.fromkeys(("CalibrationResult", "calibrate", "compare_plants", "sweep"), ".api.studies"),
}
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


__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())
