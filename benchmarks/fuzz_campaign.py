"""The long fuzzing campaign: the suite's properties (tests/test_fuzz.py) with fresh random cases,
a number per target or a time budget, outside the suite (docs/reliability.md, "Fuzzing").

    python benchmarks/fuzz_campaign.py [--cases 2000] [--minutes 60] [--seed S] [--targets logs,scenarios,...]

Targets: ``logs`` (damaged logs into metrics and export-csv), ``scenarios`` (mutated scenario files
into run), ``designs`` and ``calibrations`` (mutated study files into their readers), ``fmus``
(hostile FMU archives into info and run), ``ssp`` (hostile SSP archives into run). Prints, per
target, the cases run and every failure (the property, the command, the case's bytes saved under
``--out``), and exits 1 if any case failed.
"""

from __future__ import annotations

import argparse
import json
import random
import shutil
import sys
import tempfile
import time
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from fuzzing import damaged_logs, hostile_archives, log_layout, mutated_text, run_case  # noqa: E402 - tests/
from hypothesis import HealthCheck, Phase, given, settings  # noqa: E402
from hypothesis import seed as reproducible  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

TARGETS = ("logs", "scenarios", "designs", "calibrations", "fmus", "ssp")


def prepare(folder: Path, fmu_dir: Path) -> dict:
    """The real inputs every target mutates: a log of many chunks, a short scenario, the study
    files, our native plant FMU and an SSP archive of the native paper case."""
    import subprocess

    import pytest

    from fuzzyslip.models.build import build_fmus

    sys.path.insert(0, str(ROOT / "tests"))
    from test_fuzz import DESIGN
    from test_streaming import small_chunk_log

    build_fmus(fmu_dir)
    with pytest.MonkeyPatch.context() as monkeypatch:
        log = small_chunk_log(folder / "base.mcap", fmu_dir, monkeypatch, stop=0.4)
    text = (ROOT / "scenarios" / "paper_case1.toml").read_text()
    short = text.replace("stop_time = 23.0", "stop_time = 0.05").replace("time = 12.0", "time = 0.02")
    (folder / "short.toml").write_text(short)
    ssp = folder / "base.ssp"
    subprocess.run(
        [sys.executable, "-m", "fuzzyslip", "export-ssp", str(folder / "short.toml"), str(ssp), "--native",
         "--fmu-dir", str(fmu_dir)],
        check=True, capture_output=True,
    )  # fmt: skip
    for name in ("paper_case1.toml", "paper_case2.toml"):
        (folder / name).write_text((ROOT / "scenarios" / name).read_text())
    return {
        "log": log.read_bytes(),
        "scenario": short,
        "design": DESIGN,
        "calibration": (ROOT / "scenarios" / "calibrate_paper.toml").read_text(),
        "fmu": (fmu_dir / "NativePlant.fmu").read_bytes(),
        "ssp": ssp.read_bytes(),
    }


def cases_of(target: str, base: dict, fmu_dir: Path, study_dir: Path):
    """``(strategy, make_case)``: ``make_case(value)`` gives ``(argv or callable, inputs, names, label)``."""
    if target == "logs":
        commands = (("metrics", "log.mcap"), ("metrics", "log.mcap", "--json"),
                    ("export-csv", "log.mcap", "--out", "out/x.csv"))  # fmt: skip
        strategy = st.tuples(damaged_logs(base["log"], log_layout(base["log"])), st.sampled_from(commands))
        return strategy, lambda v: (list(v[1]), {"log.mcap": v[0]}, ("log.mcap",), v[1][0])
    if target == "scenarios":
        argv = ["run", "case.toml", "--native", "--fmu-dir", str(fmu_dir), "--log", "out/run.mcap"]
        names = ("case.toml", "--", "[", "instance", "events")
        return mutated_text(base["scenario"]), lambda v: (argv, {"case.toml": v}, names, "run")
    if target in ("designs", "calibrations"):
        from test_fuzz import _load_study_file

        kind = target[:-1]
        study = study_dir / f"{kind}.toml"

        def make(value):
            study.write_bytes(value)
            return (lambda: _load_study_file(kind, str(study))), {}, (f"{kind}.toml", "paper_case"), kind

        return mutated_text(base[kind]), make
    if target == "fmus":
        run = ["run", "paper_case1", "--native", "--plant", "plant.fmu", "--stop-time", "0.02", "--fmu-dir",
               str(fmu_dir), "--log", "out/run.mcap"]  # fmt: skip
        strategy = st.tuples(hostile_archives(base["fmu"], "modelDescription.xml"), st.booleans())
        return strategy, lambda v: (
            ["info", "plant.fmu"] if v[1] else run,
            {"plant.fmu": v[0]},
            ("plant.fmu", "plant"),
            "fmu",
        )
    if target == "ssp":
        argv = ["run", "system.ssp", "--log", "out/run.mcap"]
        strategy = hostile_archives(base["ssp"], "SystemStructure.ssd", binary_dir="resources/")
        return strategy, lambda v: (argv, {"system.ssp": v}, ("system.ssp", "SystemStructure"), "ssp")
    raise SystemExit(f"unknown target {target!r}: one of {', '.join(TARGETS)}")


