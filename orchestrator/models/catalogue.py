"""Our models by name and the roles the paper layer looks for.

The engine reads any scenario of FMU files (:mod:`fuzzyslip.cosim.scenario`); this catalogue
adds the names of our components (the Python ones of :mod:`fuzzyslip_models.components`,
their native C twins, the composed controller, MujocoPlant), the roles the quality indices
and the plant contract look for, the role each of our models gets by default, and ``[report].paper_case`` (which of the
paper's tables a run is compared with).
"""

from __future__ import annotations

from fuzzyslip_models.components import COMPONENTS

from ..cosim.scenario import Catalogue
from .controller import CONTROLLER
from .mujoco import MUJOCO_PLANT
from .native import NATIVE_TWINS, TWIN_OF

MODEL_NAMES = (*COMPONENTS, *NATIVE_TWINS, CONTROLLER.name, MUJOCO_PLANT.name)
ROLES = ("plant", "trajectory")
# the models that are plants (the role their instances get by default)
PLANT_MODELS = ("RobotPlant", "ReducedPlant", "IdealPlant", "NativePlant", MUJOCO_PLANT.name)
_PYTHON_ROLES = {**dict.fromkeys(PLANT_MODELS, "plant"), "ReferenceTrajectory": "trajectory"}
# a native twin plays its Python original's role; the composed controller holds the reference
DEFAULT_ROLES = {
    **_PYTHON_ROLES,
    **{twin: _PYTHON_ROLES[model] for model, twin in TWIN_OF.items() if model in _PYTHON_ROLES},
    CONTROLLER.name: "trajectory",
    MUJOCO_PLANT.name: "plant",
}


def model_variables(model: str) -> tuple:
    """The variable table of one of our models (a twin has its original's; the composed
    controller its own)."""
    if model == CONTROLLER.name:
        return CONTROLLER.variables
    if model == MUJOCO_PLANT.name:
        return MUJOCO_PLANT.variables
    return tuple(COMPONENTS[NATIVE_TWINS[model].component if model in NATIVE_TWINS else model].variables)


CATALOGUE = Catalogue(models=MODEL_NAMES, roles=ROLES, default_roles=DEFAULT_ROLES, report_keys=("paper_case",))
