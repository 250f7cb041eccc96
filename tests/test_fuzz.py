"""Property-based fuzzing (Hypothesis) of every file a user hands us: damaged logs into `metrics`
and `export-csv`, mutated scenario files into `run`, mutated sweep designs and calibrations into
their readers, hostile FMU and SSP archives into `info` and `run`. The property (tests/fuzzing.py,
`check_answer`): exit 0, 2, 3 or 4, no traceback, no internal error, no crash, no hang, a failure
in one line naming the file, nothing written outside the case's folder.

The example budget is fixed and the seeds derandomized, so the suite runs the same cases every
time in well under a minute; the long campaign is benchmarks/fuzz_campaign.py. Every input
Hypothesis (or the campaign) found to break a property is kept below as an explicit example.
"""

import shutil
from pathlib import Path

import pytest
from conftest import SCENARIOS, run_cli
from fuzzing import (
    check_answer,
    damaged_logs,
    hostile_archives,
    log_layout,
    mutated_text,
    run_case,
    run_isolated,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

FUZZ = settings(
    derandomize=True,  # the same cases every run (the campaign draws fresh ones)
    database=None,
    deadline=None,  # run_isolated has its own time limit, which reports a hang
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow, HealthCheck.data_too_large],
)


# ------------------------------------------------------------------------------------ logs
@pytest.fixture(scope="module")
def base_log(tmp_path_factory, fmu_dir):
    from test_streaming import small_chunk_log

    with pytest.MonkeyPatch.context() as monkeypatch:
        log = small_chunk_log(tmp_path_factory.mktemp("fuzz_log") / "base.mcap", fmu_dir, monkeypatch, stop=0.4)
    data = log.read_bytes()
    return data, log_layout(data)


LOG_COMMANDS = (
    ("metrics", "log.mcap"),
    ("metrics", "log.mcap", "--json"),
    ("export-csv", "log.mcap", "--out", "out/x.csv"),
)


def test_damaged_logs_are_read_as_far_as_they_are_intact_or_refused_in_one_line(base_log, tmp_path):
    data, layout = base_log

    @settings(FUZZ, max_examples=60)
    @given(damaged=damaged_logs(data, layout), command=st.sampled_from(LOG_COMMANDS))
    def case(damaged, command):
        (tmp_path / "out").mkdir(exist_ok=True)
        run_case(
            tmp_path / "case", list(command), {"log.mcap": damaged}, ("log.mcap",), f"{command[0]} of a damaged log"
        )

    case()


