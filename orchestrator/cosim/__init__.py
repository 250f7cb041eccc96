"""fuzzyslip.cosim: a generic FMI 2.0 and 3.0 co-simulation engine on fmpy.

A system (:mod:`.system`: what is connected), algorithms (:mod:`.algorithm`: how it steps), an
execution (:mod:`.execution`: the lifecycle), observers (:mod:`.mcap_log`: read-only) and
manipulators (:mod:`.manipulators`: events), their interfaces (:mod:`.interfaces`); scenarios
(:mod:`.scenario`), the FMU layer (:mod:`.fmu`, :mod:`.fmu_info`), logs (:mod:`.log_reader`,
:mod:`.csv_export`), SSP (:mod:`.ssp`) and executors for studies (:mod:`.executors`). It knows
nothing of the paper.

The names in ``__all__`` are the engine's public surface (docs/orchestrator.md, "The engine
alone"); the modules' other names are internal and may change in any release.
"""

from typing import TYPE_CHECKING

from .errors import EXIT_CODES, FuzzyslipError, RunStopped
from .lazy import lazy_names

if TYPE_CHECKING:  # the names below are imported on first use (a command line starts quicker)
    from .algorithm import ALGORITHMS, Algorithm, GaussSeidel, Jacobi
    from .csv_export import export_csv
    from .execution import RunOptions, RunOutcome, run_system
    from .executors import executor
    from .fmu_info import describe_fmu, load_model_description
    from .interfaces import Manipulator, Observer
    from .log_reader import LogData, read_log, read_log_metadata
    from .manipulators import EventManipulator
    from .mcap_log import LiveView, McapLogger
    from .scenario import Catalogue, Connection, Event, InstanceSpec, LoggingSpec, MapEntry, Scenario
    from .scenario_reader import load_scenario, scenario_from_dict
    from .ssp import export_ssp, scenario_from_ssp
    from .system import System, VariableMap, build_system, resolve_fmu_paths

# public name -> the module that defines it
_LAZY = {
    **dict.fromkeys(("ALGORITHMS", "Algorithm", "GaussSeidel", "Jacobi"), ".algorithm"),
    "export_csv": ".csv_export",
    **dict.fromkeys(("RunOptions", "RunOutcome", "run_system"), ".execution"),
    "executor": ".executors",
    **dict.fromkeys(("describe_fmu", "load_model_description"), ".fmu_info"),
    **dict.fromkeys(("Manipulator", "Observer"), ".interfaces"),
    **dict.fromkeys(("LogData", "read_log", "read_log_metadata"), ".log_reader"),
    "EventManipulator": ".manipulators",
    **dict.fromkeys(("LiveView", "McapLogger"), ".mcap_log"),
    **dict.fromkeys(
        (
            "Catalogue",
            "Connection",
            "Event",
            "InstanceSpec",
            "LoggingSpec",
            "MapEntry",
            "Scenario",
        ),
        ".scenario",
    ),
    **dict.fromkeys(("load_scenario", "scenario_from_dict"), ".scenario_reader"),
    **dict.fromkeys(("export_ssp", "scenario_from_ssp"), ".ssp"),
    **dict.fromkeys(("System", "VariableMap", "build_system", "resolve_fmu_paths"), ".system"),
}

__all__ = [
    "ALGORITHMS",
    "Algorithm",
    "Catalogue",
    "Connection",
    "EXIT_CODES",
    "Event",
    "EventManipulator",
    "FuzzyslipError",
    "GaussSeidel",
    "InstanceSpec",
    "Jacobi",
    "LiveView",
    "LogData",
    "LoggingSpec",
    "Manipulator",
    "MapEntry",
    "McapLogger",
    "Observer",
    "RunOptions",
    "RunOutcome",
    "RunStopped",
    "Scenario",
    "System",
    "VariableMap",
    "build_system",
    "describe_fmu",
    "executor",
    "export_csv",
    "export_ssp",
    "load_model_description",
    "load_scenario",
    "read_log",
    "read_log_metadata",
    "resolve_fmu_paths",
    "run_system",
    "scenario_from_dict",
    "scenario_from_ssp",
]


__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())
