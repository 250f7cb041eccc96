"""Studies from Python: sweeps and plant comparisons as DataFrames, calibrations as results."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..cosim.errors import FuzzyslipError
from ..cosim.scenario import Scenario as EngineScenario
from ..models.fmu_dirs import DEFAULT_FMU_DIR
from ..paper.indices import ERROR_NAMES
from .result import import_pandas
from .scenario import Scenario


def sweep(
    design: str | Path | dict,
    *,
    out: str | Path | None = None,
    workers: int | None = None,
    dask: str | None = None,
    resume: bool = False,
    keep_logs: bool = False,
    fmu_dir: str | Path | None = None,
):
    """Run a parameter study (docs/sweeps.md), as ``fuzzyslip sweep`` does, and return its rows.

    Parameters
    ----------
    design : str, Path or dict
        A design file, or its tables as a dict (relative paths in it start from the current folder).
    out : str or Path, optional
        The results folder (default ``out/<design name>``): ``results.csv`` row by row,
        ``summary.md`` and figures. An existing ``results.csv`` is refused unless ``resume``.
    workers, dask
        Local worker processes (default: one per core), or a Dask scheduler address or
        ``"local[:N]"`` (a Dask LocalCluster).
    resume : bool
        Run only the points ``results.csv`` lacks.
    keep_logs : bool
        Keep every point's MCAP log in ``out/logs``.

    Returns
    -------
    pandas.DataFrame
        Every row of ``results.csv`` (this call's and earlier ones'), one per point, in run
        order: the parameters, ``status`` (``"ok"`` or why the point failed) and the indices.
    """
    from ..studies.sweep import design_from_dict, load_design, run_sweep, write_summary

    chosen = design_from_dict(design, Path("design.toml")) if isinstance(design, dict) else load_design(design)
    folder = Path(out) if out is not None else Path("out") / chosen.name
    run_sweep(chosen, folder, workers, dask, resume, keep_logs, Path(fmu_dir) if fmu_dir else None)
    write_summary(chosen, folder)
    return import_pandas("sweep").read_csv(folder / "results.csv").sort_values("run", ignore_index=True)


@dataclass(frozen=True)
class CalibrationResult:
    """What :func:`calibrate` found.

    Attributes
    ----------
    values : dict
        Parameter -> fitted value.
    objective : float
        The objective at the fit (docs/calibration.md).
    indices : list
        The targets' indices at the fit.
    sensitivity : dict
        Parameter -> target index -> d ln(index) / d ln(parameter) at the fit.
    evaluations : int
        Runs done.
    status : str
        ``"ok"``, or why the best evaluation failed.
    out : Path
        The folder with ``calibration.md``, ``history.csv``, the figure and the calibrated scenarios.
    """

    values: dict
    objective: float
    indices: list
    sensitivity: dict
    evaluations: int
    status: str
    out: Path


def calibrate(
    config: str | Path,
    *,
    out: str | Path | None = None,
    workers: int | None = None,
    dask: str | None = None,
    overwrite: bool = False,
) -> CalibrationResult:
    """Fit bounded parameters to quality indices or a reference trajectory (docs/calibration.md),
    as ``fuzzyslip calibrate`` does. ``out`` defaults to ``out/calibrate_<name>``; an earlier
    calibration there is replaced only with ``overwrite``."""
    from ..studies.calibrate import load_calibration, run_calibration

    calibration = load_calibration(config)
    folder = Path(out) if out is not None else Path("out") / f"calibrate_{calibration.name}"
    if (folder / "history.csv").exists() and not overwrite:
        raise FuzzyslipError(
            f"{folder / 'history.csv'}: exists (an earlier calibration); pass overwrite=True "
            f"to replace it, or another out"
        )
    found = run_calibration(calibration, folder, workers, dask)
    return CalibrationResult(
        found["values"],
        found["objective"],
        found["indices"],
        found["sensitivity"],
        found["evaluations"],
        found["status"],
        folder,
    )


def compare_plants(
    scenario: Scenario | str | Path,
    plants,
    *,
    out: str | Path | None = None,
    stop_time: float | None = None,
    workers: int | None = None,
    fmu_dir: str | Path | None = None,
):
    """Run one scenario with several plants in parallel, as ``fuzzyslip compare-plants`` does.

    Parameters
    ----------
    scenario : Scenario, str or Path
        A scenario, a scenario file or a shipped scenario's name (a Scenario is written to
        ``out/<name>.toml`` for the runs).
    plants : sequence of str
        Each one of our plant models or an FMU file, with ``+OURS=THEIRS[:UNIT]`` maps as on the
        command line (docs/plants.md).
    out : str or Path, optional
        The folder of the logs, ``summary.md`` and the overlay figure (default ``out/compare_<name>``).

    Returns
    -------
    pandas.DataFrame
        One row per plant: ``label``, ``plant``, ``log`` and the six indices (``rmse_e_x`` ...
        ``max_e_phi``).
    """
    from ..studies.compare import compare_plants as run_comparison

    name = scenario.name if isinstance(scenario, EngineScenario) else Path(scenario).stem
    folder = Path(out) if out is not None else Path("out") / f"compare_{name}"
    if isinstance(scenario, EngineScenario):
        folder.mkdir(parents=True, exist_ok=True)
        scenario = Scenario._of(scenario).save(folder / f"{name}.toml", overwrite=True)
    _, results = run_comparison(
        Path(scenario), list(plants), folder, Path(fmu_dir or DEFAULT_FMU_DIR), stop_time, workers, report=None
    )
    rows = [
        {
            "label": r["label"],
            "plant": r["plant"],
            "log": r["log"],
            **{f"{kind}_{error}": r["indices"][kind][error] for kind in ("rmse", "max") for error in ERROR_NAMES},
        }
        for r in results
    ]
    return import_pandas("compare_plants").DataFrame(rows)
