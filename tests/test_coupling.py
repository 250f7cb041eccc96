"""Algebraic loops (fuzzyslip.cosim.coupling, loop_solver): the feedthrough graph from the FMUs'
ModelStructure, consistent initialization and loops solved at every communication point, against
exact solutions (and scipy for the nonlinear and Model Exchange cases), with small C FMUs whose
outputs follow their inputs at once, as tools export algebraic blocks."""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import re

import numpy as np
import pytest
from conftest import SCENARIOS, run_cli
from scipy.optimize import brentq

from fuzzyslip.cosim.coupling import coupling_of, output_dependencies
from fuzzyslip.cosim.errors import FuzzyslipError
from fuzzyslip.cosim.execution import RunOptions, run_system
from fuzzyslip.cosim.fmu_info import load_model_description
from fuzzyslip.cosim.log_reader import read_log
from fuzzyslip.cosim.loop_solver import LoopFailure, broyden_update, newton_step, residual_norm
from fuzzyslip.cosim.scenario_reader import load_scenario as load_engine_scenario
from fuzzyslip.cosim.system import build_system, resolve_fmu_paths
from fuzzyslip.models.me_fmus import LAG, build_me_fmu
from fuzzyslip.models.native import TWIN_OF
from fuzzyslip.models.trivial_fmus import algebraic, build_trivial_fmu, pass_through
from fuzzyslip.paper.run import fmu_paths
from fuzzyslip.paper.scenarios import load_scenario
from fuzzyslip_models.component import out

LOOP = """
name = "{name}"
connections = [{connections}]
[run]
stop_time = {stop}
step = 0.001
algorithm = "{algorithm}"
{run}
"""


@pytest.fixture(scope="module")
def blocks(tmp_path_factory):
    """Algebraic blocks (y = k u + b sin(w t) of both FMI versions, y = k cos(u) + b sin(w t), one
    that also keeps the input it had as initialization ended), a sampled pass-through and a Model
    Exchange lag."""
    folder = tmp_path_factory.mktemp("blocks")
    for version, names in ((2, "ABC"), (3, "AB")):
        for name in names:
            build_trivial_fmu(algebraic(f"Gain{name}{version}"), folder, version)
    build_trivial_fmu(algebraic("Cosine2", "R(k) * cos(R(u))", "y = k cos(u)"), folder)
    build_trivial_fmu(pass_through("Sampled"), folder)
    build_me_fmu(LAG, folder)
    latch = algebraic("Latch2")
    latched = out("u_exit", "the input as Initialization Mode ended", "1")
    build_trivial_fmu(
        dataclasses.replace(latch, variables=(*latch.variables, latched), exit_code="R(u_exit) = R(u);"), folder
    )
    return folder


def write_scenario(folder, name, instances: dict, connections, algorithm="gauss-seidel", stop=2.0, run=""):
    """A scenario of ``instances`` (name -> (FMU file, start values, extra keys)) in ``folder``."""
    text = LOOP.format(
        name=name,
        connections=", ".join(f'"{c}"' for c in connections),
        stop=stop,
        algorithm=algorithm,
        run=run,
    )
    for instance, (fmu, start, *extra) in instances.items():
        values = ", ".join(f"{k} = {v!r}" for k, v in start.items())
        text += f'[instances.{instance}]\nfmu = "{fmu}"\nstart = {{ {values} }}\n' + "".join(extra)
    path = folder / f"{name}.toml"
    path.write_text(text)
    return path


def run(path, tmp_path, compiled=True, tag="", edit=None):
    scenario = load_engine_scenario(path)
    if edit is not None:
        scenario = edit(scenario)
    log = tmp_path / f"{scenario.name}{tag}.mcap"
    outcome = run_system(scenario, resolve_fmu_paths(scenario), RunOptions(log, compiled=compiled, log_time="sim"))
    return outcome, read_log(log)


