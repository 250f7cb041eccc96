"""The FMUs in a C host compiled with gcc against fmpy's FMI 2.0 headers, compared with fmpy."""

import numpy as np
import pytest

from fuzzyslip.cosim.archives import safe_extract
from fuzzyslip.cosim.fmu import FmuInstance
from fuzzyslip.models.catalogue import MODEL_NAMES
from fuzzyslip.models.native import TWIN_OF
from fuzzyslip.models.native_host import build_host, run_host

INPUTS = {
    "RobotPlant": {"tau_left": 1.5, "tau_right": 0.9, "rolling_resistance": 0.05},
    "ReducedPlant": {"tau_left": 1.5, "tau_right": 0.9},
    "IdealPlant": {"tau_left": 1.5, "tau_right": 0.9},
    "NativePlant": {"tau_left": 1.5, "tau_right": 0.9, "rolling_resistance": 0.05},
    "ReferenceTrajectory": {"shape": "figure_eight"},
    "KinematicController": {"x_d": 0.2, "y_d": 0.1, "v_d": 0.3, "omega_d": 0.1, "k_F": 8.0},
    "AdaptiveFuzzyController": {"v_cmd": 0.3, "omega_cmd": 0.1, "v_meas": 0.2, "robust": False},
}
INPUTS.update({twin: INPUTS[component] for component, twin in TWIN_OF.items() if twin not in INPUTS})
INPUTS["MujocoPlant"] = {"tau_left": 1.5, "tau_right": 0.9, "rolling_resistance": 0.05}
INPUTS["FuzzySlipController"] = {"x": -0.02, "v_meas": 0.2, "trajectory_shape": "figure_eight", "fuzzy_robust": False}


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    return build_host(tmp_path_factory.mktemp("host"))


def fmpy_run(fmu, extract_root, stop, h, assignments):
    inst = FmuInstance("host", fmu, extract_root)
    inst.instantiate()
    inst.call("setupExperiment", None, 0.0, stop)
    for k, v in assignments.items():
        inst.set_value(k, v)
    inst.call("enterInitializationMode")
    inst.call("exitInitializationMode")
    inst.initialized = True
    md = inst.model_description
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    vrs = [v.valueReference for v in outputs]
    rows = []
    n = int(round(stop / h))
    for k in range(n + 1):
        rows.append([k * h] + inst.call("getReal", vrs))
        if k < n:
            inst.call("doStep", k * h, h)
    inst.close()
    return ["time"] + [v.name for v in outputs], np.array(rows)


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_c_host_matches_fmpy(host, fmu_dir, model, tmp_path):
    fmu = fmu_dir / f"{model}.fmu"
    unzip = safe_extract(fmu, tmp_path / "unzipped")
    csv = tmp_path / "out.csv"
    proc = run_host(host, unzip, 1.0, 0.001, csv, INPUTS[model])
    assert proc.returncode == 0, proc.stderr
    header = csv.read_text().splitlines()[0].split(",")
    native = np.loadtxt(csv, delimiter=",", skiprows=1)
    names, reference = fmpy_run(fmu, tmp_path / "fmpy", 1.0, 0.001, INPUTS[model])
    assert header == names
    assert native.shape == reference.shape == (1001, len(names))
    np.testing.assert_array_equal(native, reference)
    assert np.abs(native[-1, 1:]).max() > 0  # the FMU computed something


def test_c_host_reports_unknown_variables(host, fmu_dir, tmp_path):
    unzip = safe_extract(fmu_dir / "RobotPlant.fmu", tmp_path / "u")
    proc = run_host(host, unzip, 0.01, 0.001, tmp_path / "o.csv", {"tau_lef": 1.0})
    assert proc.returncode == 1 and "no FMU has a variable 'tau_lef'" in proc.stderr


def test_native_plant_needs_no_python(host, fmu_dir, tmp_path):
    """The C plant runs in the C host with no libpython preloaded and no PYTHONPATH."""
    import os
    import subprocess

    unzip = safe_extract(fmu_dir / "NativePlant.fmu", tmp_path / "u")
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME")}
    proc = subprocess.run(
        [str(host), str(unzip), "1.0", "0.001", str(tmp_path / "n.csv"), "tau_left=1.0", "tau_right=1.0"],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    native = np.loadtxt(tmp_path / "n.csv", delimiter=",", skiprows=1)
    assert native.shape[0] == 1001 and native[-1, 1] > 0.05  # x moved forward
    assert "libpython" not in (unzip / "binaries").joinpath("linux64", "NativePlant.so").read_bytes().decode("latin1")
