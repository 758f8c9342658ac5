"""The simulated robot and cameras: the default driver of ``rcmcal calibrate`` and the source of
``rcmcal simulate``.

The physical robot is the nominal one plus a perturbation (``--perturb``) or a random
instrument assembly drawn from a seed. It executes the commanded joints; one simulated camera
per working plane (vision's rig: looking along the plane's normal, 0.016 mm per pixel by
default) renders the frames. Whoever drives it sees only frames; :meth:`SimulatedSession.truth`
exists for reports and tests, never for the loop. Units: SI inside, mm/deg at the interface.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from rcmcal.analysis import observe_plane, user_scale
from rcmcal.errors import RcmcalError
from rcmcal.estimate import estimate_rcm
from rcmcal.planes import WorkingPlane
from rcmcal.rcm import Maneuver, check_trajectory
from rcmcal.robot import RobotModel
from rcmcal.robot_setup import RobotSetup

#: A random instrument assembly moves every instrument parameter by a uniform draw within
#: +-this many mm (translations) or degrees (rotations).
RANDOM_ASSEMBLY_MM = 3.0
RANDOM_ASSEMBLY_DEG = 3.0


def parse_perturbation(setup: RobotSetup, text: str | None) -> dict[str, float]:
    """``NAME=VALUE,...`` (mm, or degrees for angular parameters) -> ``{URDF name: SI delta}``."""
    deltas: dict[str, float] = {}
    for item in (text or "").split(","):
        item = item.strip()
        if not item:
            continue
        if "=" not in item:
            raise RcmcalError(f"--perturb: {item!r} is not NAME=VALUE (mm or deg)")
        name, value = (part.strip() for part in item.split("=", 1))
        canonical = setup.canonical(name)
        try:
            number = float(value)
        except ValueError:
            raise RcmcalError(f"--perturb: {value!r} is not a number") from None
        deltas[canonical] = deltas.get(canonical, 0.0) + number * user_scale(setup.model, canonical)
    return deltas


def random_assembly(setup: RobotSetup, seed: int) -> dict[str, float]:
    """A random instrument assembly: each instrument parameter off by a uniform draw within
    +-:data:`RANDOM_ASSEMBLY_MM` mm (or deg), seeded. ``{URDF name: SI delta}``."""
    rng = np.random.default_rng(seed)
    deltas = {}
    for name in setup.instrument_parameters:
        size = RANDOM_ASSEMBLY_DEG if setup.model.parameter(name).is_angular else RANDOM_ASSEMBLY_MM
        deltas[name] = float(rng.uniform(-size, size)) * user_scale(setup.model, name)
    return deltas


@dataclass
class SimulatedRobot:
    """A physical robot that executes joint trajectories (it records what it executed)."""

    model: RobotModel
    executed: np.ndarray | None = None

    def execute(self, joint_names: Sequence[str], times_s: np.ndarray, q: np.ndarray) -> None:
        check_trajectory(self.model, joint_names, np.asarray(q))
        self.executed = np.array(q, dtype=float)


@dataclass
class CameraSettings:
    """Simulated camera settings (the paper's camera by default)."""

    width: int = 4024
    height: int = 3036
    pixel_size_mm: float = 0.016
    look_seed: int = 0


def vision_plane(plane: WorkingPlane):  # noqa: ANN201 - rcmcal.vision.camera.Plane
    from rcmcal.vision.camera import Plane

    return Plane(plane.origin.copy(), plane.basis[0].copy(), plane.basis[1].copy())


@dataclass
class SimulatedCameras:
    """One simulated camera per working plane, watching a :class:`SimulatedRobot`."""

    setup: RobotSetup
    robot: SimulatedRobot
    planes: Mapping[str, WorkingPlane]
    settings: CameraSettings = field(default_factory=CameraSettings)
    _renderers: dict = field(default_factory=dict)
    _recording: str | None = None
    _count: int = 0

    def camera(self, plane_name: str):  # noqa: ANN201 - rcmcal.vision.camera.Camera
        from rcmcal.vision.camera import plane_camera

        plane = self.planes[plane_name]
        length = self.setup.needle_length_m
        # centred on the middle of the needle at home, which the plane's first axis follows
        centre = (self.setup.rcm_distance_m - 0.5 * length, 0.0)
        return plane_camera(
            vision_plane(plane),
            self.settings.pixel_size_mm * 1e-3,
            self.settings.width,
            self.settings.height,
            center=centre,
        )

    def pixel_size_mm(self, plane_name: str) -> float:
        return self.settings.pixel_size_mm

    def _renderer(self, plane_name: str):  # noqa: ANN202
        from rcmcal.vision.render import NeedleRenderer

        if plane_name not in self._renderers:
            seed = self.settings.look_seed * 1000 + list(self.planes).index(plane_name)
            self._renderers[plane_name] = NeedleRenderer(
                self.camera(plane_name), vision_plane(self.planes[plane_name]), seed=seed
            )
        return self._renderers[plane_name]

    def start(self, plane_name: str) -> None:
        if plane_name not in self.planes:
            raise RcmcalError(f"no simulated camera watches plane {plane_name!r}")
        self._recording = plane_name
        self.robot.executed = None

    def stop(self) -> list[np.ndarray]:
        """The frames of what the robot executed since :meth:`start`, one per sample."""
        plane_name, self._recording = self._recording, None
        if plane_name is None or self.robot.executed is None:
            raise RcmcalError("the cameras recorded no motion")
        shoulders, directions = self.observe(plane_name, self.robot.executed)
        renderer = self._renderer(plane_name)
        length = self.setup.needle_length_m
        return [renderer.render(s, d, length) for s, d in zip(shoulders, directions)]

    def observe(self, plane_name: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Exact plane geometry (m) of the physical needle along ``q``: shoulders, directions."""
        needle = self.setup.needle.on(self.robot.model)
        tips, directions = needle.states(q)
        shoulders = tips - self.setup.needle_length_m * directions
        plane = self.planes[plane_name]
        return plane.project_points(shoulders), plane.project_directions(directions)


@dataclass
class SimulatedSession:
    """The simulated driver: a physical robot and its cameras, behind the driver interface."""

    setup: RobotSetup
    physical_deltas: dict[str, float]
    camera_settings: CameraSettings = field(default_factory=CameraSettings)

    def __post_init__(self) -> None:
        self.robot = SimulatedRobot(self.setup.model.with_deltas(self.physical_deltas))
        nominal = self.setup.controller()
        self.planes = {p.name: p for p in self.setup.planes(nominal)}
        self.cameras = SimulatedCameras(self.setup, self.robot, self.planes, self.camera_settings)

    def truth(self) -> RobotModel:
        """The hidden physical robot (for reports and tests only)."""
        return self.robot.model


def truth_of_maneuver(
    setup: RobotSetup, physical: RobotModel, maneuver: Maneuver, plane: WorkingPlane
) -> dict[str, float]:
    """The RCM the geometry gives (not the images): distance from the tip (mm), deviation (deg)."""
    obs = observe_plane(setup.needle.on(physical), maneuver, plane, setup.needle_length_m)
    est = estimate_rcm(obs.shoulders, obs.directions, setup.needle_length_m)
    return {"rcm_to_tip_mm": est.rcm_to_tip * 1e3, "deviation_deg": math.degrees(est.deviation_rad)}
