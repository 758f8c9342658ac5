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
import os
import re
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rcmcal.drivers.frames import Frame, now_s
from rcmcal.errors import RcmcalError
from rcmcal.geometry.plane import Plane
from rcmcal.robot.model import RobotModel
from rcmcal.robot.rcm import check_trajectory
from rcmcal.robot.setup import RobotSetup
from rcmcal.units import user_scale, user_unit

if TYPE_CHECKING:
    from rcmcal.analysis.protocol import Protocol
    from rcmcal.sim.render import NeedleRenderer
    from rcmcal.vision.camera import Camera
    from rcmcal.vision.camera_model import CameraModel

#: A random instrument assembly moves every instrument parameter by a uniform draw within
#: +-this many mm (translations) or degrees (rotations).
RANDOM_ASSEMBLY_MM = 3.0
RANDOM_ASSEMBLY_DEG = 3.0


#: A perturbation beyond this many mm (or degrees) is refused: it is a typo, not an assembly.
MAX_PERTURBATION = 100.0


def parse_perturbation(setup: RobotSetup, text: str | None) -> dict[str, float]:
    """``NAME=VALUE,...`` (mm, or degrees for angular parameters) -> ``{URDF name: SI delta}``.

    Raises:
        RcmcalError: naming the ``perturbation`` item: not NAME=VALUE, an unknown parameter,
            a value that is not a finite number or beyond +-:data:`MAX_PERTURBATION`.
    """
    deltas: dict[str, float] = {}
    for item in (text or "").split(","):
        item = item.strip()
        if not item:
            continue
        if "=" not in item:
            raise RcmcalError(f"perturbation: {item!r} is not NAME=VALUE (mm or deg)")
        name, value = (part.strip() for part in item.split("=", 1))
        canonical = setup.canonical(name)
        try:
            number = float(value)
        except ValueError:
            raise RcmcalError(f"perturbation: {name}={value!r} is not a number") from None
        unit = user_unit(setup.model, canonical)
        if not math.isfinite(number) or abs(number) > MAX_PERTURBATION:
            raise RcmcalError(
                f"perturbation: {name}={value} is not a finite number within "
                f"+-{MAX_PERTURBATION:g} {unit}"
            )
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
        self.scene = SimulatedCameras(self.setup, self.robot, self.planes, self.camera_settings)
        #: one camera per plane (the camera contract)
        self.cameras = {name: SimulatedCamera(self.scene, name) for name in self.planes}

    def truth(self) -> RobotModel:
        """The hidden physical robot (for reports and tests only)."""
        return self.robot.model


def simulation_truth(
    setup: RobotSetup,
    protocol: Protocol,
    physical: RobotModel,
    software: RobotModel,
) -> dict[str, Any]:
    """What the hidden physical robot says (reports only): its instrument parameter values,
    the true remaining errors of ``software`` and its parameter errors (mm, degrees)."""
    from rcmcal.analysis.analyzer import PlaneAnalyzer

    true_errors = PlaneAnalyzer(setup, protocol.maneuver, software=software).measure(physical)
    instrument = protocol.instrument_parameters
    return {
        "physical_parameters": {
            setup.display(n): physical.values[n] / user_scale(physical, n) for n in instrument
        },
        "true_final": {
            p: {"position_error_mm": m.position_mm, "deviation_deg": m.deviation_deg}
            for p, m in true_errors.items()
        },
        "parameter_error": {
            setup.display(n): (software.values[n] - physical.values[n]) / user_scale(physical, n)
            for n in instrument
        },
    }


# -- rcmcal simulate: the frames of one maneuver -----------------------------------------------

#: The paper's maneuver repeats the pivot twice.
REPETITIONS = 2
MIN_FRAMES = 16  #: two pivots of at least 8 samples each
MAX_FRAMES = 10_000
MIN_IMAGE_SIZE, MAX_IMAGE_SIZE = 64, 16_384
#: The true camera file ``simulate`` writes beside the frames (``evaluate --camera``).
CAMERA_FILE = "camera.yaml"
FRAME_PATTERN = re.compile(r"^frame_\d+\.png$")


