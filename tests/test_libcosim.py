"""An independent master: OSP's libcosim (C++, through libcosimpy) runs our export-ssp of the
paper case, with the pythonfmu FMUs and with the native twins, to 11 s at 1 ms (before the
event: SSP 1.0 carries none), and its six indices equal our Jacobi run's to 1e-9 (libcosim
steps every slave, then transfers, as Jacobi does)."""

import dataclasses

import numpy as np
import pytest
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

from fuzzyslip.cosim.archives import safe_extract
from fuzzyslip.cosim.log_reader import read_log
from fuzzyslip.cosim.ssp import export_ssp, scenario_from_ssp
from fuzzyslip.models.catalogue import CATALOGUE
from fuzzyslip.models.native import TWIN_OF
from fuzzyslip.paper.indices import indices_from_signals
from fuzzyslip.paper.run import fmu_paths, run_fmi
from fuzzyslip.paper.scenarios import load_scenario

STOP, STEP_NS = 11.0, 1_000_000  # libcosim counts time in nanoseconds
SIGNALS = {"plant": ("x", "y", "phi"), "trajectory": ("x_d", "y_d", "phi_d")}


def libcosim_run(ssp_folder):
    """The signals the indices need at every sample libcosim's time-series observer took."""
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(ssp_path=str(ssp_folder), step_size=STEP_NS)
    observer = CosimObserver.create_time_series(buffer_size=int(STOP * 1e9 / STEP_NS) + 10)
    assert execution.add_observer(observer=observer)
    slaves = {info.name.decode(): info.index for info in execution.slave_infos()}
    references = {
        name: {v.name.decode(): v.reference for v in execution.slave_variables(index)} for name, index in slaves.items()
    }
    for instance, names in SIGNALS.items():
        for name in names:
            assert observer.start_time_series(slaves[instance], references[instance][name], CosimVariableType.REAL)
    assert execution.simulate_until(target_time=int(STOP * 1e9))
    samples = {}
    for instance, names in SIGNALS.items():
        for name in names:
            time_points, _, values = observer.time_series_real_samples(
                slaves[instance], references[instance][name], from_step=0, sample_count=int(STOP * 1e9 / STEP_NS) + 10
            )
            samples[name] = np.array(values, dtype=float)
    return np.array(time_points, dtype=float) / 1e9, samples


def libcosim_and_ours(scenario, tmp_path, fmu_dir):
    """``scenario`` exported as SSP, run by libcosim and by our Jacobi master: the sample times
    and, per master, the SIGNALS at them."""
    archive = export_ssp(scenario, tmp_path / "paper.ssp", fmu_paths(scenario, fmu_dir))
    times, theirs = libcosim_run(safe_extract(archive, tmp_path / "ssp"))
    ours = dataclasses.replace(
        scenario_from_ssp(archive, tmp_path / "x", stop_time=STOP, catalogue=CATALOGUE), algorithm="jacobi"
    )
    log = read_log(run_fmi(ours, tmp_path / "jacobi.mcap", fmu_dir).log_path)
    at = np.searchsorted(log.times["plant"], times)
    np.testing.assert_allclose(log.times["plant"][at], times, rtol=0, atol=1e-12)  # the same sample times
    mine = {name: log.signals[f"{instance}.{name}"][at] for instance, names in SIGNALS.items() for name in names}
    assert len(times) > 10000 and times[-1] > 10.9
    return times, theirs, mine


@pytest.mark.parametrize("native", (False, True), ids=("pythonfmu", "native"))
def test_libcosim_runs_our_ssp_export_like_our_jacobi_master(tmp_path, fmu_dir, native):
    scenario = load_scenario("paper_case1")
    if native:
        scenario = scenario.with_models(TWIN_OF)
    times, theirs, mine = libcosim_and_ours(scenario, tmp_path, fmu_dir)

    def split(signals):
        return {k: signals[k] for k in SIGNALS["trajectory"]}, {k: signals[k] for k in SIGNALS["plant"]}

    expected = indices_from_signals(times, *split(mine), 0.0)
    got = indices_from_signals(times, *split(theirs), 0.0)
    for kind in ("rmse", "max"):
        for name, value in expected[kind].items():
            assert got[kind][name] == pytest.approx(value, rel=1e-9), (kind, name)
    np.testing.assert_allclose(theirs["x"], mine["x"], rtol=0, atol=1e-9)
