"""The win64 binaries of our native FMUs, run: the C host cross-compiled with mingw-w64 runs the
paper case's closed loop (the four native twins, and FuzzySlipController with the native plant)
under Wine on their Windows DLLs (FMI 2.0
binaries/win64, FMI 3.0 binaries/x86_64-windows), and every output equals the Linux run of
the same host to 1e-9 of its range (the plant's accelerations: 1e-8, docs/fmus.md)."""

import shutil

import pytest

from fuzzyslip.cosim.c_build import WIN64_COMPILER
from fuzzyslip.models.build import build_fmus
from fuzzyslip.models.catalogue import model_variables
from fuzzyslip.models.native import TWIN_OF
from fuzzyslip.models.wine import compare_windows_to_linux, wine_command
from fuzzyslip.paper.scenarios import load_scenario

# a_x, a_y: sums of eight contact forces that nearly cancel (docs/fmus.md, "Windows")
LOOSER = {("plant", "a_x"): 1e-8, ("plant", "a_y"): 1e-8}


@pytest.mark.parametrize("case, fmi_version", [("paper_case1", 2), ("paper_case1_controller", 3)])
def test_the_paper_case_on_the_win64_dlls_under_wine_equals_linux(tmp_path, fmi_version, case):
    """The four native twins through FMI 2.0, and the controller FMU with the native plant through
    FMI 3.0: each DLL's C code and each FMI API once under Wine (the four combinations cost the
    suite a minute more and ran the same code twice)."""
    assert shutil.which(WIN64_COMPILER) and wine_command(), "mingw-w64 and Wine are needed (.ci/run installs them)"
    scenario = load_scenario(case).with_models(TWIN_OF)
    fmus = build_fmus(
        tmp_path / "fmus", sorted({spec.model for spec in scenario.instances.values()}), fmi_version=fmi_version
    )
    results = compare_windows_to_linux(
        scenario,
        {name: fmus[spec.model] for name, spec in scenario.instances.items()},
        tmp_path / "run",
        stop_time=23.0,
    )
    outputs = {
        (name, v.name)
        for name, spec in scenario.instances.items()
        for v in model_variables(spec.model)
        if v.causality == "output" and v.type_name == "Real"
    }
    assert {(r.instance, r.output) for r in results} == outputs  # every Real output compared
    worse = [r for r in results if r.relative > LOOSER.get((r.instance, r.output), 1e-9)]
    assert not worse, worse
    # some outputs are the same doubles, and not all: the two runs really ran two C runtimes
    assert any(r.bit_equal for r in results) and not all(r.bit_equal for r in results)


def test_mujoco_plant_on_its_win64_dll_and_mujoco_dll_under_wine_equals_linux(tmp_path, fmi_version=2):
    """MujocoPlant's Windows binaries (its DLL and the mujoco.dll of the Windows wheel, opened from
    the FMU's own folder) with the native controllers, 5 s of case 1: every output within 1e-8 of
    its range of the Linux run. Two builds of MuJoCo (MSVC's and gcc's) differ in their last bits;
    over the arc MuJoCo's sliding contacts amplify that, so the comparison stops on the straight.
    FMI 2.0 only: the DLL's FMI 3.0 API is the twins' (run under Wine above), and MujocoPlant's
    FMI 3.0 build equals its FMI 2.0 one on Linux (tests/test_mujoco.py)."""
    assert shutil.which(WIN64_COMPILER) and wine_command(), "mingw-w64 and Wine are needed (.ci/run installs them)"
    scenario = load_scenario("paper_case1_mujoco").with_models(TWIN_OF)
    fmus = build_fmus(
        tmp_path / "fmus", sorted({spec.model for spec in scenario.instances.values()}), fmi_version=fmi_version
    )
    results = compare_windows_to_linux(
        scenario, {name: fmus[spec.model] for name, spec in scenario.instances.items()}, tmp_path / "run", stop_time=5.0
    )
    plant_outputs = {v.name for v in model_variables("MujocoPlant") if v.causality == "output"}
    assert {r.output for r in results if r.instance == "plant"} == plant_outputs
    worse = [r for r in results if r.relative > 1e-8]
    assert not worse, worse
    assert not all(r.bit_equal for r in results)  # two MuJoCo builds really ran
