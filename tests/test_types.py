"""Every FMI variable type and FMI 3.0 arrays through the engine: FMUs that are not ours (an
FMU with every FMI 2.0 type, one with every FMI 3.0 type and aliases, a state-space FMU with
array parameters sized by a structural parameter) logged in typed protobuf fields, read back,
exported to CSV and compared with fmpy's own simulate_fmu; typed connections, set events, array
start values and connections, and the bad input around them."""

import csv
import json

import numpy as np
import pytest
from conftest import assert_one_line_error, run_cli
from fmpy import simulate_fmu

from fuzzyslip.cosim.log_reader import read_log
from fuzzyslip.models.trivial_fmus import EVERY_FMI2_TYPE, build_trivial_fmu
from fuzzyslip.models.typed_fmus import FEEDTHROUGH, STATE_SPACE, build_typed_fmu

STEPS = 20  # of 0.01 s


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("typed_fmus")
    return {
        "every2": build_trivial_fmu(EVERY_FMI2_TYPE, folder),
        "feed": build_typed_fmu(FEEDTHROUGH, folder),
        "ss": build_typed_fmu(STATE_SPACE, folder),
    }


def scenario(tmp_path, fmus, body: str, name="typed"):
    path = tmp_path / f"{name}.toml"
    path.write_text(
        f'name = "{name}"\n'
        + body.format(**{key: fmu.as_posix() for key, fmu in fmus.items()})
        + f"\n[run]\nstop_time = {STEPS * 0.01}\nstep = 0.01\n"
    )
    return path


def run_logged(tmp_path, path):
    log = tmp_path / f"{path.stem}.mcap"
    proc = run_cli("run", path, "--log", log)
    assert proc.returncode == 0, proc.stderr
    return log, read_log(log)


def channel_rows(log, instance):
    from mcap.reader import make_reader

    with open(log, "rb") as handle:
        channel = next(c for c in make_reader(handle).get_summary().channels.values() if c.topic == f"/{instance}")
    return {row["variable"]: row for row in json.loads(channel.metadata["fuzzyslip.signals"])}


def csv_columns(log, tmp_path):
    out = tmp_path / f"{log.stem}.csv"
    proc = run_cli("export-csv", log, "--out", out)
    assert proc.returncode == 0, proc.stderr
    with open(out, newline="") as handle:
        rows = list(csv.reader(handle))
    return {name: [row[i] for row in rows[1:]] for i, name in enumerate(rows[0])}


def fmpy_run(fmu):
    return simulate_fmu(fmu, stop_time=STEPS * 0.01, step_size=0.01, output_interval=0.01)


def test_every_fmi2_type_is_logged_in_its_type_and_equals_fmpy(tmp_path, fmus):
    log, data = run_logged(tmp_path, scenario(tmp_path, fmus, '[instances.every]\nfmu = "{every2}"'))
    theirs = fmpy_run(fmus["every2"])
    n = np.arange(STEPS + 1)
    for name in ("real_out", "integer_out", "boolean_out", "level_out"):
        ours = data.signals[f"every.{name}"]
        # float64, int32, bool; Enumerations are Int64 in the log whatever the FMI version
        assert ours.dtype == (np.int64 if name == "level_out" else theirs[name].dtype), name
        np.testing.assert_array_equal(ours, theirs[name], err_msg=name)
    assert list(data.signals["every.string_out"]) == [f"in #{k}" for k in n]  # fmpy records no strings
    rows = channel_rows(log, "every")
    assert rows["integer_out"]["type"] == "Int32" and rows["level_out"]["type"] == "Enumeration"
    assert rows["level_out"]["items"] == {"1": "low", "2": "middle", "3": "high"}
    assert rows["boolean_out"]["precision"] == "exact" and rows["real_out"]["unit"] == "m"
    columns = csv_columns(log, tmp_path)
    assert columns["every.integer_out"][:2] == ["-2000000000", "-2000000001"]
    assert columns["every.boolean_out"][:3] == ["1", "0", "1"] and columns["every.string_out"][1] == "in #1"
    assert columns["every.level_out"][:4] == ["2", "3", "1", "2"]


