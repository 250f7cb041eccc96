"""The in-process oracle: the scenario run on the math-core components, without FMI.

Same algorithm as the FMI master (docs/orchestrator.md): start values, initialization
with an output exchange in the stepping order, then fixed steps ``t_k = t0 + k h`` in
Gauss-Seidel or Jacobi order, events applied at communication points before the step.
An instance with its own step of ``r h`` (multi-rate) steps at the points ``k % r == 0``
only, over ``r h``; its outputs hold in between (they are attributes only its step changes).
Kept deliberately simple: it is the reference the FMI run must match.
"""

from __future__ import annotations

from dataclasses import dataclass
from operator import attrgetter

import numpy as np

from fuzzyslip_models.component import INPUT, OUTPUT, ParameterError
from fuzzyslip_models.components import COMPONENTS
from fuzzyslip_models.integrate import ToleranceError

from ..cosim.errors import FuzzyslipError, close_match_hint
from ..cosim.manipulators import EventManipulator
from ..cosim.scenario import Scenario
from ..cosim.scenario_reader import check_event_target, check_start_value
from ..models.catalogue import MODEL_NAMES
from .indices import indices_from_signals


@dataclass
class OracleRun:
    """An in-process run: its communication points and signals (``"instance.variable"`` -> array)."""

    scenario: Scenario
    times: np.ndarray
    signals: dict
    indices: dict | None


def _make_components(scenario: Scenario, registry: dict) -> dict:
    components = {}
    for name in scenario.order:
        spec = scenario.instances[name]
        if spec.model is None:
            raise FuzzyslipError(
                f"{scenario.source}: [instances.{name}] uses an FMU file; the in-process "
                f"run needs 'model' = one of {', '.join(COMPONENTS)} (or drop --in-process)"
            )
        if spec.model in MODEL_NAMES and spec.model not in registry:
            raise FuzzyslipError(
                f"{scenario.source}: [instances.{name}].model = {spec.model!r} is a native C model, "
                f"with no in-process implementation: run the scenario as FMI (drop --in-process)"
            )
        if spec.model not in registry:
            raise FuzzyslipError(
                f"{scenario.source}: [instances.{name}].model = {spec.model!r} is not one of "
                f"{', '.join(registry)}{close_match_hint(spec.model, registry)}"
            )
        component = registry[spec.model]()
        declared = {v.name: v for v in component.variables}
        for var, value in spec.start.items():
            where = f"{scenario.source}: [instances.{name}.start]"
            if var not in declared:
                raise FuzzyslipError(f"{where}: {spec.model} has no variable '{var}'{close_match_hint(var, declared)}")
            v = declared[var]
            component.set(var, check_start_value(var, v.type_name, v.causality, value, where))
        components[name] = component
    return components


def _resolve_connections(scenario: Scenario, components: dict) -> dict:
    """Per target instance, the list of (source component, source var, target var)."""
    wiring = {name: [] for name in components}
    for c in scenario.connections:
        src_vars = {v.name: v for v in components[c.source].variables}
        dst_vars = {v.name: v for v in components[c.target].variables}
        for inst, var, table, causality in (
            (c.source, c.source_variable, src_vars, OUTPUT),
            (c.target, c.target_variable, dst_vars, INPUT),
        ):
            if var not in table:
                raise FuzzyslipError(
                    f"{scenario.source}: connection '{c}': instance '{inst}' has no variable "
                    f"'{var}'{close_match_hint(var, table)}"
                )
            if table[var].causality != causality:
                raise FuzzyslipError(
                    f"{scenario.source}: connection '{c}': '{inst}.{var}' is an "
                    f"{table[var].causality}, a connection must go from an output to an input"
                )
        wiring[c.target].append((components[c.source], c.source_variable, c.target_variable))
    return wiring


def exchange_and_call(order, algorithm: str, call) -> None:
    """Copy connected outputs to inputs and ``call`` each component of ``order``, in the
    algorithm's order.

    Gauss-Seidel: each component reads its sources just before its call, so it sees the
    outputs its upstream produced in this step. Jacobi: every input is read first.
    ``order`` holds ``(name, component, links, ratio)``; ``call(component, ratio)``.
    """
    if algorithm == "jacobi":
        values = [[getattr(src, src_var) for src, src_var, _ in links] for _, _, links, _ in order]
        for (_, component, links, _), row in zip(order, values):
            for (_, _, dst_var), value in zip(links, row):
                setattr(component, dst_var, value)
        for _, component, _, ratio in order:
            call(component, ratio)
    else:
        for _, component, links, ratio in order:
            for source, src_var, dst_var in links:
                setattr(component, dst_var, getattr(source, src_var))
            call(component, ratio)