def two_gains(folder, k=0.5, algorithm="gauss-seidel", version=2, run_keys="", name="two"):
    """a = k b + sin 2t, b = a: a = sin 2t / (1 - k)."""
    return write_scenario(
        folder,
        name,
        {"a": (f"GainA{version}.fmu", {"k": k, "b": 1.0, "w": 2.0}), "b": (f"GainB{version}.fmu", {"k": 1.0})},
        ["a.y -> b.u", "b.y -> a.u"],
        algorithm,
        run=run_keys,
    )


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("version", [2, 3])
def test_a_linear_loop_is_solved_exactly_at_every_point(blocks, tmp_path, algorithm, version):
    path = two_gains(blocks, algorithm=algorithm, version=version, name=f"lin_{algorithm}_{version}")
    results = {}
    for compiled in (True, False):
        outcome, data = run(path, tmp_path, compiled, "c" if compiled else "py")
        t = data.times["a"]
        assert len(t) == 2001
        exact = 2.0 * np.sin(2.0 * t)
        assert np.max(np.abs(data.signals["a.y"] - exact)) <= 1e-6
        assert np.max(np.abs(data.signals["b.y"] - exact)) <= 1e-6
        assert outcome.algebraic_loops == ("algebraic loop 1 (a.y -> b.u, b.y -> a.u)",)
        assert json.loads(data.metadata["fuzzyslip.coupling"]["loops"]) == list(outcome.algebraic_loops)
        totals = json.loads(data.metadata["fuzzyslip.result"]["loop_solver"])
        assert totals[0]["iterations"] >= 2000  # a Newton step at every point (each time moves the solution)
        results[compiled] = (data.signals["a.y"], data.signals["b.y"])
    # the compiled solver is the Python solver, operation for operation
    assert all(np.array_equal(c, p) for c, p in zip(results[True], results[False]))


def test_delay_keeps_the_old_error(blocks, tmp_path):
    """``loops = "delay"`` breaks the loop by a step's delay: the error the issue measured (4e-2
    Gauss-Seidel, 8e-2 Jacobi, over 10 s), which solving removes."""
    errors = {}
    for algorithm in ("gauss-seidel", "jacobi"):
        path = two_gains(blocks, algorithm=algorithm, run_keys='loops = "delay"', name=f"delay_{algorithm}")
        outcome, data = run(path, tmp_path)
        t = data.times["a"]
        errors[algorithm] = np.max(np.abs(data.signals["a.y"] - 2.0 * np.sin(2.0 * t)))
        assert data.metadata["fuzzyslip.coupling"]["mode"] == "delay"
    assert 1e-3 < errors["gauss-seidel"] < errors["jacobi"]


def test_a_chain_starts_consistent_under_jacobi(blocks, tmp_path):
    """a -> b -> c, each y = u + 0 (a's input held at 3): every output is 3 at t0, both algorithms."""
    for algorithm in ("jacobi", "gauss-seidel"):
        path = write_scenario(
            blocks,
            f"chain_{algorithm}",
            {
                "c": ("GainC2.fmu", {"k": 1.0}),
                "b": ("GainB2.fmu", {"k": 1.0}),
                "a": ("GainA2.fmu", {"k": 1.0, "u": 3.0}),
            },
            ["a.y -> b.u", "b.y -> c.u"],
            algorithm,
            stop=0.01,
        )
        outcome, data = run(path, tmp_path)
        assert outcome.algebraic_loops == ()
        assert [data.signals[f"{n}.y"][0] for n in "abc"] == [3.0, 3.0, 3.0]
        assert json.loads(data.metadata["fuzzyslip.coupling"]["initialization"]) == [["a"], ["b"], ["c"]]