def campaign(target: str, base: dict, fmu_dir: Path, cases: int, seconds: float, seed: int, out: Path) -> dict:
    work_root = Path(tempfile.mkdtemp(prefix=f"fuzz_{target}_"))
    (work_root / "study").mkdir()
    for name in ("paper_case1.toml", "paper_case2.toml"):
        (work_root / "study" / name).write_text((ROOT / "scenarios" / name).read_text())
    strategy, make = cases_of(target, base, fmu_dir, work_root / "study")
    stats = {"target": target, "cases": 0, "exits": {}, "failures": [], "seconds": 0.0, "slowest_s": 0.0}
    deadline = time.monotonic() + seconds

    @settings(
        max_examples=cases,
        database=None,
        deadline=None,
        phases=[Phase.generate],  # fresh cases only: no shrinking (a failure's bytes are kept as they are)
        suppress_health_check=list(HealthCheck),
    )
    @given(value=strategy)
    def one(value):
        if time.monotonic() > deadline:
            return
        argv, inputs, names, label = make(value)
        stats["cases"] += 1
        try:
            answer = run_case(work_root / "case", argv, inputs, names, label, None if inputs else work_root / "study")
            outcome = f"exit {answer.code}"
            stats["slowest_s"] = max(stats["slowest_s"], answer.wall_s)
        except AssertionError as failure:
            outcome = "failed"
            index = len(stats["failures"])
            saved = out / f"{target}_{index}"
            saved.mkdir(parents=True, exist_ok=True)
            for name, data in inputs.items():
                (saved / name).write_bytes(data)
            if not inputs and isinstance(value, bytes):
                (saved / "input.toml").write_bytes(value)
            stats["failures"].append({"case": str(saved), "argv": [str(a) for a in argv] if isinstance(argv, list)
                                      else "reader", "failure": str(failure)[:2000]})  # fmt: skip
        stats["exits"][outcome] = stats["exits"].get(outcome, 0) + 1

    start = time.monotonic()
    try:
        reproducible(seed)(one)()
    except Exception:  # a failure of the harness itself, not of a case
        traceback.print_exc()
        stats["harness_error"] = traceback.format_exc(limit=3)
    stats["seconds"] = time.monotonic() - start
    shutil.rmtree(work_root, ignore_errors=True)
    return stats


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", type=int, default=2000, help="cases per target (default 2000)")
    parser.add_argument("--minutes", type=float, default=60.0, help="time budget per target")
    parser.add_argument("--targets", default=",".join(TARGETS))
    parser.add_argument("--seed", type=int, default=None, help="Hypothesis seed (default: fresh)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/out/fuzz"))
    parser.add_argument("--fmu-dir", type=Path, default=None)
    args = parser.parse_args(argv)
    from fuzzyslip.models.fmu_dirs import DEFAULT_FMU_DIR

    fmu_dir = args.fmu_dir or DEFAULT_FMU_DIR
    args.out.mkdir(parents=True, exist_ok=True)
    seed = args.seed if args.seed is not None else random.randrange(2**32)
    with tempfile.TemporaryDirectory(prefix="fuzz_base_") as tmp:
        base = prepare(Path(tmp), fmu_dir)
        results = []
        for target in args.targets.split(","):
            print(f"{target}: up to {args.cases} cases or {args.minutes:g} min (seed {seed}) ...", flush=True)
            stats = campaign(target, base, fmu_dir, args.cases, 60 * args.minutes, seed, args.out)
            results.append(stats)
            print(
                f"{target}: {stats['cases']} cases in {stats['seconds']:.0f} s (slowest {stats['slowest_s']:.1f} s), "
                f"{len(stats['failures'])} failed; answers: "
                + ", ".join(f"{k}: {v}" for k, v in sorted(stats["exits"].items())),
                flush=True,
            )
            for failure in stats["failures"][:10]:
                print(f"  {failure['case']}: {failure['failure'][:300]}", flush=True)
    (args.out / "campaign.json").write_text(json.dumps({"seed": seed, "targets": results}, indent=1))
    return 1 if any(r["failures"] or r.get("harness_error") for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