def run_in_process(scenario: Scenario, registry: dict | None = None) -> OracleRun:
    """Run ``scenario`` on the math core and return every output at every logged point.

    ``registry`` maps model names to component classes (default: our components);
    tests use it to swap in a reference implementation under the same name.
    """
    components = _make_components(scenario, COMPONENTS if registry is None else registry)
    wiring = _resolve_connections(scenario, components)
    checked_events = _check_event_targets(scenario, components)
    ratios = {name: scenario.step_ratio(name) for name in scenario.order}
    order = [(name, components[name], wiring[name], ratios[name]) for name in scenario.order]
    t0, h, n = scenario.start_time, scenario.step, scenario.steps
    decimation = scenario.logging.decimation

    outputs = [(name, comp, [v.name for v in comp.variables if v.causality == OUTPUT]) for name, comp, _, _ in order]
    rows = n // decimation + 1
    times = np.empty(rows)
    # every output of a point in one row: one attrgetter per component and one row assignment
    keys = [f"{name}.{var}" for name, _, outs in outputs for var in outs]
    block = np.empty((rows, len(keys)))
    getters = [
        (comp, attrgetter(*outs) if len(outs) > 1 else _one(attrgetter(*outs))) for _, comp, outs in outputs if outs
    ]

    def record(row: int, t: float) -> None:
        times[row] = t
        values: list = []
        for comp, get in getters:
            values += get(comp)
        block[row] = values

    events = EventManipulator(checked_events, lambda inst, var: components[inst].get(var))
    current = "initialization"
    try:
        for name, component, _, _ in order:
            current = f"initialization of instance '{name}'"
            component.enter_initialization(t0)
        exchange_and_call(order, scenario.algorithm, lambda c, ratio: c.exit_initialization())
        record(0, t0)
        for k in range(n):
            t = t0 + k * h
            current = f"the step from t = {t:.9g} s"
            for inst, var, value in events.writes_at(t):
                components[inst].set(var, value)
            stepping = [entry for entry in order if k % entry[3] == 0]
            exchange_and_call(stepping, scenario.algorithm, lambda c, ratio, t=t: c.do_step(t, ratio * h))
            if (k + 1) % decimation == 0:
                record((k + 1) // decimation, t0 + (k + 1) * h)
    except (ParameterError, ToleranceError) as exc:
        raise FuzzyslipError(f"{current}: {exc}") from None
    table = {key: np.ascontiguousarray(block[:, j]) for j, key in enumerate(keys)}
    return OracleRun(scenario, times, table, scenario_indices(scenario, times, table, ratios))


def _one(get):
    """An attrgetter of one name as one of several: its value in a tuple."""
    return lambda component: (get(component),)


def _check_event_targets(scenario: Scenario, components: dict) -> list:
    """The scenario's events, each checked against its target and its value in the target's type."""
    checked = []
    for event in scenario.events:
        declared = {v.name: v for v in components[event.instance].variables}
        target = f"{event.instance}.{event.variable}"
        if event.variable not in declared:
            raise FuzzyslipError(
                f"{scenario.source}: event at t = {event.time} targets unknown variable "
                f"'{target}'{close_match_hint(event.variable, declared)}"
            )
        v = declared[event.variable]
        checked.append(check_event_target(event, v.type_name, v.causality, v.tunable, scenario.source))
    return checked


def scenario_indices(scenario: Scenario, times, signals: dict, ratios: dict) -> dict | None:
    """Quality indices from the trajectory and plant instances' signals, if both are present,
    over the points at which both step (every row unless one runs at a slower step of its
    own; ``ratios``: instance -> its step in run steps), as the FMI run's log has them."""
    plant, trajectory = scenario.role("plant"), scenario.role("trajectory")
    if plant is None or trajectory is None:
        return None
    rows = np.arange(len(times)) * scenario.logging.decimation
    both = (rows % ratios[plant] == 0) & (rows % ratios[trajectory] == 0)
    reference = {k: signals[f"{trajectory}.{k}"][both] for k in ("x_d", "y_d", "phi_d")}
    pose = {k: signals[f"{plant}.{k}"][both] for k in ("x", "y", "phi")}
    return indices_from_signals(times[both], reference, pose, scenario.start_time)