@dataclass(frozen=True)
class ManeuverFrames:
    """What :func:`simulate_maneuver` renders: the plane, the frame count, the pivot amplitude
    (degrees), the camera, the noise seed and the physical errors ``{URDF name: SI delta}``."""

    plane: str
    frames: int = 60
    amplitude_deg: float = 6.0
    camera: CameraSettings = field(default_factory=CameraSettings)
    seed: int = 0
    perturbation: Mapping[str, float] = field(default_factory=dict)

    def check(self, setup: RobotSetup) -> None:
        """Raise RcmcalError naming the argument that is out of range."""
        if not MIN_FRAMES <= self.frames <= MAX_FRAMES:
            raise RcmcalError(
                f"frames must be within [{MIN_FRAMES}, {MAX_FRAMES}], got {self.frames}"
            )
        for name in ("width", "height"):
            value = getattr(self.camera, name)
            if not MIN_IMAGE_SIZE <= value <= MAX_IMAGE_SIZE:
                raise RcmcalError(
                    f"image {name} must be within [{MIN_IMAGE_SIZE}, {MAX_IMAGE_SIZE}], got {value}"
                )
        size = self.camera.pixel_size_mm
        if not (math.isfinite(size) and size > 0):
            raise RcmcalError(f"pixel_size_mm must be finite and positive, got {size}")
        if not (0 < self.amplitude_deg < 60):
            raise RcmcalError(f"amplitude_deg must be within (0, 60), got {self.amplitude_deg}")
        names = [s.name for s in setup.plane_specs]
        if self.plane not in names:
            raise RcmcalError(
                f"unknown plane {self.plane!r} (this robot's planes: {', '.join(names)})"
            )


def check_frame_folder(out: Path, overwrite: bool = False) -> None:
    """Refuse a folder that is a file, holds images other than ``frame_*.png`` (``evaluate``
    would mix maneuvers), or holds frames of another maneuver unless ``overwrite``."""
    from rcmcal.errors import OutputError
    from rcmcal.vision.frames import IMAGE_EXTENSIONS

    if out.exists() and not out.is_dir():
        raise OutputError(f"output {out} exists and is not a folder")
    if not out.is_dir():
        return
    images = [p for p in out.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_EXTENSIONS]
    others = sorted(p.name for p in images if not FRAME_PATTERN.match(p.name))
    if others:
        raise OutputError(
            f"output {out} holds other images ({others[0]}{', ...' if len(others) > 1 else ''}); "
            "give an empty folder, so that `rcmcal evaluate` does not mix maneuvers"
        )
    if (images or (out / "truth.json").exists()) and not overwrite:
        raise OutputError(
            f"output {out} already holds {len(images)} frames of a maneuver; give an empty "
            "folder, or --overwrite to replace them"
        )


def _publish(staging: Path, out: Path) -> None:
    """Move the complete frames from ``staging`` to ``out`` (replacing its old frames)."""
    if not out.exists():
        os.replace(staging, out)
        return
    for old in out.iterdir():
        if FRAME_PATTERN.match(old.name) or old.name == "truth.json":
            old.unlink()
    for new in sorted(staging.iterdir()):
        os.replace(new, out / new.name)
    staging.rmdir()