def test_regressions_found_by_fuzzing_logs(base_log, tmp_path):
    """The damaged logs the first fuzzing pass broke (issue 33) and what Hypothesis found since:
    each an internal error then, an answer now."""
    data, layout = base_log
    first_chunk, first_length = layout.chunks[0]
    third_chunk = layout.chunks[2][0]
    flipped_first = bytearray(data[: third_chunk + 100])  # the summary gone, the first chunk's bytes changed
    flipped_first[first_chunk + first_length // 2] ^= 0xFF
    substituted = data.index(b"substituted\x02\x00\x00\x00[]") + 15
    name_key = data.index(b"\x04\x00\x00\x00name")
    cases = {
        "the campaign: no channel left readable (the summary cut off, the first chunk damaged)": bytes(flipped_first),
        "the campaign: a metadata value that is no JSON": data[:substituted] + b"#" + data[substituted + 1 :],
        "the campaign: the scenario record without its name": data[:name_key]
        + b"\x04\x00\x00\x00nome"
        + data[name_key + 8 :],
        "every chunk's bytes changed": bytes(b ^ 0x55 if first_chunk <= i else b for i, b in enumerate(data)),
        "a chunk's record length beyond the file": data[: first_chunk + 1] + b"\xff" * 8 + data[first_chunk + 9 :],
        "only the magic": data[:8],
        "the magic and a header": data[:40],
        "the summary cut off": data[: len(data) - 200],
    }
    for label, damaged in cases.items():
        for command in LOG_COMMANDS:
            run_case(tmp_path / "case", list(command), {"log.mcap": damaged}, ("log.mcap",), label)


# ------------------------------------------------------------------------------ scenarios
@pytest.fixture(scope="module")
def short_scenario_text():
    text = (SCENARIOS / "paper_case1.toml").read_text()
    return text.replace("stop_time = 23.0", "stop_time = 0.05").replace("time = 12.0", "time = 0.02")


def test_mutated_scenario_files_run_or_are_refused_in_one_line(short_scenario_text, tmp_path, fmu_dir):
    @settings(FUZZ, max_examples=40)
    @given(mutated=mutated_text(short_scenario_text))
    def case(mutated):
        argv = ["run", "case.toml", "--native", "--fmu-dir", fmu_dir, "--log", "out/run.mcap"]
        run_case(tmp_path / "case", argv, {"case.toml": mutated}, ("case.toml", "--", "[", "instance", "events"), "run")

    case()


def test_regressions_found_by_fuzzing_scenarios(short_scenario_text, tmp_path, fmu_dir):
    """The scenario files the campaign broke (an internal error each then, a one-line answer now)."""
    cases = {
        "the campaign: a stop time of 1e308 (infinitely many steps)": short_scenario_text.replace(
            "stop_time = 0.05", "stop_time = 1e308"
        ),
    }
    argv = ["run", "case.toml", "--native", "--fmu-dir", fmu_dir, "--log", "out/run.mcap"]
    for label, text in cases.items():
        answer = run_case(tmp_path / "case", argv, {"case.toml": text.encode()}, ("case.toml",), label)
        assert answer.code == 2 and "more than the 1e+12 fuzzyslip runs" in answer.stderr


DESIGN = """[sweep]
name = "fuzz"
scenario = "paper_case1.toml"
stop_time = 0.5
mode = "grid"
runner = "in-process"

[parameters]
"fuzzy.gamma_v" = [400.0, 1600.0]
"events[0].value" = [0.03]
"""


def _load_study_file(kind: str, path: str) -> int:
    """``kind``'s reader on ``path`` as the command does before it runs anything: 0, or 2 with
    the one-line error (any other exception is left to the harness: an internal error)."""
    import sys

    from fuzzyslip.cosim.errors import FuzzyslipError
    from fuzzyslip.studies.calibrate import load_calibration
    from fuzzyslip.studies.sweep import load_design

    try:
        (load_design if kind == "design" else load_calibration)(Path(path))
    except FuzzyslipError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


@pytest.mark.parametrize("kind", ["design", "calibration"])
def test_mutated_study_files_are_read_or_refused_in_one_line(kind, tmp_path):
    text = DESIGN if kind == "design" else (SCENARIOS / "calibrate_paper.toml").read_text()
    shutil.copy(SCENARIOS / "paper_case1.toml", tmp_path / "paper_case1.toml")
    shutil.copy(SCENARIOS / "paper_case2.toml", tmp_path / "paper_case2.toml")

    @settings(FUZZ, max_examples=40)
    @given(mutated=mutated_text(text))
    def case(mutated):
        study = tmp_path / f"{kind}.toml"
        study.write_bytes(mutated)
        answer = run_isolated(lambda: _load_study_file(kind, str(study)), tmp_path)
        check_answer(answer, (f"{kind}.toml", "paper_case"), kind)

    case()


def test_regressions_found_by_fuzzing_study_files(tmp_path):
    """The calibrations the campaign broke (a file name that is a number, a date, a table)."""
    text = (SCENARIOS / "calibrate_paper.toml").read_text()
    shutil.copy(SCENARIOS / "paper_case1.toml", tmp_path / "paper_case1.toml")
    shutil.copy(SCENARIOS / "paper_case2.toml", tmp_path / "paper_case2.toml")
    study = tmp_path / "calibration.toml"
    for value in ("7", "nan", "1979-05-27", "{ x = 1 }"):
        study.write_text(text.replace('scenario = "paper_case2.toml"', f"scenario = {value}"))
        answer = run_isolated(lambda: _load_study_file("calibration", str(study)), tmp_path)
        check_answer(answer, ("calibration.toml",), f"scenario = {value}")
        assert answer.code == 2 and "targets[1].scenario must be a file name (a string)" in answer.stderr


def test_a_device_is_no_file_of_ours(tmp_path):
    """The campaign's hang: a design naming /dev/zero as its scenario read it forever. Every reader
    refuses a file that is not a regular one, whatever it is handed as."""
    study = tmp_path / "design.toml"
    study.write_text(DESIGN.replace('scenario = "paper_case1.toml"', 'scenario = "/dev/zero"'))
    answer = run_isolated(lambda: _load_study_file("design", str(study)), tmp_path, timeout=20)
    check_answer(answer, ("/dev/zero",), "a design naming /dev/zero")
    assert "not a regular file" in answer.stderr
    for argv in (["run", "/dev/zero"], ["metrics", "/dev/zero"], ["export-csv", "/dev/zero"], ["info", "/dev/zero"]):
        answer = run_isolated(argv, tmp_path, timeout=20)
        check_answer(answer, ("/dev/zero",), " ".join(argv))
        assert answer.code == 2 and "not a regular file" in answer.stderr


# ------------------------------------------------------------------------------- archives
def test_hostile_fmus_are_refused_in_one_line_and_extract_nothing_outside(tmp_path, fmu_dir):
    data = (fmu_dir / "NativePlant.fmu").read_bytes()

    @settings(FUZZ, max_examples=24)
    @given(hostile=hostile_archives(data, "modelDescription.xml"), command=st.sampled_from(("info", "run")))
    def case(hostile, command):
        argv = (
            ["info", "plant.fmu"]
            if command == "info"
            else ["run", "paper_case1", "--native", "--plant", "plant.fmu", "--stop-time", "0.02",
                  "--fmu-dir", fmu_dir, "--log", "out/run.mcap"]
        )  # fmt: skip
        run_case(tmp_path / "case", argv, {"plant.fmu": hostile}, ("plant.fmu", "plant"), f"{command} of an FMU")

    case()


@pytest.fixture(scope="module")
def base_ssp(tmp_path_factory, fmu_dir):
    out = tmp_path_factory.mktemp("fuzz_ssp") / "base.ssp"
    text = (SCENARIOS / "paper_case1.toml").read_text().replace("stop_time = 23.0", "stop_time = 0.05")
    scenario = out.parent / "short.toml"
    scenario.write_text(text.replace("time = 12.0", "time = 0.02"))
    proc = run_cli("export-ssp", scenario, out, "--native", "--fmu-dir", fmu_dir)
    assert proc.returncode == 0, proc.stderr
    return out.read_bytes()


def test_hostile_ssp_archives_are_refused_in_one_line(base_ssp, tmp_path):
    @settings(FUZZ, max_examples=16)
    @given(hostile=hostile_archives(base_ssp, "SystemStructure.ssd", binary_dir="resources/"))
    def case(hostile):
        argv = ["run", "system.ssp", "--log", "out/run.mcap"]
        run_case(tmp_path / "case", argv, {"system.ssp": hostile}, ("system.ssp", "SystemStructure"), "run of an SSP")

    case()


def test_regressions_found_by_fuzzing_ssp(base_ssp, tmp_path):
    """The SSP archive the campaign broke: an annotation whose algorithm was garbled ran into a
    KeyError; every annotation value is checked now."""
    from fuzzing import _members, _replace

    ssd = dict((info.filename, content) for info, content in _members(base_ssp))["SystemStructure.ssd"].decode()
    for old, new in (("gauss-seidel", "gaus--seidel"), ("&quot;order&quot;: [", "&quot;order&quot;: [&quot;x&quot;, ")):
        assert old in ssd, old
        hostile = _replace(_members(base_ssp), "SystemStructure.ssd", ssd.replace(old, new, 1).encode())
        argv = ["run", "system.ssp", "--log", "out/run.mcap"]
        answer = run_case(tmp_path / "case", argv, {"system.ssp": hostile}, ("system.ssp",), f"annotation {new}")
        assert answer.code == 2 and "the fuzzyslip annotation's" in answer.stderr