def test_a_loop_of_gain_two_is_solved_and_delayed_it_stops(blocks, tmp_path):
    """a = 2 b + sin 2t, b = a has the solution a = -sin 2t, which no fixed-point iteration reaches
    (Newton's method does); broken by a delay it grows without bound: exit 3, not 8e88 with exit 0."""
    path = two_gains(blocks, k=2.0, name="gain2")
    _, data = run(path, tmp_path)
    t = data.times["a"]
    assert np.max(np.abs(data.signals["a.y"] + np.sin(2.0 * t))) <= 1e-6

    delayed = two_gains(blocks, k=2.0, algorithm="jacobi", run_keys='loops = "delay"', name="gain2_delay")
    log = tmp_path / "gain2_delay.mcap"
    proc = run_cli("run", delayed, "--log", log)
    assert proc.returncode == 3, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "algebraic loop 1 (a.y -> b.u, b.y -> a.u) diverges at t = " in proc.stderr
    assert (
        "the value carried to 'b.u' is " in proc.stderr and "beyond the bound 1e+15 ([run] loop_bound)" in proc.stderr
    )
    data = read_log(log)
    result = data.metadata["fuzzyslip.result"]
    assert result["status"] == "failed" and "diverges" in result["message"]
    steps = int(result["steps"])
    assert 0 < steps < 2000 and len(data.times["a"]) == steps + 1  # every point before the failure
    assert np.all(np.abs(data.signals["a.y"]) <= 1e15)


def test_a_solution_beyond_the_bound_stops_before_it_is_set(blocks, tmp_path):
    """The gain-2 loop's solution a = -sin 2t passes 0.9 at t = asin(0.9) / 2: with loop_bound 0.9 the
    Newton iterate is refused before any FMU is given it, naming the input."""
    path = two_gains(blocks, k=2.0, run_keys="loop_bound = 0.9", name="bounded")
    for compiled in (True, False):
        with pytest.raises(LoopFailure) as failure:
            run(path, tmp_path, compiled, "c" if compiled else "py")
        message = str(failure.value)
        assert re.fullmatch(
            r"algebraic loop 1 \(a\.y -> b\.u, b\.y -> a\.u\) diverges at t = 0\.5\d*: the input '[ab]\.u' is "
            r"-?0\.9\d*, beyond the bound 0\.9 \(\[run\] loop_bound\); the run stops here \(the log holds every "
            r"point before\)",
            message,
        ), message
        time = float(message.split("at t = ")[1].split(":")[0])
        assert math.asin(0.9) / 2.0 <= time <= math.asin(0.9) / 2.0 + 0.002


def test_a_loop_without_solution_stops_naming_loop_time_and_residual(blocks, tmp_path):
    """a = b + sin 2t, b = a: solvable at t = 0 only (sin 0 = 0); the first point after ends the run."""
    path = two_gains(blocks, k=1.0, run_keys="loop_max_iterations = 20", name="nosolution")
    for compiled in (True, False):
        with pytest.raises(LoopFailure) as failure:
            run(path, tmp_path, compiled, "c" if compiled else "py")
        message = str(failure.value)
        assert message.startswith("algebraic loop 1 (a.y -> b.u, b.y -> a.u) did not converge at t = 0.001: residual ")
        assert message.endswith(
            'after 20 iterations (tolerance 1e-09; [run] loop_tolerance, loop_max_iterations, or loops = "delay"); '
            "the run stops here (the log holds every point before)"
        )
        assert failure.value.exit_code == 3
        data = read_log(tmp_path / f"nosolution{'c' if compiled else 'py'}.mcap")
        assert len(data.times["a"]) == 1  # t0 only: the point that failed is not logged


def test_a_nonlinear_loop_matches_a_root_finder(blocks, tmp_path):
    """a = 0.8 cos(b) + sin 2t, b = a, against scipy's brentq at every logged point."""
    path = write_scenario(
        blocks,
        "cosine",
        {"a": ("Cosine2.fmu", {"k": 0.8, "b": 1.0, "w": 2.0}), "b": ("GainB2.fmu", {"k": 1.0})},
        ["a.y -> b.u", "b.y -> a.u"],
        run="[logging]\ndecimation = 50",
    )
    _, data = run(path, tmp_path)
    t, a = data.times["a"], data.signals["a.y"]
    exact = [brentq(lambda x, s=s: x - 0.8 * math.cos(x) - math.sin(2.0 * s), -3.0, 3.0, xtol=1e-14) for s in t]
    assert np.max(np.abs(a - exact)) <= 1e-6


