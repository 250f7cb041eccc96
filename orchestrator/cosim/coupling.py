"""The coupling of a system: its feedthrough graph, its algebraic loops and the order of its
initialization (docs/orchestrator.md, "Algebraic loops").

An FMU's output *depends* on an input when setting the input changes the output at the same
time instant (direct feedthrough). The FMUs declare it in their ModelStructure: FMI 2.0's
``<Outputs>`` and ``<InitialUnknowns>``, FMI 3.0's ``<Output>`` and ``<InitialUnknown>``, each with
a ``dependencies`` list; an output whose ``dependencies`` attribute is absent depends on every
input, as both standards say (and so does an output the ModelStructure forgets). With the
connections these declarations make a directed graph over the connected variables: output ->
input along a connection, input -> output inside an FMU where the output depends on it. A cycle
of it is an algebraic loop: at a communication point the values on it are defined only by
each other, and a master that sets inputs once breaks the loop by a delay.

Nothing here calls an FMU: the graph is read from the model descriptions once per run.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

from .algorithm import is_float_link
from .errors import FuzzyslipError


def output_dependencies(md, initial: bool = False) -> dict:
    """Output -> the inputs it depends on (a frozenset), each variable as its :func:`variable_key`.

    ``initial``: the dependencies of Initialization Mode (``InitialUnknowns``, where the output
    is listed there), else those after it (``Outputs``). Every output of the model is in the
    result: one without a declaration depends on every input.
    """
    inputs = frozenset(variable_key(v) for v in md.modelVariables if v.causality == "input")
    declared: dict = {}
    for unknown in md.outputs:
        declared[variable_key(unknown.variable)] = unknown.dependencies
    if initial:
        for unknown in md.initialUnknowns:
            if unknown.variable.causality == "output":
                declared[variable_key(unknown.variable)] = unknown.dependencies
    result = {}
    for v in md.modelVariables:
        key = variable_key(v)
        if v.causality != "output" or key in result:
            continue
        dependencies = declared.get(key)
        if dependencies is None:  # absent: every input (FMI 2.0 section 2.2.8, FMI 3.0 section 2.4.8)
            result[key] = inputs
        else:
            result[key] = frozenset(variable_key(d) for d in dependencies) & inputs
    return result


def variable_key(variable) -> tuple:
    """A variable as the graph knows it: its type and value reference (FMI 2.0's value references
    are unique per type; aliases share theirs)."""
    return variable.type, variable.valueReference


@dataclass(frozen=True)
class AlgebraicLoop:
    """A cycle (a strongly connected component) of the feedthrough graph.

    ``links`` are the system's connections into the loop's inputs (each target an unknown of
    the loop's equations), ``instances`` the instances it runs through, in stepping order.
    """

    number: int
    instances: tuple
    links: tuple

    @property
    def name(self) -> str:
        return f"algebraic loop {self.number}"

    def describe(self) -> str:
        """``algebraic loop 1 (a.y -> b.u, b.y -> a.u)``."""
        return f"{self.name} ({', '.join(link.text for link in self.links)})"


@dataclass(frozen=True)
class Coupling:
    """What :func:`coupling_of` finds: the loops, and the initialization's groups of instances.

    ``groups`` are the instances in the order their initialization exchange runs (a topological
    order of the instances' dependencies, ties in the scenario's order); a group of more than one
    instance (or one whose output feeds its own input through itself) depends on itself and is
    initialized together, its connections iterated as a loop's; ``links_of_group`` holds, per
    group, those connections.
    """

    loops: tuple
    groups: tuple
    links_of_group: tuple

    def describe(self) -> list:
        return [loop.describe() for loop in self.loops]


def _depends(dependencies: dict, link) -> bool:
    """Whether ``link``'s source output depends on an input of its own instance."""
    return bool(dependencies[link.source.name].get(variable_key(link.source_variable)))


def _strong_components(count: int, edges) -> list:
    """The strongly connected components of the graph on nodes ``0 .. count - 1``, as a label
    per node (scipy's)."""
    if count == 0:
        return []
    import numpy as np
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    rows = np.array([a for a, _ in edges], dtype=np.int64)
    cols = np.array([b for _, b in edges], dtype=np.int64)
    graph = coo_matrix((np.ones(len(edges)), (rows, cols)), shape=(count, count))
    _, labels = connected_components(graph, directed=True, connection="strong")
    return labels.tolist()


def _loops(system, dependencies: dict) -> tuple:
    """The algebraic loops of ``system``: the strongly connected components of its variable
    graph with an edge, numbered in the order of their first connection."""
    nodes: dict = {}

    def node(key) -> int:
        return nodes.setdefault(key, len(nodes))

    edges = []
    for link in system.links:
        source = node(("out", link.source.name, variable_key(link.source_variable)))
        target = node(("in", link.target.name, variable_key(link.target_variable)))
        edges.append((source, target))
    for (kind, instance, output), index in list(nodes.items()):
        if kind != "out":
            continue
        for depended in dependencies[instance].get(output, ()):
            key = ("in", instance, depended)
            if key in nodes:
                edges.append((nodes[key], index))
    labels = _strong_components(len(nodes), edges)
    sizes: dict = {}
    for label in labels:
        sizes[label] = sizes.get(label, 0) + 1
    loops: dict = {}
    for link in system.links:
        target = nodes[("in", link.target.name, variable_key(link.target_variable))]
        source = nodes[("out", link.source.name, variable_key(link.source_variable))]
        if labels[target] == labels[source] and sizes[labels[target]] > 1:
            loops.setdefault(labels[target], []).append(link)
    order = list(system.scenario.order)
    result = []
    for number, links in enumerate(loops.values(), start=1):
        members = {link.target.name for link in links} | {link.source.name for link in links}
        result.append(AlgebraicLoop(number, tuple(sorted(members, key=order.index)), tuple(links)))
    return tuple(result)


def _groups(system, initial_dependencies: dict) -> tuple:
    """The instances in initialization order, grouped by the cycles among them, and per group the
    connections inside it that its initialization iterates (see :class:`Coupling`)."""
    order = list(system.scenario.order)
    position = {name: i for i, name in enumerate(order)}
    edges = {
        (position[link.source.name], position[link.target.name])
        for link in system.links
        if _depends(initial_dependencies, link)
    }
    labels = _strong_components(len(order), sorted(edges))
    members: dict = {}
    for index, label in enumerate(labels):
        members.setdefault(label, []).append(index)
    after: dict = {label: set() for label in members}
    waiting = dict.fromkeys(members, 0)
    for a, b in edges:
        if labels[a] != labels[b] and labels[b] not in after[labels[a]]:
            after[labels[a]].add(labels[b])
            waiting[labels[b]] += 1
    # Kahn's order, the group whose first instance comes first in the scenario's order first
    ready = [(min(members[label]), label) for label, count in waiting.items() if count == 0]
    heapq.heapify(ready)
    groups = []
    while ready:
        _, label = heapq.heappop(ready)
        groups.append(tuple(order[i] for i in members[label]))
        for nxt in after[label]:
            waiting[nxt] -= 1
            if waiting[nxt] == 0:
                heapq.heappush(ready, (min(members[nxt]), nxt))
    links_of_group = []
    for group in groups:
        first = position[group[0]]
        cyclic = len(group) > 1 or (first, first) in edges  # a group of one: its output feeds itself
        inside = set(group)
        links_of_group.append(
            tuple(link for link in system.links if link.source.name in inside and link.target.name in inside)
            if cyclic
            else ()
        )
    return tuple(groups), tuple(links_of_group)


def coupling_of(system, mode: str = "solve") -> Coupling:
    """The feedthrough graph of ``system`` (:class:`~fuzzyslip.cosim.system.System`): its loops and
    its initialization groups. In ``"solve"`` mode a loop through connections other than 64-bit
    floats is refused (the solver iterates floats); ``"delay"`` breaks every loop by a delay."""
    models = {name: inst.model_description for name, inst in system.instances.items()}
    dependencies = {name: output_dependencies(md) for name, md in models.items()}
    initial = {name: output_dependencies(md, initial=True) for name, md in models.items()}
    loops = _loops(system, dependencies)
    groups, links_of_group = _groups(system, initial)
    if mode == "solve":
        for loop in loops:
            for link in loop.links:
                if not is_float_link(link):
                    raise FuzzyslipError(
                        f"{system.scenario.source}: {loop.describe()} runs through '{link.text}' "
                        f"({link.source_variable.type}): the loop solver iterates 64-bit floats only; "
                        f'set [run] loops = "delay" to break the loop by a delay'
                    )
    return Coupling(loops, groups, links_of_group)


def loop_period(loop: AlgebraicLoop, ratios: dict) -> int:
    """The points a loop is solved at: every lcm of its instances' steps (in run steps); between
    them an instance that does not step holds its outputs, which breaks the loop."""
    return math.lcm(*(ratios[name] for name in loop.instances))


@dataclass
class LoopPlan:
    """The coupling made of a run's slots: per initialization group its slots and the solver
    that iterates it (None: each slot in turn, once), and per loop its solver and period."""

    initialization: list
    loops: list


def loop_plan(coupling: Coupling, slots, scenario) -> LoopPlan:
    """The :class:`LoopPlan` of ``coupling`` over ``slots`` (:func:`~fuzzyslip.cosim.algorithm.make_slots`)
    with the scenario's ``[run]`` loop options."""
    from .loop_solver import LoopSolver

    by_name = {slot.name: slot for slot in slots}
    solving = scenario.loops == "solve"

    def solver(description: str, links, solve: bool = True):
        places = []
        for link in links:
            if is_float_link(link):  # a group's other connections are written by its sweep
                target = by_name[link.target.name]
                source, src, dst = target.link_places[id(link)]
                places.append((target, dst, source, src, link.factor, link.offset))
        if not places:
            return None
        return LoopSolver(
            description, places, scenario.loop_tolerance, scenario.loop_max_iterations, scenario.loop_bound, solve
        )

    initialization = [
        (
            [by_name[name] for name in group],
            solver(f"the initialization of {', '.join(group)}", links) if solving else None,
        )
        for group, links in zip(coupling.groups, coupling.links_of_group)
    ]
    ratios = {slot.name: slot.ratio for slot in slots}
    loops = [(solver(loop.describe(), loop.links, solving), loop_period(loop, ratios)) for loop in coupling.loops]
    return LoopPlan(initialization, [(s, period) for s, period in loops if s is not None])