def test_every_fmi3_type_and_arrays_are_logged_and_aliases_once(tmp_path, fmus):
    log, data = run_logged(tmp_path, scenario(tmp_path, fmus, '[instances.feed]\nfmu = "{feed}"'))
    theirs = fmpy_run(fmus["feed"])
    recorded = [name for name in theirs.dtype.names if name != "time" and not name.endswith(("_alias", "_copy"))]
    assert len(recorded) == 13  # every type but String and Binary, and the Int32 array
    for name in recorded:
        ours = data.signals[f"feed.{name}"]
        assert ours.dtype == theirs[name].dtype, name
        np.testing.assert_array_equal(ours, theirs[name], err_msg=name)
    assert data.signals["feed.Int64_output"][0] == -9_007_199_254_740_993  # no float in between
    assert data.signals["feed.UInt64_output"][-1] == 18_446_744_073_709_551_000 + STEPS
    n = np.arange(STEPS + 1)
    assert list(data.signals["feed.String_output"]) == [f"in #{k}" for k in n]
    assert list(data.signals["feed.Binary_output"]) == [b"\x01\x02" + bytes([k]) * (k % 4) for k in n]
    assert data.signals["feed.Int32_array_output"].shape == (STEPS + 1, 3)
    # aliases: logged once under the variable's name, listed in the metadata
    assert "feed.Float64_output_alias" not in data.signals and "feed.Int32_output_copy" not in data.signals
    rows = channel_rows(log, "feed")
    assert rows["Float64_output"]["aliases"] == ["Float64_output_alias"]
    assert rows["Int32_output"]["aliases"] == ["Int32_output_copy"]
    assert rows["Int32_array_output"]["shape"] == [3] and rows["UInt8_output"]["type"] == "UInt8"
    columns = csv_columns(log, tmp_path)
    assert columns["feed.UInt64_output"][0] == "18446744073709551000"
    assert columns["feed.Binary_output"][1] == "010201" and columns["feed.Float32_output"][1] == "2.5"
    assert [columns[f"feed.Int32_array_output[{i}]"][1] for i in (1, 2, 3)] == ["-1999999", "-3999999", "-5999999"]
    info = run_cli("info", fmus["ss"])
    assert info.returncode == 0 and "Float64[2,2]" in info.stdout, info.stderr


def test_typed_connections_and_set_events_of_every_scalar_type(tmp_path, fmus):
    body = """connections = ["every.real_out -> feed.Float64_input", "every.integer_out -> feed.Int32_input",
  "every.boolean_out -> feed.Boolean_input", "every.string_out -> feed.String_input",
  "every.level_out -> feed.Enumeration_input"]
events = [{{ time = 0.1, variable = "feed.UInt64_input", value = 5 }},
  {{ time = 0.1, variable = "every.string_in", value = "later" }},
  {{ time = 0.1, variable = "every.boolean_in", value = false }},
  {{ time = 0.1, variable = "feed.Int8_input", action = "set", value = 1 }}]
[instances.every]
fmu = "{every2}"
[instances.feed]
fmu = "{feed}"
start = {{ UInt8_input = 7, String_input = "start", Binary_input = "ff00" }}"""
    _, data = run_logged(tmp_path, scenario(tmp_path, fmus, body))
    n = np.arange(STEPS + 1)
    event = 10
    # Gauss-Seidel: at t_k feed has read every's outputs after every's step to t_k
    level = 1 + (2 - 1 + n) % 3
    np.testing.assert_array_equal(data.signals["feed.Enumeration_output"], np.where(n == 0, 2, 1 + (level - 1 + n) % 3))
    every_real = 2.25 + 0.5 * n
    np.testing.assert_array_equal(data.signals["feed.Float64_output"][1:], (every_real + 0.5 * n)[1:])
    np.testing.assert_array_equal(data.signals["feed.Int32_output"][1:], (-2_000_000_000 - 2 * n)[1:])
    np.testing.assert_array_equal(data.signals["feed.UInt8_output"], 7 + n)
    assert data.signals["feed.UInt64_output"][event + 1] == 5 + event + 1  # set at t = 0.1, out after the step
    assert data.signals["feed.Int8_output"][event + 1] == 1 + event + 1
    strings = list(data.signals["every.string_out"])
    assert strings[event] == f"in #{event}" and strings[event + 1] == f"later #{event + 1}"
    assert list(data.signals["feed.String_output"])[event + 1] == f"later #{event + 1} #{event + 1}"
    boolean = data.signals["every.boolean_out"]
    np.testing.assert_array_equal(boolean[: event + 1], (n % 2 == 0)[: event + 1])
    np.testing.assert_array_equal(boolean[event + 1 :], (n % 2 == 1)[event + 1 :])
    assert data.signals["feed.Binary_output"][0] == b"\xff\x00"