def _render(
    setup: RobotSetup,
    job: ManeuverFrames,
    folder: Path,
    look: Any,
    progress: Callable[[int, int], None] | None,
) -> dict[str, Any]:
    from rcmcal.documents import to_json_text
    from rcmcal.files import atomic_write_text
    from rcmcal.geometry.estimate import estimate_rcm
    from rcmcal.sim.render import NeedleRenderer, write_frames
    from rcmcal.vision.camera_files import save_camera_model

    session = SimulatedSession(setup, dict(job.perturbation), job.camera)
    samples = job.frames - 1 if job.frames % 2 == 1 else job.frames
    maneuver = setup.controller().maneuver(
        job.plane,
        np.asarray(setup.plane_spec(job.plane).normal, float),
        amplitude_rad=math.radians(job.amplitude_deg),
        repetitions=REPETITIONS,
        samples_per_cycle=samples // REPETITIONS,
    )
    q = maneuver.q[: job.frames]  # an even count drops the closing sample (the same as the first)
    session.robot.execute(maneuver.joint_names, maneuver.times_s[: job.frames], q)
    shoulders, directions = session.scene.plane_geometry(job.plane, q)
    est = estimate_rcm(shoulders, directions, setup.needle_length_m)
    camera = session.scene.camera(job.plane)
    plane = session.scene.world_plane(job.plane)
    renderer = NeedleRenderer(camera, plane, look, job.seed, solids=job.camera.solids)
    images = session.scene.render_with(renderer, job.plane, q)
    write_frames(folder, _counted(images, len(q), progress))
    save_camera_model(folder / CAMERA_FILE, session.scene.camera_model(job.plane))
    truth = {
        "plane": job.plane,
        "pixel_size_mm": float(job.camera.pixel_size_mm),
        "needle_length_mm": float(setup.needle_length_m * 1e3),
        "rcm_to_tip_mm": float(est.rcm_to_tip * 1e3),
        "deviation_deg": float(math.degrees(est.deviation_rad)),
        "perturbation": {
            setup.display(n): d / user_scale(setup.model, n) for n, d in job.perturbation.items()
        },
        "frames": int(len(q)),
        "width": int(job.camera.width),
        "height": int(job.camera.height),
        "amplitude_deg": float(job.amplitude_deg),
        "seed": int(job.seed),
        "robot": setup.name,
        "camera": camera.to_dict(),
        "camera_file": CAMERA_FILE,
    }
    atomic_write_text(folder / "truth.json", to_json_text(truth))
    return truth


def _counted(
    images: Iterator[np.ndarray], total: int, progress: Callable[[int, int], None] | None
) -> Iterator[np.ndarray]:
    """``images``, calling ``progress(done, total)`` as each one has been written."""
    for done, image in enumerate(images):
        if progress and done:
            progress(done, total)
        yield image
    if progress:
        progress(total, total)


def simulate_maneuver(
    setup: RobotSetup,
    job: ManeuverFrames,
    output: str | Path,
    overwrite: bool = False,
    look: Any = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Render one maneuver to ``output/frame_0000.png ...`` and ``truth.json``.

    The nominal software model commands a symmetric pivot in ``job.plane``; the physical robot
    (nominal plus ``job.perturbation``) executes it; the plane's simulated camera renders each
    sample; ``progress(done, total)`` is called as each frame has been written.
    ``truth.json`` comes from the exact geometry, never from the images. Everything is
    rendered into a temporary sibling folder first and moved into ``output`` only once complete:
    a failure (full disk, interrupt) leaves nothing.

    Returns:
        The truth document (also written as ``truth.json``).
    Raises:
        RcmcalError: an argument out of range; OutputError: ``output`` cannot take the frames
            (see :func:`check_frame_folder`) or cannot be written.
    """
    from rcmcal.errors import OutputError
    from rcmcal.files import staged_folder

    job.check(setup)
    out = Path(output)
    check_frame_folder(out, overwrite)
    try:
        with staged_folder(out, _publish) as staging:
            truth = _render(setup, job, staging, look, progress)
    except OutputError:
        raise
    except Exception as exc:  # noqa: BLE001 - a frame not written (a full disk), among others
        if isinstance(exc, RcmcalError) and "cannot write" not in str(exc):
            raise
        raise OutputError(f"cannot write {out}: {exc}") from None
    return truth
