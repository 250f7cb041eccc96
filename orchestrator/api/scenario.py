"""The public :class:`Scenario`: loaded from a file or a shipped name, built in Python, changed
by copies, written back as TOML."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..cosim.errors import FuzzyslipError
from ..cosim.scenario import (
    DEFAULT_LOOP_BOUND,
    DEFAULT_LOOP_MAX_ITERATIONS,
    DEFAULT_LOOP_TOLERANCE,
    DEFAULT_STEP_TIMEOUT,
    MapEntry,
)
from ..cosim.scenario import Scenario as EngineScenario
from ..models.native import TWIN_OF
from ..paper.scenarios import load_scenario, scenario_from_data, with_plant


class Scenario(EngineScenario):
    """A validated co-simulation scenario (docs/scenarios.md): instances, start values,
    connections, events, run and logging settings.

    Immutable: every ``with_*`` method returns a new scenario. Made by :meth:`load` (a file or
    a shipped scenario's name) or :meth:`create` (in Python, with the same keys and the same
    checks as a file); :meth:`to_toml` writes it back. Two scenarios are equal when they describe
    the same run, wherever they came from.

    Examples
    --------
    >>> from fuzzyslip import Scenario
    >>> case1 = Scenario.load("paper_case1")
    >>> short = case1.with_stop_time(2.0).with_start("fuzzy.gamma_v", 900.0)
    >>> short.stop_time, case1.stop_time
    (2.0, 23.0)
    """

    @classmethod
    def load(cls, name_or_path: str | Path) -> Scenario:
        """A scenario file, or a shipped scenario by name (``"paper_case1"``); raises
        :class:`~fuzzyslip.FuzzyslipError` with a one-line message naming the file and key."""
        return cls._of(load_scenario(name_or_path))

    @classmethod
    def create(
        cls,
        name: str,
        *,
        instances: dict,
        stop_time: float,
        step: float,
        start_time: float = 0.0,
        algorithm: str = "gauss-seidel",
        order=None,
        step_timeout: float = DEFAULT_STEP_TIMEOUT,
        loops: str = "solve",
        loop_tolerance: float = DEFAULT_LOOP_TOLERANCE,
        loop_max_iterations: int = DEFAULT_LOOP_MAX_ITERATIONS,
        loop_bound: float = DEFAULT_LOOP_BOUND,
        connections=(),
        events=(),
        logging: dict | None = None,
        report: dict | None = None,
        description: str = "",
    ) -> Scenario:
        """A scenario built in Python, checked as a scenario file is.

        Parameters
        ----------
        name : str
            The scenario's name (its default log is ``out/<name>.mcap``).
        instances : dict
            Instance name -> its table, with a file's keys: ``model`` (one of our models) or
            ``fmu`` (a path), and optionally ``role``, ``start`` (variable -> value), ``map``,
            ``step``.
        stop_time, step, start_time, algorithm, order, step_timeout
            The ``[run]`` table (s, s, s, ``"gauss-seidel"`` or ``"jacobi"``, instance names, s).
        loops, loop_tolerance, loop_max_iterations, loop_bound
            What the run does with algebraic loops (``"solve"`` or ``"delay"``) and the solver's
            options (docs/orchestrator.md).
        connections : sequence of str
            ``"instance.variable -> instance.variable"``.
        events : sequence of dict
            Each with ``time``, ``variable`` (``"instance.variable"``), ``value`` and optionally
            ``action`` (``"set"``, ``"bias"``, ``"ramp"``) and ``duration``.
        logging, report : dict, optional
            The ``[logging]`` and ``[report]`` tables.
        description : str
        """
        run = {
            "start_time": start_time,
            "stop_time": stop_time,
            "step": step,
            "algorithm": algorithm,
            "step_timeout": step_timeout,
            "loops": loops,
            "loop_tolerance": loop_tolerance,
            "loop_max_iterations": loop_max_iterations,
            "loop_bound": loop_bound,
        }
        if order is not None:
            run["order"] = list(order)
        data = {
            "name": name,
            "description": description,
            "run": run,
            "instances": dict(instances),
            "connections": list(connections),
            "events": [dict(e) for e in events],
            "logging": dict(logging or {}),
            "report": dict(report or {}),
        }
        return cls.from_dict(data, Path(f"<Scenario {name}>"))

    @classmethod
    def from_dict(cls, data: dict, source: str | Path = "<dict>") -> Scenario:
        """A scenario from the tables of a scenario file as a dict (what :mod:`tomllib` reads);
        ``source`` names it in messages and is where relative FMU paths start from."""
        return cls._of(scenario_from_data(data, Path(source)))

    @classmethod
    def _of(cls, scenario: EngineScenario) -> Scenario:
        if isinstance(scenario, cls):
            return scenario
        return cls(**{f.name: getattr(scenario, f.name) for f in dataclasses.fields(scenario)})

    def to_dict(self) -> dict:
        """The scenario as the tables of a scenario file (:meth:`from_dict` reads it back equal).

        FMU paths are written absolute. A connection with a linear transformation (from an SSP
        archive) has no form in a scenario file and is refused, as is a plant swapped in with a
        variable map (write the instance with ``fmu`` and ``map`` instead).
        """
        instances = {}
        for name, spec in self.instances.items():
            table: dict = {"model": spec.model} if spec.model is not None else {"fmu": str(Path(spec.fmu).resolve())}
            if spec.role is not None:
                table["role"] = spec.role
            if spec.start:
                table["start"] = dict(spec.start)
            if spec.variable_map:
                table["map"] = {m.ours: m.theirs + (f":{m.unit}" if m.unit else "") for m in spec.variable_map}
            if spec.step is not None:
                table["step"] = spec.step
            if spec.interface is not None:
                table["interface"] = spec.interface
            if spec.solver is not None:  # a Model Exchange instance's solver keys, those given
                solver = spec.solver
                table["solver"] = solver.solver
                table.update({key: value for key in ("rtol", "atol", "max_step") if (value := getattr(solver, key))})
                if solver.log_states:
                    table["log_states"] = True
            instances[name] = table
        for connection in self.connections:
            if connection.transformed:
                raise FuzzyslipError(
                    f"{self.source}: connection '{connection}' has factor {connection.factor:g} "
                    f"and offset {connection.offset:g}, which a scenario file cannot hold"
                )
        data: dict = {"name": self.name}
        if self.description:
            data["description"] = self.description
        for name in self.substituted:  # a swapped model: the role key marks it so (as --plant does)
            spec = self.instances[name]
            if spec.variable_map:
                raise FuzzyslipError(
                    f"instance '{name}' was swapped in with a variable map, which a scenario "
                    f"file holds only as [instances.{name}] with fmu and map"
                )
            data[spec.role] = instances[name].get("model") or instances[name]["fmu"]
        data["run"] = {
            "start_time": self.start_time,
            "stop_time": self.stop_time,
            "step": self.step,
            "algorithm": self.algorithm,
            "order": list(self.order),
            "step_timeout": self.step_timeout,
            "loops": self.loops,
            "loop_tolerance": self.loop_tolerance,
            "loop_max_iterations": self.loop_max_iterations,
            "loop_bound": self.loop_bound,
        }
        data["instances"] = instances
        data["connections"] = [str(c) for c in self.connections]
        data["events"] = [
            {
                "time": e.time,
                "variable": f"{e.instance}.{e.variable}",
                "action": e.action,
                "value": e.value,
                **({"duration": e.duration} if e.duration else {}),
            }
            for e in self.events
        ]
        data["logging"] = {
            "decimation": self.logging.decimation,
            "variables": list(self.logging.variables),
            "precision": self.logging.precision,
            "exact": list(self.logging.exact),
            "compression": self.logging.compression,
        }
        if self.report:
            data["report"] = dict(self.report)
        return data

    def to_toml(self) -> str:
        """The scenario as scenario-file text (:meth:`load` of it gives an equal scenario)."""
        import tomli_w

        return tomli_w.dumps(self.to_dict())

    def save(self, path: str | Path, overwrite: bool = False) -> Path:
        """Write :meth:`to_toml` to ``path``; an existing file is replaced only with ``overwrite``."""
        path = Path(path)
        if path.is_dir():
            raise FuzzyslipError(f"{path}: is a folder; give the scenario file's path (e.g. {path / self.name}.toml)")
        if path.exists() and not overwrite:
            raise FuzzyslipError(f"{path}: exists; pass overwrite=True to replace it")
        path.write_text(self.to_toml())
        return path

    def with_start(self, name: str, value) -> Scenario:
        """Copy with the start value of ``"instance.variable"`` set (as ``run --set`` does;
        checked against the FMU when it runs)."""
        instance, dot, variable = name.partition(".")
        if not dot or not variable:
            raise FuzzyslipError(f"with_start({name!r}): the name must read 'instance.variable'")
        return self._of(self.with_overrides(start_values=[(instance, variable, value)]))

    def with_stop_time(self, stop_time: float) -> Scenario:
        """Copy that stops at ``stop_time`` [s] (a whole number of steps after the start)."""
        return self._of(self.with_overrides(stop_time=stop_time))

    def with_step(self, step: float) -> Scenario:
        """Copy with the communication step ``step`` [s]."""
        return self._of(self.with_overrides(step=step))

    def with_plant(self, plant: str | Path, plant_map: dict | None = None) -> Scenario:
        """Copy whose plant-role instance runs ``plant``: one of our plant models
        (``"IdealPlant"``) or an FMU file meeting the plant contract, whose variables may have
        other names and units (``plant_map``: contract name -> ``"THEIRS[:UNIT]"``, as
        ``--plant-map``; docs/plants.md)."""
        entries = [MapEntry.parse(ours, theirs, f"plant_map[{ours!r}]") for ours, theirs in (plant_map or {}).items()]
        return self._of(with_plant(self, str(plant), "with_plant", entries))

    def with_native(self) -> Scenario:
        """Copy in which every instance of a model with a native C twin runs the twin (no
        Python inside the FMUs; docs/fmus.md)."""
        return self._of(self.with_models(TWIN_OF))


def as_scenario(value: EngineScenario | str | Path) -> Scenario:
    """``value`` as a public :class:`Scenario`: itself, or :meth:`Scenario.load` of a file or name."""
    return Scenario._of(value) if isinstance(value, EngineScenario) else Scenario.load(value)