def test_arrays_take_nested_start_values_and_connect_whole(tmp_path, fmus):
    body = """connections = ["ss1.x -> ss2.w"]
[instances.ss1]
fmu = "{ss}"
start = {{ u = 1.0 }}
[instances.ss2]
fmu = "{ss}"
start = {{ A = [[0.0, 1.0], [-1.0, -0.1]], x0 = [0.5, 0.25] }}"""
    _, data = run_logged(tmp_path, scenario(tmp_path, fmus, body))
    theirs = simulate_fmu(
        fmus["ss"], stop_time=STEPS * 0.01, step_size=0.01, output_interval=0.01, start_values={"u": 1.0}
    )
    # fmpy steps by its own difference of times, not exactly h: the same to rounding
    np.testing.assert_allclose(data.signals["ss1.x"], theirs["x"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(data.signals["ss1.y"], theirs["y"], rtol=0, atol=1e-15)
    assert data.signals["ss1.x"].shape == (STEPS + 1, 2)
    # ss2 by hand: Euler with ss1's state as its disturbance (Gauss-Seidel: ss1 has stepped to t_k+1)
    a, x, h = np.array([[0.0, 1.0], [-1.0, -0.1]]), np.array([0.5, 0.25]), 0.01
    expected = [x.copy()]
    for k in range(STEPS):
        x = x + h * (a @ x + theirs["x"][k + 1])
        expected.append(x.copy())
    np.testing.assert_allclose(data.signals["ss2.x"], expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    "body, message",
    [
        (
            '[instances.ss]\nfmu = "{ss}"\nstart = {{ A = [1.0, 2.0, 3.0] }}',
            "[instances.ss.start]: A is a 2x2 array of Float64, got [1.0, 2.0, 3.0] (a list of shape 3)",
        ),
        (
            '[instances.ss]\nfmu = "{ss}"\nstart = {{ x0 = [[1.0], [2.0, 3.0]] }}',
            "[instances.ss.start]: x0 is a 2 array of Float64, got [[1.0], [2.0, 3.0]] (a list of shape none)",
        ),
        (
            '[instances.ss]\nfmu = "{ss}"\nstart = {{ u = [1.0] }}',
            "[instances.ss.start]: u is Float64 (a scalar), got [1.0]",
        ),
        (
            '[instances.feed]\nfmu = "{feed}"\nstart = {{ Int8_input = 300 }}',
            "[instances.feed.start]: Int8_input is Int8, 300 is outside [-128, 127]",
        ),
        (
            '[instances.feed]\nfmu = "{feed}"\nstart = {{ Boolean_input = 1 }}',
            "[instances.feed.start]: Boolean_input is Boolean, got 1",
        ),
        (
            'connections = ["ss.x -> feed.Float64_input"]\n[instances.ss]\nfmu = "{ss}"\n'
            '[instances.feed]\nfmu = "{feed}"',
            "connection 'ss.x -> feed.Float64_input': shapes differ (2 -> scalar); connect arrays of one shape",
        ),
        (
            'events = [{{ time = 0.1, variable = "feed.Int32_input", action = "ramp", value = 3, duration = 0.05 }}]\n'
            '[instances.feed]\nfmu = "{feed}"',
            "event at t = 0.1 targets 'feed.Int32_input' (Int32): only 'set' events write variables that are not "
            "floating-point",
        ),
        (
            'events = [{{ time = 0.1, variable = "feed.Int32_input", value = 2.5 }}]\n[instances.feed]\nfmu = "{feed}"',
            "event at t = 0.1 targets 'feed.Int32_input' (Int32): Int32_input is Int32, got 2.5",
        ),
        (
            'events = [{{ time = 0.1, variable = "ss.w", value = 1.0 }}]\n[instances.ss]\nfmu = "{ss}"',
            "event at t = 0.1: 'ss.w' is an array; events write scalars",
        ),
    ],
    ids=[
        "shape",
        "ragged",
        "scalar-given-list",
        "range",
        "type",
        "connection-shape",
        "ramp-integer",
        "event-type",
        "event-array",
    ],
)
def test_bad_typed_input_is_one_line_naming_the_variable(tmp_path, fmus, body, message):
    path = scenario(tmp_path, fmus, body, "bad")
    proc = run_cli("run", path, "--log", tmp_path / "bad.mcap")
    assert proc.returncode == 2 and proc.stderr == f"error: {path}: {message}\n", proc.stderr
    assert not (tmp_path / "bad.mcap").exists()  # nothing ran


def test_typed_scalars_round_trip_through_ssp_and_arrays_are_refused_by_name(tmp_path, fmus):
    body = """connections = ["every.integer_out -> feed.Int32_input", "every.boolean_out -> feed.Boolean_input",
  "every.string_out -> feed.String_input", "every.level_out -> feed.Enumeration_input"]
[instances.every]
fmu = "{every2}"
start = {{ level_in = 3, string_in = "ssp" }}
[instances.feed]
fmu = "{feed}"
start = {{ UInt8_input = 7, Int64_input = -5, Boolean_input = false }}"""
    path = scenario(tmp_path, fmus, body, "typed_ssp")
    archive = tmp_path / "typed.ssp"
    assert run_cli("export-ssp", path, archive).returncode == 0
    _, direct = run_logged(tmp_path, path)
    log = tmp_path / "from_ssp.mcap"
    assert run_cli("run", archive, "--log", log).returncode == 0
    through_ssp = read_log(log)
    assert set(through_ssp.signals) == set(direct.signals)
    for key, values in direct.signals.items():
        assert through_ssp.signals[key].dtype == values.dtype, key
        np.testing.assert_array_equal(through_ssp.signals[key], values, err_msg=key)
    arrays = scenario(
        tmp_path,
        fmus,
        'connections = ["ss1.x -> ss2.w"]\n[instances.ss1]\nfmu = "{ss}"\n[instances.ss2]\nfmu = "{ss}"',
        "arrays",
    )
    assert_one_line_error(run_cli("export-ssp", arrays, tmp_path / "a.ssp"), "'ss1.x' is an FMI 3.0 array", "SSP 1.0")
    wide = scenario(tmp_path, fmus, '[instances.feed]\nfmu = "{feed}"\nstart = {{ UInt64_input = 5000000000 }}', "wide")
    assert_one_line_error(run_cli("export-ssp", wide, tmp_path / "w.ssp"), "UInt64_input = 5000000000", "32-bit")


def test_the_python_api_reads_typed_and_array_signals(tmp_path, fmus):
    """read_log's Result: every type in its dtype, arrays (n, *shape), to_pandas a column per element."""
    import fuzzyslip

    log, _ = run_logged(
        tmp_path, scenario(tmp_path, fmus, '[instances.ss]\nfmu = "{ss}"\n[instances.feed]\nfmu = "{feed}"')
    )
    result = fuzzyslip.read_log(log)
    assert result.signals["ss"]["x"].values.shape == (STEPS + 1, 2)
    assert result.signals["feed"]["UInt64_output"].values.dtype == np.uint64
    frame = result.to_pandas()
    assert {"ss.x[1]", "ss.x[2]", "feed.Int32_array_output[3]", "feed.String_output"} <= set(frame.columns)
    np.testing.assert_array_equal(frame["ss.x[2]"].to_numpy(), result.signals["ss"]["x"].values[:, 1])
    assert frame["feed.String_output"].iloc[1] == "in #1"
