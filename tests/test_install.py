"""fuzzyslip as a normal package: a wheel installed into a fresh venv builds its FMUs and runs from an empty folder."""

import os
import subprocess
import sys
import sysconfig
import venv

from conftest import REPO


def test_wheel_installs_builds_and_runs_outside_the_checkout(tmp_path):
    wheels = tmp_path / "wheels"
    built = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-w", str(wheels), str(REPO)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert built.returncode == 0, built.stderr[-2000:]
    wheel = next(wheels.glob("fuzzyslip-*.whl"))
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    # the dependencies come from this test environment's site-packages, as a plain path: its
    # .pth files (among them the editable install of the checkout) are not processed
    site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    with open(os.path.join(site, "test_dependencies.pth"), "w") as handle:
        handle.write(sysconfig.get_paths()["purelib"] + "\n")
    installed = subprocess.run(
        [str(python), "-m", "pip", "install", "--no-deps", "--no-index", str(wheel)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert installed.returncode == 0, installed.stderr[-2000:]
    empty = tmp_path / "elsewhere"
    empty.mkdir()
    # the default FMU cache under XDG_CACHE_HOME, whatever FMU folder the caller's shell names
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "FUZZYSLIP_FMU_DIR")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    fuzzyslip = env_dir / "bin" / "fuzzyslip"
    where = subprocess.run(
        [
            str(python),
            "-c",
            "import fuzzyslip, fuzzyslip_models; print(fuzzyslip.__file__); print(fuzzyslip_models.__file__)",
        ],
        capture_output=True,
        text=True,
        cwd=empty,
        env=env,
    )
    assert where.returncode == 0 and str(REPO) not in where.stdout, where.stdout + where.stderr
    build = subprocess.run([str(fuzzyslip), "build"], capture_output=True, text=True, cwd=empty, env=env, timeout=900)
    assert build.returncode == 0, build.stdout[-2000:] + build.stderr[-2000:]
    fmus = tmp_path / "cache" / "fuzzyslip"
    assert len(list(fmus.rglob("*.fmu"))) >= 10
    run = subprocess.run(
        [str(fuzzyslip), "run", "paper_case1", "--stop-time", "0.5", "--json"],
        capture_output=True,
        text=True,
        cwd=empty,
        env=env,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr
    assert (empty / "out" / "paper_case1.mcap").exists()
    # the compiled stepping loop's source ships in the wheel and builds into the cache
    assert list((fmus / "stepper").glob("stepper-*"))
    assert sorted(p.name for p in empty.iterdir()) == ["out"]  # nothing built in the current folder
