"""Running a scenario from Python and reading a log back: both give a :class:`Result`."""

from __future__ import annotations

import sys
from pathlib import Path

from ..cosim.errors import FuzzyslipError
from ..cosim.execution import default_log_path, numbered_log_path
from ..models.catalogue import model_variables
from ..models.fmu_dirs import DEFAULT_FMU_DIR, FMI_VERSIONS
from ..paper.inprocess import run_in_process
from ..paper.run import run_fmi
from .result import Result, result_of_log, result_of_oracle
from .scenario import Scenario, as_scenario


def run(
    scenario: Scenario | str | Path,
    *,
    log: str | Path | None = None,
    native: bool = False,
    fmi_version: int = 2,
    in_process: bool = False,
    live: int | None = None,
    live_wait: float | None = None,
    realtime: float | None = None,
    fmu_dir: str | Path | None = None,
) -> Result:
    """Run a scenario, as ``fuzzyslip run`` does, and return its :class:`Result`.

    Parameters
    ----------
    scenario : Scenario, str or Path
        A scenario, or a file or shipped scenario name for :meth:`Scenario.load`.
    log : str or Path, optional
        The MCAP log; by default ``out/<name>.mcap``, numbered ``-2``, ``-3`` ... when an earlier
        run's log is there (nothing is replaced unasked; a ``log`` given is replaced).
    native : bool
        Run the native C twin of every instance that has one (:meth:`Scenario.with_native`).
    fmi_version : {2, 3}
        Our models as FMI 2.0 or 3.0 FMUs (FMU files run as they are).
    in_process : bool
        Run the math core directly (the oracle): no FMUs, no log; ``native``, ``log``,
        ``live`` and ``fmi_version`` do not apply.
    live : int, optional
        Also serve the channels over the Foxglove WebSocket protocol on this port (0: a free
        one, printed on stderr) while the run goes.
    live_wait : float, optional
        With ``live``: start when the first client has subscribed, or after this many seconds.
    realtime : float, optional
        Pace the run to the wall clock, this many simulated seconds per second (1: real time).
    fmu_dir : str or Path, optional
        Where our model FMUs are built and found (default ``~/.cache/fuzzyslip/fmus`` or
        ``$FUZZYSLIP_FMU_DIR``).

    Returns
    -------
    Result
        Indices, signals (read back from the log: the indices equal ``fuzzyslip run``'s to the bit).

    Raises
    ------
    FuzzyslipError
        For wrong input (category ``"input"``), a failing FMU (``"fmu"``), and
        :class:`~fuzzyslip.cosim.RunStopped` (``"stopped"``) when an FMU ends the run early.
    """
    scenario = as_scenario(scenario)
    if fmi_version not in FMI_VERSIONS:
        raise FuzzyslipError(f"fmi_version = {fmi_version!r}: must be one of {', '.join(map(str, FMI_VERSIONS))}")
    if in_process:
        given = [
            name
            for name, value in (
                ("native", native),
                ("log", log),
                ("live", live),
                ("live_wait", live_wait),
                ("realtime", realtime),
                ("fmi_version", fmi_version != 2),
            )
            if value not in (None, False)
        ]
        if given:
            raise FuzzyslipError(f"in_process=True loads no FMUs and writes no log: drop {', '.join(given)}")
        oracle = run_in_process(scenario)
        variables = {
            name: {v.name: v for v in model_variables(spec.model)} for name, spec in scenario.instances.items()
        }
        return result_of_oracle(scenario, oracle.times, oracle.signals, oracle.indices, variables)
    if native:
        scenario = scenario.with_native()
    log_path = Path(log) if log is not None else numbered_log_path(default_log_path(scenario))
    if log_path.is_dir():
        raise FuzzyslipError(f"log = {str(log_path)!r}: is a folder; give the log file's path")
    run_fmi(
        scenario,
        log_path,
        Path(fmu_dir) if fmu_dir else DEFAULT_FMU_DIR,
        read_back=False,
        live=live,
        fmi_version=fmi_version,
        on_live=lambda url: print(f"live view: {url}", file=sys.stderr),
        live_wait=live_wait,
        realtime=realtime,
    )
    return result_of_log(log_path, scenario)


def read_log(path: str | Path) -> Result:
    """A log written by a run (``fuzzyslip run``, :func:`run`) as the :class:`Result` of that run:
    its indices (where it has plant and trajectory roles), signals and metadata, each read from
    the file when first asked for (memory follows what is asked, not the run's length). An
    incomplete log (a run killed or stopped early) is read as far as it goes, ``complete`` False."""
    return result_of_log(Path(path))
