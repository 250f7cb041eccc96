"""MujocoPlant: the robot in the MuJoCo physics engine, a native C FMU without Python.

The FMU is built on the native twins' skeleton (:mod:`fuzzyslip.models.native`) from
``native/mujoco_plant.c`` and links nothing at build time: at instantiation it opens the
``libmujoco`` (``mujoco.dll`` on Windows) that the build copied from the ``mujoco-core`` wheel
into the FMU's own binaries folder, found from the FMU library's own path (no environment
variable, no search path). At the start of initialization it writes the robot's MJCF from its
parameters (the same names and units as RobotPlant's where the physics has a counterpart),
compiles it with MuJoCo and steps it in substeps of at most ``timestep`` per communication step;
``resources/robot.xml`` is the MJCF of the default parameters, written by the FMU itself
(docs/plants.md, "A physics-engine plant").
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

from fuzzyslip_models.component import inp, out, param
from fuzzyslip_models.components import COMPONENTS

from ..cosim.errors import FuzzyslipError
from .native import FMUS_DIR

MUJOCO_DISTRIBUTION = "mujoco-core"
MUJOCO_SOURCES = (FMUS_DIR / "native" / "mujoco_plant.c", FMUS_DIR / "native" / "mujoco_plant.h")
# the library's file name inside the wheel and the FMU, per platform of the binaries folder
LIBRARY_NAMES = {"linux": "libmujoco.so.{version}", "windows": "mujoco.dll"}
WHEELS_DIR = "mujoco-wheels"  # under the FMU folder: the Windows wheel, downloaded once

_ROBOT = {v.name: v for v in COMPONENTS["RobotPlant"].variables}


def _shared(name: str, minimum=None, maximum=None, tunable=None):
    """A RobotPlant parameter with the same name, unit, default and meaning."""
    v = _ROBOT[name]
    return param(name, v.description, v.unit, v.start, v.tunable if tunable is None else tunable, minimum, maximum)


def _wheel_outputs(i: int) -> tuple:
    where = "1 FL, 2 FR, 3 RL, 4 RR"
    return (
        out(f"omega_wheel_{i}", f"spin rate of wheel {i} ({where}), MuJoCo's hinge velocity", "rad/s"),
        out(f"theta_wheel_{i}", f"spin angle of wheel {i}", "rad"),
        out(f"slip_long_{i}", f"longitudinal slip of wheel {i} measured at its contact (plant.md section 4)", "1"),
        out(f"slip_lat_{i}", f"lateral slip of wheel {i} measured at its contact", "1"),
        out(f"normal_force_{i}", f"normal force of the ground on wheel {i} (MuJoCo's contact force)", "N"),
        out(f"force_long_{i}", f"longitudinal friction force of the ground on wheel {i}, heading frame", "N"),
        out(f"force_lat_{i}", f"lateral friction force of the ground on wheel {i}, heading frame", "N"),
    )


VARIABLES = (
    _shared("wheelbase", 0.05, 5.0),
    _shared("track_width", 0.05, 5.0),
    _shared("wheel_radius", 0.01, 1.0),
    _shared("mass_platform", 0.1, 1e4),
    _shared("mass_wheel", 0.01, 1e3),
    _shared("mass_belt", 0.0, 1e3),
    _shared("cog_height", 0.0, 5.0),
    _shared("spin_inertia", 0.0, 1e3),
    _shared("yaw_inertia", 1e-4, 1e5),
    param(
        "peak_adhesion",
        "mu, the friction coefficient of the wheels on the ground (MuJoCo's sliding friction; "
        "RobotPlant's peak adhesion)",
        "1",
        _ROBOT["peak_adhesion"].start,
        True,
        0.0,
        10.0,
    ),
    _shared("rolling_resistance", 0.0, 1.0),
    _shared("bearing_torque", 0.0, 100.0),
    param(
        "slip_velocity_floor",
        "v_eps: floor of the slip denominator and of the rolling resistance's tanh(Omega r / v_eps), as RobotPlant",
        "m/s",
        _ROBOT["slip_velocity_floor"].start,
        False,
        1e-4,
        10.0,
    ),
    _shared("gravity", 0.0, 100.0),
    _shared("x0", -1e6, 1e6),
    _shared("y0", -1e6, 1e6),
    _shared("phi0", -1e6, 1e6),
    _shared("measurement"),
    param("wheel_width", "width of a wheel (its inertia across the axle and the view)", "m", 0.05, False, 0.001, 1.0),
    param(
        "timestep",
        "MuJoCo's time step: a communication step is taken in equal substeps of at most this",
        "s",
        0.0005,
        False,
        1e-6,
        0.01,
    ),
    param(
        "contact_time_constant",
        "MuJoCo's contact softness: the time constant of the contacts' and belts' constraint (solref[0]; "
        "kept at least 2 substeps by MuJoCo)",
        "s",
        0.005,
        False,
        1e-5,
        1.0,
    ),
    param(
        "contact_damping_ratio", "damping ratio of the contacts' constraint (solref[1])", "1", 1.0, False, 0.01, 10.0
    ),
    param("cone", "MuJoCo's friction cone: 'elliptic' (the friction circle) or 'pyramidal'", "", "elliptic"),
    param("integrator", "MuJoCo's integrator: 'implicitfast', 'implicit', 'euler' or 'rk4'", "", "implicitfast"),
    param("solver_iterations", "iterations of MuJoCo's constraint solver per substep (at most)", "", 100),
    param("solver_tolerance", "tolerance of MuJoCo's constraint solver", "1", 1e-10, False, 0.0, 1.0),
    param(
        "settle_time",
        "before the start, the robot settles on its contacts at rest for this long (then its velocities are "
        "zeroed and its pose set to x0, y0, phi0)",
        "s",
        0.3,
        False,
        0.0,
        10.0,
    ),
    inp("tau_left", _ROBOT["tau_left"].description + ", half on each wheel", "N.m"),
    inp("tau_right", _ROBOT["tau_right"].description + ", half on each wheel", "N.m"),
    inp("tau_dist_left", _ROBOT["tau_dist_left"].description, "N.m"),
    inp("tau_dist_right", _ROBOT["tau_dist_right"].description, "N.m"),
    out("x", "x of point R (the ground below the chassis frame's origin) in the world frame", "m"),
    out("y", "y of point R in the world frame", "m"),
    out("phi", "heading, continuous (not wrapped)", "rad"),
    out("v_meas", _ROBOT["v_meas"].description, "m/s"),
    out("omega_meas", _ROBOT["omega_meas"].description, "rad/s"),
    out("v_x", "longitudinal velocity of the chassis origin in the heading frame", "m/s"),
    out("v_y", "lateral velocity of the chassis origin in the heading frame", "m/s"),
    out("omega", "yaw rate (world z component of the chassis's angular velocity)", "rad/s"),
    out("v_odo", "odometric velocity r (Omega_L + Omega_R) / 2 (side spin = mean of its two wheels)", "m/s"),
    out("omega_odo", "odometric yaw rate r (Omega_R - Omega_L) / W", "rad/s"),
    out("omega_wheel_left", "spin rate of the left side: the mean of wheels 1 and 3", "rad/s"),
    out("omega_wheel_right", "spin rate of the right side: the mean of wheels 2 and 4", "rad/s"),
    out("theta_left", "spin angle of the left side (mean of wheels 1 and 3)", "rad"),
    out("theta_right", "spin angle of the right side (mean of wheels 2 and 4)", "rad"),
    out("a_x", "longitudinal acceleration of the chassis origin, heading frame, in the last substep", "m/s2"),
    out("a_y", "lateral acceleration of the chassis origin, heading frame, in the last substep", "m/s2"),
    out("z", "height of the chassis frame's origin (the axles' height at rest, less the contacts' give)", "m"),
    out("roll", "roll angle of the chassis (about its x axis)", "rad"),
    out("pitch", "pitch angle of the chassis (about its y axis)", "rad"),
    out("rolling_resistance_active", _ROBOT["rolling_resistance_active"].description, "1"),
    *(v for i in range(1, 5) for v in _wheel_outputs(i)),
)


@dataclass(frozen=True)
class MujocoModel:
    """The MujocoPlant FMU as :func:`fuzzyslip.models.native.build_native_fmu` builds it."""

    name: str = "MujocoPlant"
    description: str = (
        "The skid-steered robot in the MuJoCo physics engine (rigid bodies, soft contacts with a friction "
        "cone, belts as joint equalities): native C, MuJoCo loaded from the FMU's own binaries folder, no "
        "Python at run time."
    )
    sources: tuple = MUJOCO_SOURCES[:1]
    model_header: Path = MUJOCO_SOURCES[1]
    serializable: bool = True
    variables: tuple = VARIABLES
    # no output reads an input of its own instant: the torques act over the next step
    feedthrough: dict | None = field(default_factory=dict)

    @property
    def origin(self) -> str:
        return "fuzzyslip.models.mujoco"

    def library_files(self, platform: str) -> dict[str, Path]:
        """The MuJoCo library the FMU ships for ``platform`` ("linux" or "windows"): its name in
        the FMU -> the file (from the installed wheel, or the Windows wheel fetched once)."""
        version = mujoco_version()
        name = LIBRARY_NAMES[platform].format(version=version)
        if platform == "linux":
            return {name: installed_file(name)}
        return {name: windows_library(version)}

    def compile_flags(self, platform: str) -> tuple:
        library = LIBRARY_NAMES[platform].format(version=mujoco_version())
        include = installed_file("include/mujoco/mujoco.h").parents[1]
        return ("-I", str(include), "-DMODEL_ENGINE", f'-DMUJOCO_LIBRARY="{library}"')

    def resources(self, library: Path) -> dict[str, bytes]:
        """``resources/robot.xml``: the MJCF of the default parameters, from the built library."""
        return {"robot.xml": write_robot_mjcf(library)}

    def link_libraries(self, platform: str) -> tuple:
        return ("-ldl",) if platform == "linux" else ()


MUJOCO_PLANT = MujocoModel()


def installed_mujoco_version() -> str | None:
    try:
        return metadata.version(MUJOCO_DISTRIBUTION)
    except metadata.PackageNotFoundError:
        return None


def mujoco_version() -> str:
    version = installed_mujoco_version()
    if version is None:
        raise FuzzyslipError(
            f"building MujocoPlant needs the {MUJOCO_DISTRIBUTION} wheel: pip install 'fuzzyslip[mujoco]'"
        )
    return version


def installed_file(relative: str) -> Path:
    """A file of the installed mujoco-core wheel's ``mujoco`` package."""
    mujoco_version()
    for entry in metadata.files(MUJOCO_DISTRIBUTION) or ():
        if entry.as_posix() == f"mujoco/{relative}":
            return Path(entry.locate())
    raise FuzzyslipError(f"the installed {MUJOCO_DISTRIBUTION} wheel has no mujoco/{relative}")


