"""What a run gives a script: :class:`Result` (indices, signals with units, a DataFrame, plots),
the same object for a run just done and for a log read back."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..cosim.errors import FuzzyslipError
from ..cosim.log_reader import LogData, element_columns
from ..paper.indices import (
    ERROR_NAMES,
    POSE_SIGNALS,
    REFERENCE_SIGNALS,
    on_common_times,
    reference_signals,
    tracking_errors,
)
from .scenario import Scenario

# the torque outputs plot() shows, by instance: the controller's left and right torques
TORQUES = ("tau_left", "tau_right")


def import_pandas(needed_by: str):
    """pandas (the optional extra), or a one-line error naming what needs it."""
    try:
        import pandas
    except ImportError:
        raise FuzzyslipError(f"{needed_by} needs pandas: pip install 'fuzzyslip[pandas]'") from None
    return pandas


@dataclass(frozen=True)
class Signal:
    """One logged output: its values at its instance's logged times, with unit and description.

    ``numpy.asarray(signal)`` gives the values.
    """

    instance: str
    variable: str
    unit: str
    description: str
    times: np.ndarray = field(repr=False)  # simulated time [s] of each value
    values: np.ndarray = field(repr=False)

    @property
    def name(self) -> str:
        """``"instance.variable"``."""
        return f"{self.instance}.{self.variable}"

    def __array__(self, dtype=None, copy=None):
        return np.asarray(self.values, dtype=dtype)

    def __len__(self) -> int:
        return len(self.values)


@dataclass(frozen=True)
class Result:
    """A run of a scenario: its quality indices, its log and its signals.

    Attributes
    ----------
    indices : dict or None
        The paper's quality indices (``{"rmse": {"e_x": ...}, "max": {...}, "samples": n}``),
        where the run has a plant and a trajectory role; None otherwise.
    log_path : Path or None
        The MCAP log (None for an in-process run).
    signals : dict
        Instance -> variable -> :class:`Signal`.
    metadata : dict
        The log's metadata records (name -> dict); for an in-process run, the scenario's roles.
    complete : bool
        False for a log that does not cover the whole run (a run killed or stopped early).
    scenario : Scenario or None
        The scenario that ran (None for a log read back).
    """

    indices: dict | None
    log_path: Path | None
    signals: dict
    metadata: dict = field(default_factory=dict, repr=False)
    complete: bool = True
    scenario: Scenario | None = field(default=None, repr=False)

    @property
    def times(self) -> np.ndarray:
        """Every logged time [s] of the run, ascending: the index of :meth:`to_pandas` (the
        instances' logged times together; one grid unless instances log at other steps)."""
        grids = [signal.times for variables in self.signals.values() for signal in variables.values()]
        return np.unique(np.concatenate(grids)) if grids else np.empty(0)

    def __getitem__(self, name: str) -> Signal:
        """``result["plant.x"]``: the signal of that instance and variable."""
        instance, _, variable = name.partition(".")
        try:
            return self.signals[instance][variable]
        except KeyError:
            known = ", ".join(sorted(f"{i}.{v}" for i, vs in self.signals.items() for v in vs)[:8])
            raise FuzzyslipError(f"{name}: no such signal in this run (some there are: {known} ...)") from None

    def roles(self) -> dict:
        """Role -> instance name (``{"plant": "plant", "trajectory": "trajectory"}``)."""
        return json.loads(self.metadata.get("fuzzyslip.scenario", {}).get("roles", "{}"))

    def to_pandas(self):
        """The signals as a :class:`pandas.DataFrame`: one column ``"instance.variable"`` per
        signal (an FMI 3.0 array: one per element, ``"instance.x[1]"``), indexed by time [s]
        (:attr:`times`; NaN where an instance logs at another step). Units and descriptions are
        in ``frame.attrs["units"]`` and ``frame.attrs["descriptions"]`` (by signal). Needs
        pandas (``pip install fuzzyslip[pandas]``)."""
        pd = import_pandas("Result.to_pandas")
        columns = {}
        for variables in self.signals.values():
            for signal in variables.values():
                for column, values in element_columns(signal.name, signal.values):
                    columns[column] = pd.Series(values, index=signal.times)
        frame = pd.DataFrame(columns, index=pd.Index(self.times, name="time"))
        every = [s for variables in self.signals.values() for s in variables.values()]
        frame.attrs["units"] = {s.name: s.unit for s in every}
        frame.attrs["descriptions"] = {s.name: s.description for s in every}
        return frame

    def tracking_errors(self) -> dict:
        """``{"time", "e_x", "e_y", "e_phi"}``: reference minus pose at the plant's logged times
        (m, m, rad), as the quality indices compute them; needs the plant and trajectory roles."""
        roles = self.roles()
        if "plant" not in roles or "trajectory" not in roles:
            raise FuzzyslipError("this run has no plant and trajectory roles: no tracking errors")
        plant, trajectory = self.signals[roles["plant"]], self.signals[roles["trajectory"]]
        model = json.loads(self.metadata.get("fuzzyslip.fmus", {}).get(roles["trajectory"], "{}")).get("modelName")
        theirs = reference_signals(model)
        times, pose, reference = on_common_times(
            plant[POSE_SIGNALS[0]].times,
            {name: plant[name].values for name in POSE_SIGNALS},
            trajectory[theirs[0]].times,
            {ours: trajectory[name].values for ours, name in zip(REFERENCE_SIGNALS, theirs)},
        )
        return {"time": times, **dict(zip(ERROR_NAMES, tracking_errors(reference, pose)))}

    def plot(self, axes=None):
        """Tracking errors (e_x, e_y, e_phi) and, where the run has them, the controller's
        torques over time; returns the matplotlib figure (``axes``: two axes to draw into)."""
        import matplotlib.pyplot as plt

        if axes is None:
            figure, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
        else:
            figure = axes[0].figure
        errors = self.tracking_errors()
        for name in ERROR_NAMES:
            axes[0].plot(errors["time"], errors[name], label=f"{name} [{'rad' if name == 'e_phi' else 'm'}]")
        axes[0].set(ylabel="error", title="tracking errors")
        torques = [variables[name] for variables in self.signals.values() for name in TORQUES if name in variables]
        for signal in torques:
            axes[1].plot(signal.times, signal.values, label=f"{signal.name} [{signal.unit}]")
        axes[1].set(xlabel="t [s]", ylabel="torque", title="torques" if torques else "torques (none logged)")
        for a in axes:
            a.grid(True, alpha=0.3)
            if a.lines:
                a.legend(loc="best", fontsize="small")
        return figure


def signals_of_log(data: LogData) -> dict:
    """Instance -> variable -> :class:`Signal` of a log read back."""
    signals: dict = {}
    for key, values in data.signals.items():
        instance, _, variable = key.partition(".")
        signals.setdefault(instance, {})[variable] = Signal(
            instance, variable, data.units.get(key, ""), data.descriptions.get(key, ""), data.times[instance], values
        )
    return signals


def result_of_log(path: Path, data: LogData, indices: dict | None, scenario: Scenario | None = None) -> Result:
    """The :class:`Result` of a log read back (``data``) with its indices."""
    return Result(
        indices, Path(path), signals_of_log(data), data.metadata, data.complete and not data.incomplete, scenario
    )


def result_of_oracle(
    scenario: Scenario, times: np.ndarray, table: dict, indices: dict | None, variables: dict
) -> Result:
    """The :class:`Result` of an in-process run (``table``: ``"instance.variable"`` -> values at
    ``times``; ``variables``: instance -> name -> the math core's Variable, for units)."""
    signals: dict = {}
    for key, values in table.items():
        instance, _, variable = key.partition(".")
        declared = variables[instance][variable]
        signals.setdefault(instance, {})[variable] = Signal(
            instance, variable, declared.unit, declared.description, times, values
        )
    models = {name: json.dumps({"modelName": spec.model}) for name, spec in scenario.instances.items()}
    metadata = {"fuzzyslip.scenario": {"roles": json.dumps(scenario.roles())}, "fuzzyslip.fmus": models}
    return Result(indices, None, signals, metadata, True, scenario)
