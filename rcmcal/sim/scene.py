"""The simulated scene: a physical robot that executes joint trajectories, and one simulated
camera per working plane watching it (vision's rig: looking along the plane's normal, 0.016 mm
per pixel by default), behind the camera contract. Units: SI inside, mm/deg in the settings.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from rcmcal.drivers.frames import Frame, now_s
from rcmcal.errors import RcmcalError
from rcmcal.geometry.plane import Plane
from rcmcal.robot.model import RobotModel
from rcmcal.robot.rcm import check_trajectory
from rcmcal.robot.setup import RobotSetup

if TYPE_CHECKING:
    from rcmcal.sim.looks import Look
    from rcmcal.sim.render import NeedleRenderer
    from rcmcal.uncertainty.face_size import FaceSize
    from rcmcal.vision.camera import Camera
    from rcmcal.vision.camera_model import CameraModel


@dataclass
class SimulatedRobot:
    """A physical robot that executes joint trajectories (it records what it executed)."""

    model: RobotModel
    executed: np.ndarray | None = None

    def execute(self, joint_names: Sequence[str], times_s: np.ndarray, q: np.ndarray) -> None:
        check_trajectory(self.model, joint_names, np.asarray(q))
        self.executed = np.array(q, dtype=float)


#: The paper's camera: 4024 x 3036 pixels of 0.016 mm at the plane (the one place of these
#: defaults: the CLI, the sim driver and :func:`simulate_maneuver` read them from here).
CAMERA_WIDTH = 4024
CAMERA_HEIGHT = 3036
CAMERA_PIXEL_SIZE_MM = 0.016


#: The simulated camera's distance from its plane (mm): a pinhole at about the paper's 150 mm.
CAMERA_WORKING_DISTANCE_MM = 150.0


@dataclass(frozen=True)
class CameraSettings:
    """Simulated camera settings (the paper's camera by default).

    Attributes:
        width, height: image size, px.
        pixel_size_mm: mm per pixel at the plane (at the point the camera looks at).
        look_seed: noise and lighting seed.
        working_distance_mm: the pinhole's distance from the plane, mm.
        tilt_deg: the camera orbits the point it looks at by these angles about its own x and
            y axes (degrees): a perspective view of the plane.
        k1: radial lens distortion (OpenCV's k1; 0: none).
        solids: draw needle and hub as cylinders in perspective (the hub face seen obliquely).
        needle_depth_mm: the camera's calibration board lay this far behind the needle's
            plane (the needle this far in front of it, towards the camera: +), so its camera
            file measures on the wrong plane; 0: the board against the needle at home.
        rig_frame: the camera file also carries the board's pose in the robot's base frame
            (``rig_rvec``, ``rig_tvec``), shared by every camera of the scene.
    """

    width: int = CAMERA_WIDTH
    height: int = CAMERA_HEIGHT
    pixel_size_mm: float = CAMERA_PIXEL_SIZE_MM
    look_seed: int = 0
    working_distance_mm: float = CAMERA_WORKING_DISTANCE_MM
    tilt_deg: tuple[float, float] = (0.0, 0.0)
    k1: float = 0.0
    solids: bool = False
    needle_depth_mm: float = 0.0
    rig_frame: bool = False

    @property
    def measures_through_file(self) -> bool:
        """Only the camera file scales this camera (perspective, a lens, a misplaced board)."""
        return bool(
            self.tilt_deg != (0.0, 0.0) or self.k1 or self.needle_depth_mm or self.rig_frame
        )


@dataclass
class SimulatedCameras:
    """One simulated camera per working plane, watching a :class:`SimulatedRobot`.

    Each camera looks at its working plane moved along the plane's normal to pass through the
    physical needle's shoulder at home (where a lab puts the calibration board); the needle is
    drawn at its true distance off that plane (the other plane's maneuver seen side-on).
    """

    setup: RobotSetup
    robot: SimulatedRobot
    planes: Mapping[str, Plane]
    settings: CameraSettings = field(default_factory=CameraSettings)
    _renderers: dict = field(default_factory=dict)
    _world_planes: dict = field(default_factory=dict)

    def world_plane(self, plane_name: str) -> Plane:
        """The plane a camera looks at: the working plane through the physical home shoulder."""
        if plane_name not in self._world_planes:
            plane = self.planes[plane_name]
            needle = self.setup.needle.on(self.robot.model)
            tips, directions = needle.states(np.asarray(self.setup.home, float)[None, :])
            shoulder = tips[0] - self.setup.needle_length_m * directions[0]
            offset = float((shoulder - plane.origin) @ plane.normal)
            self._world_planes[plane_name] = Plane(
                plane.origin + offset * plane.normal, plane.e1, plane.e2, plane.name
            )
        return self._world_planes[plane_name]

    @property
    def look(self) -> Look:
        """How the needle and hub are drawn (the renderer's default look)."""
        from rcmcal.sim.looks import Look

        return Look()

    def face_size(self) -> FaceSize:
        """The needle and hub face as the cameras see them, for a prediction before moving."""
        from rcmcal.uncertainty.face_size import FaceSize

        look = self.look
        return FaceSize(
            2e3 * look.needle_radius_m, 2e3 * look.hub_front_radius_m, look.blur_sigma_px
        )

    def camera(self, plane_name: str) -> Camera:
        from rcmcal.vision.camera import plane_camera

        plane = self.world_plane(plane_name)
        length = self.setup.needle_length_m
        # centred on the middle of the needle at home, which the plane's first axis follows
        centre = (self.setup.rcm_distance_m - 0.5 * length, 0.0)
        settings = self.settings
        return plane_camera(
            plane,
            settings.pixel_size_mm * 1e-3,
            settings.width,
            settings.height,
            working_distance_m=settings.working_distance_mm * 1e-3,
            center=centre,
            tilt_deg=tuple(settings.tilt_deg),
            dist=np.array([settings.k1, 0.0, 0.0, 0.0, 0.0]) if settings.k1 else None,
        )

    def camera_model(self, plane_name: str) -> CameraModel:
        """The true camera file of a plane's camera: its K, distortion and the plane's pose in
        the plane's own coordinates (origin at the RCM, axes e1, e2, normal): what
        ``camera-calibrate`` measures with the board in the needle's plane."""
        import cv2

        from rcmcal.vision.camera_model import CameraModel

        camera, plane = self.camera(plane_name), self.world_plane(plane_name)
        board = np.stack([plane.e1, plane.e2, plane.normal], axis=1)  # columns
        origin = plane.origin - self.settings.needle_depth_mm * 1e-3 * plane.normal
        rotation = camera.R @ board
        translation = camera.R @ origin + camera.t
        rvec = cv2.Rodrigues(rotation)[0].ravel()
        rig = {}
        if self.settings.rig_frame:
            rig = {"rig_rvec": cv2.Rodrigues(board)[0].ravel(), "rig_tvec": origin}
        return CameraModel(
            camera.width, camera.height, camera.K, camera.dist, rvec, translation, 0.0, **rig
        )

    def _renderer(self, plane_name: str) -> NeedleRenderer:
        from rcmcal.sim.render import NeedleRenderer

        if plane_name not in self._renderers:
            seed = self.settings.look_seed * 1000 + list(self.planes).index(plane_name)
            self._renderers[plane_name] = NeedleRenderer(
                self.camera(plane_name),
                self.world_plane(plane_name),
                look=self.look,
                seed=seed,
                solids=self.settings.solids,
            )
        return self._renderers[plane_name]

    def render(self, plane_name: str, q: np.ndarray) -> Iterator[np.ndarray]:
        """The frames of the physical robot at the joint states ``q``, one per sample, each
        rendered when it is asked for."""
        yield from self.render_with(self._renderer(plane_name), plane_name, q)

    def render_with(
        self, renderer: NeedleRenderer, plane_name: str, q: np.ndarray
    ) -> Iterator[np.ndarray]:
        """:meth:`render` through ``renderer`` (made on :meth:`world_plane`)."""
        shoulders, directions, depths = self.needle_in_plane(plane_name, q)
        length = self.setup.needle_length_m
        for s, d, depth in zip(shoulders, directions, depths):
            yield renderer.render(s, d, length, depth_m=depth)

    def plane_geometry(self, plane_name: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Exact plane geometry (m) of the physical needle along ``q``: shoulders, directions."""
        shoulders, directions, _ = self.needle_in_plane(plane_name, q)
        return shoulders, directions

    def needle_in_plane(
        self, plane_name: str, q: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The physical needle along ``q`` in a plane's coordinates (m): shoulders and
        directions projected into it, and the shoulders' distances off the camera's
        :meth:`world_plane` along its normal."""
        needle = self.setup.needle.on(self.robot.model)
        tips, directions = needle.states(q)
        shoulders = tips - self.setup.needle_length_m * directions
        plane, seen = self.planes[plane_name], self.world_plane(plane_name)
        depths = (shoulders - seen.origin) @ seen.normal
        return plane.project_points(shoulders), plane.project_directions(directions), depths


class SimulatedCamera:
    """One plane's simulated camera, the camera contract (:class:`~rcmcal.drivers.frames.
    CameraDriver`) over a :class:`SimulatedCameras` scene.

    It renders what the robot executed between :meth:`start` and :meth:`stop`, one frame per
    sample: :meth:`frames` waits until the motion is over, then renders each frame when it is
    asked for (a frame is never held longer than its consumer holds it).
    """

    def __init__(self, scene: SimulatedCameras, plane: str) -> None:
        self.scene, self.plane = scene, plane
        #: mm per px at the plane; None: only the camera file scales it
        self.pixel_size_mm: float | None = (
            None if scene.settings.measures_through_file else scene.settings.pixel_size_mm
        )
        self.camera_model = scene.camera_model(plane)  #: the true camera file
        self._over = threading.Event()  # stop() or abort() was called
        self._aborted = False

    def face_size(self) -> FaceSize:
        """The needle and hub face as this camera sees them (:meth:`SimulatedCameras.face_size`)."""
        return self.scene.face_size()

    def open(self) -> None:
        pass

    def close(self) -> None:
        pass

    def start(self) -> None:
        self._over.clear()
        self._aborted = False
        self.scene.robot.executed = None

    def stop(self) -> None:
        self._over.set()

    def abort(self) -> None:
        self._aborted = True
        self._over.set()

    def motion(self) -> np.ndarray | None:
        """The joint states executed since :meth:`start` (None: no motion)."""
        return self.scene.robot.executed

    def frames(self) -> Iterator[Frame]:
        self._over.wait()
        if self._aborted:
            return
        q = self.motion()
        if q is None:
            raise RcmcalError(f"the sim camera of plane {self.plane} saw no motion")
        for index, image in enumerate(self.scene.render(self.plane, q)):
            if self._aborted:
                return
            yield Frame(image, index, now_s())