def windows_library(version: str) -> Path:
    """``mujoco.dll`` of the Windows wheel of the installed version, downloaded once with pip
    into the user's cache (the wheel for this machine has the Linux library only)."""
    from .fmu_dirs import DEFAULT_FMU_DIR

    folder = DEFAULT_FMU_DIR / WHEELS_DIR / version
    dll = folder / "mujoco.dll"
    if dll.exists():
        return dll
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="fuzzyslip_mujoco_") as tmp:
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "pip",
                "download",
                "--quiet",
                "--no-deps",
                "--only-binary=:all:",
                "--platform",
                "win_amd64",
                "--python-version",
                f"{sys.version_info.major}.{sys.version_info.minor}",
                "--dest",
                tmp,
                f"{MUJOCO_DISTRIBUTION}=={version}",
            ],
            capture_output=True,
            text=True,
        )
        wheels = list(Path(tmp).glob("*.whl"))
        if proc.returncode != 0 or not wheels:
            raise FuzzyslipError(
                f"MujocoPlant (win64): the Windows wheel of {MUJOCO_DISTRIBUTION} {version} could not be "
                f"downloaded ({(proc.stderr.strip().splitlines() or ['no wheel'])[-1]})"
            )
        with zipfile.ZipFile(wheels[0]) as wheel:
            with wheel.open("mujoco/mujoco.dll") as source, open(dll.with_suffix(".part"), "wb") as target:
                shutil.copyfileobj(source, target)
        dll.with_suffix(".part").replace(dll)
    return dll


def write_robot_mjcf(library: Path) -> bytes:
    """The MJCF of the default parameters, as the built FMU library writes it (its exported
    ``fuzzyslip_mujoco_mjcf``: the one place the MJCF is made)."""
    lib = ctypes.CDLL(str(library))
    size = 1 << 16
    buffer = ctypes.create_string_buffer(size)
    written = lib.fuzzyslip_mujoco_mjcf(None, buffer, ctypes.c_int(size))
    if not 0 < written < size:
        raise FuzzyslipError(f"{library}: the robot's MJCF could not be written ({written})")
    return buffer.value
