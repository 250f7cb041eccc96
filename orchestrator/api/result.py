"""What a run gives a script: :class:`Result` (indices, signals with units, a DataFrame, plots),
the same object for a run just done and for a log read back.

A result of a log reads nothing until asked: ``result["plant.x"]`` reads that signal,
:meth:`Result.to_pandas` the columns and time window it is given, the indices are computed
(chunk by chunk) when first asked for; memory follows the selection, not the run's length.
"""

from __future__ import annotations

import functools
import json
from abc import ABC, abstractmethod
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..cosim.errors import FuzzyslipError
from ..cosim.log_file import VARIABLE_MAP_RECORD, LogFile
from ..cosim.log_reader import element_columns, incompleteness, typed_values
from ..cosim.signal_codec import TIME_FIELD
from ..cosim.streaming import CommonTimes, Envelope
from ..paper.indices import ERROR_NAMES, POSE_SIGNALS, reference_signals
from .scenario import Scenario

# the torque outputs plot() shows, by instance: the controller's left and right torques
TORQUES = ("tau_left", "tau_right")
# the pixel columns a plotted signal is reduced to (its minimum and maximum in each)
PLOT_COLUMNS = 2000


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


class _Store(ABC):
    """Where a result's signals come from: a log read on demand, or arrays in memory."""

    @abstractmethod
    def names(self) -> dict[str, list[str]]:
        """Instance -> its signals' variable names."""

    @abstractmethod
    def describe(self, instance: str, variable: str) -> tuple[str, str]:
        """``(unit, description)``."""

    @abstractmethod
    def batches(self, names: list[tuple[str, str]], start, stop) -> Iterator[dict]:
        """Instance -> {"t": times, variable: values} of the signals ``names`` in the window, piece by piece."""


class _LogStore(_Store):
    def __init__(self, log: LogFile):
        self.log = log

    def names(self) -> dict[str, list[str]]:
        named: dict[str, list[str]] = {}
        for instance, info in self.log.channels.items():
            variables = [info.row(f)["variable"] for f in info.fields if f != TIME_FIELD]
            mapped = json.loads(self.log.metadata.get(VARIABLE_MAP_RECORD, {}).get(instance, "{}"))
            named[instance] = variables + [v for v in mapped if v not in variables and self.log.source(instance, v)]
        return named

    def describe(self, instance: str, variable: str) -> tuple[str, str]:
        source = self.log.source(instance, variable)
        assert source is not None
        row = self.log.channels[instance].row(source[0])
        mapped = json.loads(self.log.metadata.get(VARIABLE_MAP_RECORD, {}).get(instance, "{}")).get(variable)
        if mapped and mapped.get("variable") == row["variable"]:  # through the map (which comes first)
            return mapped.get("unit", ""), row["description"]
        return row["unit"], row["description"]

    def batches(self, names, start, stop) -> Iterator[dict]:
        sources = {(i, v): self.log.source(i, v) for i, v in names}
        fields: dict[str, list[str]] = {}
        for (instance, _), source in sources.items():
            assert source is not None
            fields.setdefault(instance, []).append(source[0])
        for batch in self.log.batches(fields, start, stop):
            out: dict[str, dict] = {}
            for (instance, variable), (field_name, factor, offset) in sources.items():  # type: ignore[misc]
                columns = batch.get(instance)
                if columns is None:
                    continue
                values = typed_values(self.log.channels[instance].row(field_name), columns[field_name])
                if (factor, offset) != (1.0, 0.0):  # through a variable map that converts
                    values = factor * values + offset
                out.setdefault(instance, {TIME_FIELD: columns[TIME_FIELD]})[variable] = values
            yield out


class _MemoryStore(_Store):
    def __init__(self, times: np.ndarray, table: dict, variables: dict):
        self.times, self.table, self.variables = times, table, variables

    def names(self) -> dict[str, list[str]]:
        named: dict[str, list[str]] = {}
        for key in self.table:
            instance, _, variable = key.partition(".")
            named.setdefault(instance, []).append(variable)
        return named

    def describe(self, instance: str, variable: str) -> tuple[str, str]:
        declared = self.variables[instance][variable]
        return declared.unit, declared.description

    def batches(self, names, start, stop) -> Iterator[dict]:
        keep = np.ones(len(self.times), dtype=bool)
        if start is not None:
            keep &= self.times >= start
        if stop is not None:
            keep &= self.times <= stop
        out: dict[str, dict] = {}
        for instance, variable in names:
            values = np.asarray(self.table[f"{instance}.{variable}"])[keep]
            out.setdefault(instance, {TIME_FIELD: self.times[keep]})[variable] = values
        yield out


