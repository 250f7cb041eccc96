"""Plant contract, substitute plants and swapping a plant without editing the scenario."""

import json

import pytest
from conftest import SCENARIOS, run_cli

from fuzzyslip import FuzzyslipError
from fuzzyslip.cosim.log_reader import read_log_metadata
from fuzzyslip.models.build import FmuBuilder, rewrite_model_description
from fuzzyslip.models.contract import check_plant
from fuzzyslip.paper.run import run_fmi
from fuzzyslip.paper.scenarios import load_scenario, plant_substituted, with_plant

# A foreign plant: a kinematic unicycle with the contract's names, none of the optional ones.
FOREIGN = """
from pythonfmu import Fmi2Causality, Fmi2Slave, Real
import math


class {name}(Fmi2Slave):
    description = "third-party kinematic plant for contract tests"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for v in ("tau_left", "tau_right", "x", "y", "phi", "v_meas", "omega_meas"):
            setattr(self, v, 0.0)
        for v in ("tau_left", "tau_right"):
            self.register_variable(Real(v, causality=Fmi2Causality.input, description="side torque"))
        for v in {outputs}:
            self.register_variable(Real(v, causality=Fmi2Causality.output, description="pose or velocity"))

    def do_step(self, t, h):
        # first-order velocity response to the torques, then integrate the pose
        self.v_meas += h * (0.5 * (self.tau_left + self.tau_right) - 2.0 * self.v_meas)
        self.omega_meas += h * (2.0 * (self.tau_right - self.tau_left) - 4.0 * self.omega_meas)
        self.x += h * self.v_meas * math.cos(self.phi)
        self.y += h * self.v_meas * math.sin(self.phi)
        self.phi += h * self.omega_meas
        return True
"""
CONTRACT_UNITS = {
    "tau_left": "N.m",
    "tau_right": "N.m",
    "x": "m",
    "y": "m",
    "phi": "rad",
    "v_meas": "m/s",
    "omega_meas": "rad/s",
}


def build_foreign(folder, name, outputs=("x", "y", "phi", "v_meas", "omega_meas"), units=CONTRACT_UNITS):
    script = folder / f"{name}.py"
    script.write_text(FOREIGN.format(name=name, outputs=repr(tuple(outputs))))
    fmu = FmuBuilder.build_FMU(script, dest=folder)
    rewrite_model_description(fmu, units)
    return fmu


@pytest.mark.parametrize("model", ["RobotPlant", "ReducedPlant", "IdealPlant", "NativePlant"])
def test_our_plants_meet_the_contract(fmu_dir, model):
    proc = run_cli("check-plant", fmu_dir / f"{model}.fmu")
    assert proc.returncode == 0, proc.stdout
    assert "meets the plant contract" in proc.stdout
    assert "optional offered: tau_dist_left" in proc.stdout


def test_contract_violations_are_reported(tmp_path):
    no_phi = build_foreign(tmp_path, "NoPhi", outputs=("x", "y", "v_meas", "omega_meas"))
    proc = run_cli("check-plant", no_phi)
    assert proc.returncode == 1
    assert "violates the plant contract" in proc.stdout and "'phi' missing" in proc.stdout
    wrong_unit = build_foreign(tmp_path, "WrongUnit", units={**CONTRACT_UNITS, "tau_left": "N"})
    report = check_plant(wrong_unit)
    assert not report.ok
    assert report.violations == ["'tau_left' has unit 'N', must be 'N.m'"]


def test_orchestrator_refuses_a_plant_that_violates_the_contract(tmp_path, fmu_dir):
    no_phi = build_foreign(tmp_path, "NoPhi2", outputs=("x", "y", "v_meas", "omega_meas"))
    scenario = with_plant(load_scenario(SCENARIOS / "paper_case1.toml"), str(no_phi)).with_overrides(stop_time=0.1)
    with pytest.raises(FuzzyslipError, match="violates the plant contract: 'phi' missing"):
        run_fmi(scenario, tmp_path / "x.mcap", fmu_dir)


def test_foreign_plant_swaps_in_without_editing(tmp_path, fmu_dir):
    foreign = build_foreign(tmp_path, "Foreign")
    log = tmp_path / "foreign.mcap"
    proc = run_cli(
        "run",
        SCENARIOS / "paper_case1.toml",
        "--plant",
        foreign,
        "--fmu-dir",
        fmu_dir,
        "--log",
        log,
        "--stop-time",
        "2",
    )
    assert proc.returncode == 0, proc.stderr
    # the swap and what it dropped are said on stdout, and the paper's row is not set beside it
    assert f"plant: instance 'plant' swapped for {foreign}" in proc.stdout
    assert (
        "dropped with the plant swap: event at t = 12.0: 'plant.rolling_resistance' left out, the substituted "
        "plant (Foreign.fmu) does not offer it"
    ) in proc.stdout
    assert "paper case 1" not in proc.stdout and "its plant is swapped (Foreign)" in proc.stdout
    notes = read_log_metadata(log)["fuzzyslip.substitution"]
    assert any("rolling_resistance" in n for n in notes.values())
    fmus = json.loads(read_log_metadata(log)["fuzzyslip.fmus"]["plant"])
    assert fmus["modelName"] == "Foreign"


def test_scenario_key_selects_the_plant(tmp_path, fmu_dir):
    text = (
        (SCENARIOS / "paper_case1.toml")
        .read_text()
        .replace('name = "paper_case1"', 'name = "ideal"\nplant = "IdealPlant"')
    )
    path = tmp_path / "ideal.toml"
    path.write_text(text)
    scenario = load_scenario(path).with_overrides(stop_time=1.0)
    assert scenario.instances["plant"].model == "IdealPlant" and plant_substituted(scenario)
    result = run_fmi(scenario, tmp_path / "ideal.mcap", fmu_dir)
    assert result.indices["samples"] == 1000


@pytest.mark.parametrize("model", ["ReducedPlant", "IdealPlant", "NativePlant"])
def test_substitute_plants_run_the_paper_case(fmu_dir, tmp_path, model):
    scenario = with_plant(load_scenario(SCENARIOS / "paper_case1.toml"), model).with_overrides(stop_time=8.0)
    result = run_fmi(scenario, tmp_path / f"{model}.mcap", fmu_dir)
    assert result.indices["max"]["e_x"] < 0.05 and result.indices["max"]["e_phi"] < 0.1