def test_a_loop_of_three_with_a_unit_map(blocks, tmp_path):
    """a = 0.5 c + sin 2t, b = 2 a, c = 0.25 b (c's gain 0.00025 and the connection b -> c an SSP
    linear transformation of factor 1000): a = sin 2t / 0.75, in C and in Python alike."""
    path = write_scenario(
        blocks,
        "three",
        {
            "a": ("GainA2.fmu", {"k": 0.5, "b": 1.0, "w": 2.0}),
            "b": ("GainB2.fmu", {"k": 2.0}),
            "c": ("GainC2.fmu", {"k": 0.00025}),
        },
        ["a.y -> b.u", "b.y -> c.u", "c.y -> a.u"],
        "jacobi",
    )

    def scaled(scenario):
        connections = tuple(
            dataclasses.replace(c, factor=1000.0) if str(c) == "b.y -> c.u" else c for c in scenario.connections
        )
        return dataclasses.replace(scenario, connections=connections)

    signals = {}
    for compiled in (True, False):
        outcome, data = run(path, tmp_path, compiled, "c" if compiled else "py", edit=scaled)
        t = data.times["a"]
        assert np.max(np.abs(data.signals["a.y"] - np.sin(2.0 * t) / 0.75)) <= 1e-6
        assert outcome.algebraic_loops == ("algebraic loop 1 (a.y -> b.u, b.y -> c.u, c.y -> a.u)",)
        signals[compiled] = data.signals["c.y"]
    assert np.array_equal(signals[True], signals[False])


def test_a_loop_without_solution_in_a_multi_rate_system_names_its_common_point(blocks, tmp_path):
    """a = b + sin 2t, b = a, b every 2 ms: the loop is solved first at t = 0.002, where it fails."""
    path = two_gains(blocks, k=1.0, run_keys="loop_max_iterations = 20", name="nosolution_multirate")
    path.write_text(path.read_text() + "step = 0.002\n")
    for compiled in (True, False):
        with pytest.raises(LoopFailure) as failure:
            run(path, tmp_path, compiled, "c" if compiled else "py")
        assert str(failure.value).startswith(
            "algebraic loop 1 (a.y -> b.u, b.y -> a.u) did not converge at t = 0.002: residual "
        ), str(failure.value)


def test_a_loop_in_a_multi_rate_system_is_solved_at_its_common_points(blocks, tmp_path):
    """b steps every 2 ms: the loop is solved every 2 ms (a = 2 sin 2t there); between, b holds
    its output and a follows it (a = 0.5 b_held + sin 2t)."""
    path = two_gains(blocks, name="multirate")
    path.write_text(path.read_text() + "step = 0.002\n")
    _, data = run(path, tmp_path)
    t, a = data.times["a"], data.signals["a.y"]
    even = np.arange(len(t)) % 2 == 0
    assert np.max(np.abs(a[even] - 2.0 * np.sin(2.0 * t[even]))) <= 1e-6
    assert len(data.signals["b.y"]) == 1001  # b is logged at its own points
    b_held = np.repeat(data.signals["b.y"], 2)[: len(t)]  # at an odd point: b's output of the point before
    assert np.max(np.abs(a[~even] - 0.5 * b_held[~even] - np.sin(2.0 * t[~even]))) <= 1e-9


def test_a_model_exchange_instance_in_a_loop(blocks, tmp_path):
    """A lag x' = (u - x) / T, y = x + d u (Model Exchange, integrated by the master) in a loop with
    a gain block: u = g.y = k y + sin 2t. At each point the loop gives u_k = (k x_k + sin 2t_k) /
    (1 - k d); over the step u_k is held, so x_{k+1} = u_k + (x_k - u_k) exp(-h / T) exactly."""
    path = write_scenario(
        blocks,
        "me_loop",
        {
            "lag": ("Lag.fmu", {"T": 0.5, "d": 0.5}, 'interface = "me"\nrtol = 1e-10\natol = 1e-12\n'),
            "g": ("GainA2.fmu", {"k": -1.0, "b": 1.0, "w": 2.0}),
        },
        ["lag.y -> g.u", "g.y -> lag.u"],
    )
    outcome, data = run(path, tmp_path)
    assert outcome.loop.startswith("python (")
    assert outcome.algebraic_loops == ("algebraic loop 1 (lag.y -> g.u, g.y -> lag.u)",)
    k, d, T, h = -1.0, 0.5, 0.5, 0.001
    t = data.times["lag"]
    x, expected = 0.0, []
    for s in t:
        u = (k * x + math.sin(2.0 * s)) / (1.0 - k * d)
        expected.append(x + d * u)
        x = u + (x - u) * math.exp(-h / T)
    assert np.max(np.abs(data.signals["lag.y"] - expected)) <= 1e-6


