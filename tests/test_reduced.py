"""The eq. 7 reduced plant: a1..a8 and agreement with the full model where they coincide."""

import pytest

from fuzzyslip_models.components import ReducedPlant, RobotPlant
from fuzzyslip_models.plant import PlantParams
from fuzzyslip_models.reduced import reduced_constants

SPEC_VALUES = {
    "a1": 3.865e-3,
    "a2": 0.0,
    "a3": 3.408,
    "a4": 0.2382,
    "a5": 0.2160,
    "a6": 0.1278,
    "a7": 8.93e-3,
    "a8": 8.10e-3,
}


@pytest.mark.parametrize("name", sorted(SPEC_VALUES))
def test_constants_match_spec(name):
    a = reduced_constants(PlantParams())
    assert getattr(a, name) == pytest.approx(SPEC_VALUES[name], rel=1e-3, abs=1e-12)


def test_twice_a1_is_the_side_spin_inertia():
    p = PlantParams()
    assert 2 * reduced_constants(p).a1 == pytest.approx(p.side_spin_inertia, rel=1e-12)


def test_straight_run_matches_full_model_without_load_transfer():
    """Straight and with h = 0 the reductions of section 6 are exact: both plants agree.

    (With h > 0 they differ on purpose: eq. 7 gives both wheels of a side the rear wheel's
    load, N_1 := N_3, so a_x enters its traction and rolling terms.)
    """
    plants = [RobotPlant(), ReducedPlant()]
    for plant in plants:
        plant.set("cog_height", 0.0)
        # the same fixed substeps for both (a tolerance no error reaches): the comparison is
        # of the models, and error control would choose substeps per state vector
        plant.set("atol", 1e9)
        plant.enter_initialization(0.0)
        plant.tau_left = plant.tau_right = 1.0
    for k in range(1500):
        for plant in plants:
            plant.do_step(k * 1e-3, 1e-3)
    full, reduced = plants
    assert reduced.x == pytest.approx(full.x, rel=1e-9)
    assert reduced.v_x == pytest.approx(full.v_x, rel=1e-9)
    assert reduced.slip_long_1 == pytest.approx(full.slip_long_1, rel=1e-7)