class _Signals(Mapping):
    """Instance -> variable -> :class:`Signal`, each read when first asked for."""

    def __init__(self, result: Result):
        self._result = result

    def __getitem__(self, instance: str) -> Mapping:
        if instance not in self._result._names:
            raise KeyError(instance)
        return _InstanceSignals(self._result, instance)

    def __iter__(self):
        return iter(self._result._names)

    def __len__(self) -> int:
        return len(self._result._names)


class _InstanceSignals(Mapping):
    def __init__(self, result: Result, instance: str):
        self._result, self._instance = result, instance

    def __getitem__(self, variable: str) -> Signal:
        if variable not in self._result._names[self._instance]:
            raise KeyError(variable)
        return self._result._signal(self._instance, variable)

    def __iter__(self):
        return iter(self._result._names[self._instance])

    def __len__(self) -> int:
        return len(self._result._names[self._instance])


class Result:
    """A run of a scenario: its quality indices, its log and its signals.

    Nothing of a log is read until asked: a signal when it is first indexed, a DataFrame's
    columns and window when :meth:`to_pandas` is called, the indices when first used.

    Attributes
    ----------
    indices : dict or None
        The paper's quality indices (``{"rmse": {"e_x": ...}, "max": {...}, "samples": n}``),
        where the run has a plant and a trajectory role; None otherwise.
    log_path : Path or None
        The MCAP log (None for an in-process run).
    signals : Mapping
        Instance -> variable -> :class:`Signal` (each read when first asked for).
    metadata : dict
        The log's metadata records (name -> dict); for an in-process run, the scenario's roles.
    complete : bool
        False for a log that does not cover the whole run (a run killed or stopped early).
    scenario : Scenario or None
        The scenario that ran (None for a log read back).
    """

    def __init__(
        self,
        store: _Store,
        metadata: dict,
        log_path: Path | None = None,
        complete: bool = True,
        scenario: Scenario | None = None,
        indices=None,
    ):
        self._store = store
        self.metadata = metadata
        self.log_path = log_path
        self.complete = complete
        self.scenario = scenario
        if indices is not None or not isinstance(store, _LogStore):
            self.__dict__["indices"] = indices
        self._names = store.names()
        self._cache: dict[tuple[str, str], Signal] = {}

    def __repr__(self) -> str:
        where = f"log_path={str(self.log_path)!r}" if self.log_path else "in-process"
        return f"Result({where}, instances={list(self._names)}, complete={self.complete})"

    @functools.cached_property
    def indices(self) -> dict | None:
        """The quality indices, read from the log (chunk by chunk) when first asked for."""
        from ..paper.log_indices import indices_of_file

        assert isinstance(self._store, _LogStore)
        roles = self.roles()
        if not {"plant", "trajectory"} <= set(roles) or not all(
            roles[r] in self._names for r in ("plant", "trajectory")
        ):
            return None
        return indices_of_file(self._store.log).indices

    @property
    def signals(self) -> Mapping:
        """Instance -> variable -> :class:`Signal`; each signal is read when first asked for."""
        return _Signals(self)

    def _known(self, name: str) -> tuple[str, str]:
        instance, _, variable = name.partition(".")
        if variable not in self._names.get(instance, ()):
            known = ", ".join(sorted(f"{i}.{v}" for i, vs in self._names.items() for v in vs)[:8])
            raise FuzzyslipError(f"{name}: no such signal in this run (some there are: {known} ...)")
        return instance, variable

    def _read(self, names: list[tuple[str, str]], start=None, stop=None, every: int = 1) -> dict:
        """(instance, variable) -> (times, values) of the window, every ``every``-th point, in one pass."""
        pieces: dict[str, dict[str, list]] = {}
        seen: dict[str, int] = {}  # points of each instance read so far (for every)
        for batch in self._store.batches(names, start, stop):
            for instance, columns in batch.items():
                n = len(columns[TIME_FIELD])
                pick = slice((-seen.get(instance, 0)) % every, None, every)
                seen[instance] = seen.get(instance, 0) + n
                for key, values in columns.items():
                    pieces.setdefault(instance, {}).setdefault(key, []).append(values[pick])
        times = {instance: np.concatenate(columns.pop(TIME_FIELD)) for instance, columns in pieces.items()}
        out = {}
        for instance, variable in names:  # one times array per instance, shared by its signals
            columns = pieces.get(instance)
            if columns is None:
                out[instance, variable] = (np.zeros(0), np.zeros(0))
            else:
                out[instance, variable] = (times[instance], np.concatenate(columns.pop(variable)))
        return out

    def _signal(self, instance: str, variable: str) -> Signal:
        key = (instance, variable)
        if key not in self._cache:
            times, values = self._read([key])[key]
            self._cache[key] = Signal(instance, variable, *self._store.describe(instance, variable), times, values)
        return self._cache[key]

    def __getitem__(self, name: str) -> Signal:
        """``result["plant.x"]``: the signal of that instance and variable (read when first asked for)."""
        return self._signal(*self._known(name))

    @property
    def times(self) -> np.ndarray:
        """Every logged time [s] of the run, ascending: the index of :meth:`to_pandas` (the
        instances' logged times together; one grid unless instances log at other steps)."""
        firsts = [(instance, variables[0]) for instance, variables in self._names.items() if variables]
        grids = [times for times, _ in self._read(firsts).values()]
        return np.unique(np.concatenate(grids)) if grids else np.empty(0)

    def roles(self) -> dict:
        """Role -> instance name (``{"plant": "plant", "trajectory": "trajectory"}``)."""
        return json.loads(self.metadata.get("fuzzyslip.scenario", {}).get("roles", "{}"))

    def to_pandas(self, columns=None, start: float | None = None, stop: float | None = None, every: int = 1):
        """The signals as a :class:`pandas.DataFrame`, indexed by time [s].

        Parameters
        ----------
        columns : list of str, optional
            The signals, ``"instance.variable"`` (default: all). Only these are read.
        start, stop : float, optional
            The time window [s], both ends included (default: the whole run). Only the log's
            chunks that hold it are read.
        every : int
            Every ``every``-th logged point of each instance in the window, from its first.

        Returns
        -------
        pandas.DataFrame
            One column per signal (an FMI 3.0 array: one per element, ``"instance.x[1]"``),
            NaN where an instance logs at another step; units and descriptions in
            ``frame.attrs["units"]`` and ``frame.attrs["descriptions"]`` (by signal). Needs
            pandas (``pip install fuzzyslip[pandas]``).
        """
        pd = import_pandas("Result.to_pandas")
        if not isinstance(every, int) or every < 1:
            raise FuzzyslipError(f"every = {every!r}: must be a whole number >= 1")
        names = (
            [(i, v) for i, variables in self._names.items() for v in variables]
            if columns is None
            else [self._known(name) for name in ([columns] if isinstance(columns, str) else columns)]
        )
        read = self._read(names, start, stop, every)
        grids = list({id(times): times for times, _ in read.values()}.values())
        if len(grids) == 1 or all(np.array_equal(grids[0], g) for g in grids[1:]):  # one grid: no alignment
            index = grids[0] if grids else np.empty(0)
            columns_of = {
                column: element
                for (instance, variable), (_, values) in read.items()
                for column, element in element_columns(f"{instance}.{variable}", values)
            }
        else:  # instances at other steps: each column on the union of the times, NaN where it has none
            index = np.unique(np.concatenate(grids))
            columns_of = {
                column: pd.Series(element, index=times).reindex(index)
                for (instance, variable), (times, values) in read.items()
                for column, element in element_columns(f"{instance}.{variable}", values)
            }
        frame = pd.DataFrame(columns_of, index=pd.Index(index, name="time"), copy=False)
        described = {f"{i}.{v}": self._store.describe(i, v) for i, v in names}
        frame.attrs["units"] = {name: unit for name, (unit, _) in described.items()}
        frame.attrs["descriptions"] = {name: text for name, (_, text) in described.items()}
        return frame

    def _error_sources(self) -> tuple[str, str, list[tuple[str, str]]]:
        roles = self.roles()
        if "plant" not in roles or "trajectory" not in roles:
            raise FuzzyslipError("this run has no plant and trajectory roles: no tracking errors")
        model = json.loads(self.metadata.get("fuzzyslip.fmus", {}).get(roles["trajectory"], "{}")).get("modelName")
        plant, trajectory = roles["plant"], roles["trajectory"]
        names = [(plant, n) for n in POSE_SIGNALS] + [(trajectory, n) for n in reference_signals(model)]
        for instance, variable in names:
            self._known(f"{instance}.{variable}")
        return plant, trajectory, names

    def _error_batches(self, extra: list[tuple[str, str]] | tuple = ()) -> Iterator[tuple[dict, dict]]:
        """Per batch, ``({"time", "e_x", "e_y", "e_phi"}, {(instance, variable): (times, values)})``:
        the errors at the times both roles logged, and the ``extra`` signals' pieces."""
        plant, trajectory, names = self._error_sources()
        theirs = [v for i, v in names if i == trajectory]
        pairs = CommonTimes(TIME_FIELD)

        def errors(times, pose, reference) -> dict:
            if pose is None:
                return {"time": times, **{name: np.zeros(0) for name in ERROR_NAMES}}
            return {
                "time": times,
                **{
                    e: reference[r] - pose[p]
                    for e, r, p in zip(ERROR_NAMES, theirs, POSE_SIGNALS)  # reference minus pose
                },
            }

        for batch in self._store.batches(names + [n for n in extra if n not in names], None, None):
            pieces = {(i, v): (batch[i][TIME_FIELD], batch[i][v]) for i, v in extra if i in batch and v in batch[i]}
            yield errors(*pairs.feed(batch.get(plant), batch.get(trajectory))), pieces
        yield errors(*pairs.finish()), {}

    def tracking_errors(self) -> dict:
        """``{"time", "e_x", "e_y", "e_phi"}``: reference minus pose at the plant's logged times
        (m, m, rad), as the quality indices compute them; needs the plant and trajectory roles."""
        parts = [errors for errors, _ in self._error_batches()]
        return {key: np.concatenate([p[key] for p in parts]) for key in ("time", *ERROR_NAMES)}

    def plot(self, axes=None):
        """Tracking errors (e_x, e_y, e_phi) and, where the run has them, the controller's
        torques over time; returns the matplotlib figure (``axes``: two axes to draw into).

        The log is read once, chunk by chunk; each curve is drawn from its minimum and maximum
        per pixel column (:class:`~fuzzyslip.cosim.streaming.Envelope`), so an hour's run
        draws in seconds and its peaks stay visible.
        """
        import matplotlib.pyplot as plt

        if axes is None:
            figure, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
        else:
            figure = axes[0].figure
        torques = [(i, v) for i, variables in self._names.items() for v in TORQUES if v in variables]
        start, stop = self._span()
        error_lines = {name: Envelope(start, stop, PLOT_COLUMNS) for name in ERROR_NAMES}
        torque_lines = {name: Envelope(start, stop, PLOT_COLUMNS) for name in torques}
        for errors, pieces in self._error_batches(torques):
            for name in ERROR_NAMES:
                error_lines[name].add(errors["time"], errors[name])
            for key, (times, values) in pieces.items():
                torque_lines[key].add(times, values)
        for name, line in error_lines.items():
            axes[0].plot(*line.line(), label=f"{name} [{'rad' if name == 'e_phi' else 'm'}]")
        axes[0].set(ylabel="error", title="tracking errors")
        for (instance, variable), line in torque_lines.items():
            unit = self._store.describe(instance, variable)[0]
            axes[1].plot(*line.line(), label=f"{instance}.{variable} [{unit}]")
        axes[1].set(xlabel="t [s]", ylabel="torque", title="torques" if torques else "torques (none logged)")
        for a in axes:
            a.grid(True, alpha=0.3)
            if a.lines:
                a.legend(loc="best", fontsize="small")
        return figure

    def _span(self) -> tuple[float, float]:
        """The run's time span: the scenario's start and stop times, or of a run in memory its times."""
        if isinstance(self._store, _MemoryStore):
            return float(self._store.times[0]), float(self._store.times[-1])
        scenario = self.metadata.get("fuzzyslip.scenario", {})
        return float(scenario.get("start_time", 0.0)), float(scenario.get("stop_time", 1.0))


def result_of_log(path: Path, scenario: Scenario | None = None) -> Result:
    """The :class:`Result` of a log: its structure read, its messages not yet."""
    log = LogFile(path)
    if "fuzzyslip.scenario" not in log.metadata:
        raise FuzzyslipError(f"{path}: not a fuzzyslip log (no fuzzyslip.scenario metadata)")
    complete = log.complete and incompleteness(log.metadata, log.complete, log.losses, {}) is None
    return Result(_LogStore(log), log.metadata, Path(path), complete, scenario)


def result_of_oracle(
    scenario: Scenario, times: np.ndarray, table: dict, indices: dict | None, variables: dict
) -> Result:
    """The :class:`Result` of an in-process run (``table``: ``"instance.variable"`` -> values at
    ``times``; ``variables``: instance -> name -> the math core's Variable, for units)."""
    models = {name: json.dumps({"modelName": spec.model}) for name, spec in scenario.instances.items()}
    metadata = {"fuzzyslip.scenario": {"roles": json.dumps(scenario.roles())}, "fuzzyslip.fmus": models}
    return Result(_MemoryStore(np.asarray(times), table, variables), metadata, None, True, scenario, indices)