def test_the_ssp_round_trip_keeps_the_loop_options(blocks, tmp_path):
    path = two_gains(blocks, run_keys="loop_tolerance = 1e-11\nloop_max_iterations = 7", name="ssp_loop")
    archive = tmp_path / "loop.ssp"
    proc = run_cli("export-ssp", path, archive)
    assert proc.returncode == 0, proc.stderr
    proc = run_cli("run", archive, "--log", tmp_path / "from_ssp.mcap")
    assert proc.returncode == 0, proc.stderr
    assert "algebraic loop 1 (a.y -> b.u, b.y -> a.u): solved at every point to 1e-11" in proc.stdout
    data = read_log(tmp_path / "from_ssp.mcap")
    coupling = data.metadata["fuzzyslip.coupling"]
    assert (coupling["tolerance"], coupling["max_iterations"]) == ("1e-11", "7")
    t = data.times["a"]
    assert np.max(np.abs(data.signals["a.y"] - 2.0 * np.sin(2.0 * t))) <= 1e-6


def test_an_absent_dependencies_attribute_means_every_input(blocks):
    declared = copy.deepcopy(load_model_description(blocks / "GainA2.fmu"))  # the cached one is shared
    (y,) = [v for v in declared.modelVariables if v.name == "y"]
    (u,) = [v for v in declared.modelVariables if v.name == "u"]
    assert output_dependencies(declared) == {("Real", y.valueReference): frozenset({("Real", u.valueReference)})}
    sampled = load_model_description(blocks / "Sampled.fmu")
    assert all(not deps for deps in output_dependencies(sampled).values())
    # Initialization Mode has its own declarations (InitialUnknowns), used with initial=True only
    for unknown in declared.initialUnknowns:
        unknown.dependencies = []
    assert output_dependencies(declared, initial=True) == {("Real", y.valueReference): frozenset()}
    assert output_dependencies(declared)[("Real", y.valueReference)] == frozenset({("Real", u.valueReference)})
    for unknown in declared.outputs:
        unknown.dependencies = None  # as a tool that writes no attribute: every input
    assert output_dependencies(declared)[("Real", y.valueReference)] == frozenset({("Real", u.valueReference)})


@pytest.mark.parametrize("native", [False, True])
def test_our_fmus_declare_their_dependencies_and_the_paper_has_no_loop(tmp_path, native):
    scenario = load_scenario(SCENARIOS / "paper_case1.toml")
    if native:
        scenario = scenario.with_models(TWIN_OF)
    paths = fmu_paths(scenario)
    plant = load_model_description(paths["plant"])
    names = {v.valueReference: v.name for v in plant.modelVariables if v.causality == "input"}
    depends = {u.variable.name: sorted(names[d.valueReference] for d in u.dependencies) for u in plant.outputs}
    assert depends["x"] == depends["phi"] == depends["v_meas"] == depends["omega_wheel_left"] == []
    assert depends["a_x"] == ["tau_dist_left", "tau_dist_right", "tau_left", "tau_right"]
    kinematic = load_model_description(paths["kinematic"])
    inputs = sorted(v.name for v in kinematic.modelVariables if v.causality == "input")
    assert all(sorted(d.name for d in u.dependencies) == inputs for u in kinematic.outputs)
    system = build_system(scenario, tmp_path, paths)
    try:
        coupling = coupling_of(system)
    finally:
        system.close()
    assert coupling.loops == ()
    assert coupling.groups == (("trajectory",), ("kinematic",), ("fuzzy",), ("plant",))


