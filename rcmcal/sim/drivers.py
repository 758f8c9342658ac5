"""The simulator as the two driver kinds: the ``sim`` robot driver and the ``sim`` camera.

The robot is the nominal one plus ``perturb`` (``NAME=VALUE,...`` mm or deg) or a random
instrument assembly drawn from ``seed``; it executes what it is commanded and keeps what it
reached. A ``sim`` camera watches one plane and renders the physical robot at the states the
robot driver reached (a ``sim`` robot, or the ``pybullet`` dry run): frames are the only thing
the loop sees. The robot refuses, as a real driver would, a trajectory outside the joint limits,
the URDF's velocity limits or the rig's ``joint_limits`` (accelerations). Units: SI inside;
options in mm, px.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rcmcal.contracts import RobotDriver, RobotDriverBase, complete
from rcmcal.drivers.options import DriverOption
from rcmcal.errors import RcmcalError
from rcmcal.robot.limits import JointLimits
from rcmcal.robot.rcm import check_trajectory
from rcmcal.robot.setup import RobotSetup
from rcmcal.sim.scene import (
    CAMERA_HEIGHT,
    CAMERA_PIXEL_SIZE_MM,
    CAMERA_WIDTH,
    CAMERA_WORKING_DISTANCE_MM,
    CameraSettings,
    SimulatedCamera,
    SimulatedCameras,
    SimulatedRobot,
)
from rcmcal.sim.world import parse_perturbation, random_assembly

ROBOT_OPTIONS = (
    DriverOption("perturb", "str", None, help="physical errors NAME=VALUE,... (mm or deg)"),
    DriverOption("seed", "int", 0, help="random instrument assembly (without perturb)", minimum=0),
)
CAMERA_OPTIONS = (
    DriverOption("width", "int", CAMERA_WIDTH, "px", "image width", minimum=64, maximum=20000),
    DriverOption("height", "int", CAMERA_HEIGHT, "px", "image height", minimum=64, maximum=20000),
    DriverOption(
        "pixel_size_mm",
        "float",
        CAMERA_PIXEL_SIZE_MM,
        "mm",
        "mm per pixel at the plane",
        minimum=1e-5,
        maximum=10.0,
    ),
    DriverOption("look_seed", "int", 0, help="noise and lighting seed", minimum=0),
    DriverOption(
        "working_distance_mm",
        "float",
        CAMERA_WORKING_DISTANCE_MM,
        "mm",
        "pinhole to plane",
        minimum=1.0,
    ),
    DriverOption(
        "tilt_x_deg", "float", 0.0, "deg", "camera tilt about its x axis", minimum=-60, maximum=60
    ),
    DriverOption(
        "tilt_y_deg", "float", 0.0, "deg", "camera tilt about its y axis", minimum=-60, maximum=60
    ),
    DriverOption("k1", "float", 0.0, help="radial lens distortion", minimum=-1.0, maximum=1.0),
    DriverOption("solids", "bool", False, help="needle and hub as cylinders in perspective"),
    DriverOption(
        "needle_depth_mm",
        "float",
        0.0,
        "mm",
        "the calibration board lay this far behind the needle (towards the camera: +)",
        minimum=-50.0,
        maximum=50.0,
    ),
    DriverOption(
        "rig_frame", "bool", False, help="the camera file holds the board's pose in a rig frame"
    ),
)


class SimRobotDriver(RobotDriverBase):
    """The simulated physical robot (see the module docstring)."""

    def __init__(
        self,
        setup: RobotSetup,
        perturb: str | None = None,
        seed: int = 0,
        joint_limits: JointLimits | None = None,
    ) -> None:
        self.setup = setup
        deltas = parse_perturbation(setup, perturb) if perturb else random_assembly(setup, seed)
        self.physical = setup.model.with_deltas(deltas)
        #: the drawn assembly's seed, for the banner (None: ``perturb`` gave the errors)
        self.assembly_seed: int | None = None if perturb else seed
        self.perturb = perturb
        self.gravity_m_s2 = 0.0  #: kinematic: no gravity, no lag (the banner says so)
        self.limits = joint_limits
        self.reached: np.ndarray | None = None

    def execute(self, joint_names: Sequence[str], times_s: np.ndarray, q: np.ndarray) -> np.ndarray:
        check_trajectory(
            self.physical, joint_names, np.asarray(q), np.asarray(times_s), self.limits
        )
        self.reached = np.array(q, dtype=float)
        return self.reached


class SimCamera(SimulatedCamera):
    """A simulated camera on one plane, rendering what ``robot`` reached since :meth:`start`
    (the camera contract: frames rendered one by one as they are consumed, once the motion is
    over)."""

    def __init__(
        self,
        setup: RobotSetup,
        plane: str,
        robot: RobotDriver,
        width: int = CAMERA_WIDTH,
        height: int = CAMERA_HEIGHT,
        pixel_size_mm: float = CAMERA_PIXEL_SIZE_MM,
        look_seed: int = 0,
        working_distance_mm: float = CAMERA_WORKING_DISTANCE_MM,
        tilt_x_deg: float = 0.0,
        tilt_y_deg: float = 0.0,
        k1: float = 0.0,
        solids: bool = False,
        needle_depth_mm: float = 0.0,
        rig_frame: bool = False,
    ) -> None:
        if complete(robot, "robot driver").physical is None:  # physical and reached: sim only
            raise RcmcalError(
                "the sim camera renders a simulated robot: use it with the sim or pybullet robot driver"
            )
        planes = {p.name: p for p in setup.planes(setup.controller())}
        if plane not in planes:
            raise RcmcalError(f"the sim camera's plane {plane!r} is not one of {', '.join(planes)}")
        settings = CameraSettings(
            width,
            height,
            pixel_size_mm,
            look_seed,
            working_distance_mm,
            (tilt_x_deg, tilt_y_deg),
            k1,
            solids,
            needle_depth_mm,
            rig_frame,
        )
        scene = SimulatedCameras(setup, SimulatedRobot(robot.physical), planes, settings)
        super().__init__(scene, plane)
        self.robot = robot

    def start(self) -> None:
        super().start()
        self.robot.reached = None

    def motion(self) -> np.ndarray | None:
        self.scene.robot.model = self.robot.physical
        return self.robot.reached