def test_a_loop_through_an_integer_connection_asks_for_a_delay(tmp_path):
    from fuzzyslip.models.trivial_fmus import EVERY_FMI2_TYPE

    # every output declared dependent on every input (the feedthrough of an FMU that says nothing)
    build_trivial_fmu(dataclasses.replace(EVERY_FMI2_TYPE, feedthrough=None), tmp_path)
    text = (
        'name = "int_loop"\nconnections = ["e.integer_out -> e.integer_in"]\n[run]\nstop_time = 0.01\nstep = 0.001\n'
        '[instances.e]\nfmu = "EveryType2.fmu"\n'
    )
    (tmp_path / "int_loop.toml").write_text(text)
    proc = run_cli("run", tmp_path / "int_loop.toml", "--log", tmp_path / "int.mcap")
    assert proc.returncode == 2, proc.stderr
    assert "runs through 'e.integer_out -> e.integer_in' (Integer)" in proc.stderr
    assert 'loops = "delay"' in proc.stderr
    (tmp_path / "int_loop.toml").write_text(text.replace("step = 0.001\n", 'step = 0.001\nloops = "delay"\n'))
    assert run_cli("run", tmp_path / "int_loop.toml", "--log", tmp_path / "int2.mcap").returncode == 0


@pytest.mark.parametrize(
    "line, fragment",
    [
        ('loops = "iterate"', "[run].loops must be one of solve, delay"),
        ("loop_tolerance = 0.0", "[run].loop_tolerance must be > 0 and < 1"),
        ("loop_max_iterations = 0", "[run].loop_max_iterations must be 1 to 100000"),
        ("loop_bound = -1.0", "[run].loop_bound must be a finite number > 0"),
        ("loop_tolerance = nan", "[run].loop_tolerance must be a finite number"),
    ],
)
def test_loop_options_are_checked(blocks, tmp_path, line, fragment):
    path = two_gains(blocks, run_keys=line, name="options")
    with pytest.raises(FuzzyslipError, match=None) as error:
        load_engine_scenario(path)
    assert fragment in str(error.value)


def test_the_residual_is_scaled_by_one_plus_the_unknown():
    assert residual_norm([1.0, -3.0], [1.0, 2.0]) == 1.0  # max(1 / 2, 3 / 3)
    assert residual_norm([0.5], [0.0]) == 0.5 and residual_norm([], []) == 0.0


def test_newton_step_and_broyden_update_against_numpy():
    rng = np.random.default_rng(7)
    for n in (1, 2, 5):
        jacobian = rng.normal(size=(n, n)) + n * np.eye(n)
        r = rng.normal(size=n)
        s = newton_step(jacobian.tolist(), r.tolist())
        assert np.allclose(s, np.linalg.solve(jacobian, -r), rtol=1e-12, atol=1e-14)
        step, dr = rng.normal(size=n), rng.normal(size=n)
        updated = jacobian.tolist()
        broyden_update(updated, step.tolist(), dr.tolist())
        expected = jacobian + np.outer(dr - jacobian @ step, step) / (step @ step)
        assert np.allclose(updated, expected, rtol=1e-12, atol=1e-14)
        assert np.allclose(np.array(updated) @ step, dr)  # the secant condition
    assert newton_step([[0.0, 0.0], [0.0, 1.0]], [1.0, 1.0]) is None


def test_an_fmu_whose_output_feeds_its_own_input_is_a_loop_of_one(blocks, tmp_path):
    """a.y -> a.u with y = k u + sin 2t: y = sin 2t / (1 - k) at every point, from t0 = 0.25; the
    initialization solves the loop of one too (its group is cyclic), so the input the FMU keeps
    as Initialization Mode ends is already the solution, not a single sweep's sin 2t0."""
    path = write_scenario(
        blocks,
        "self",
        {"a": ("Latch2.fmu", {"k": 0.5, "b": 1.0, "w": 2.0})},
        ["a.y -> a.u"],
        stop=0.5,
        run="start_time = 0.25",
    )
    outcome, data = run(path, tmp_path)
    assert outcome.algebraic_loops == ("algebraic loop 1 (a.y -> a.u)",)
    t = data.times["a"]
    assert t[0] == 0.25
    np.testing.assert_allclose(data.signals["a.y"], np.sin(2.0 * t) / 0.5, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(data.signals["a.u_exit"], np.sin(0.5) / 0.5, rtol=1e-9)
