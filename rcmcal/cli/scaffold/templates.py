"""The module bodies :mod:`rcmcal.cli.scaffold.drivers` writes, one per kind: plain text, the
plugin's name entering only where ``__NAME__`` stands, as a ``repr`` literal. Each is a
stand-in that meets its contract, lint-clean under ruff's defaults."""

from __future__ import annotations

ROBOT_DRIVER = '''\
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from rcmcal.plugin import (
    DriverOption,
    RobotDriverBase,
    RobotDriverSpec,
    RobotSetup,
    check_trajectory,
    hookimpl,
)

NAME = __NAME__


class Driver(RobotDriverBase):
    """Executes joint trajectories (rad or m per joint, times in s).

    RobotDriverBase gives the optional members their defaults (stop, close, joint_limits,
    physical, reached: None); define those your robot has.
    """

    def __init__(self, setup: RobotSetup, host: str = "127.0.0.1", port: int = 30002) -> None:
        self.setup = setup
        self.address = (host, port)  # TODO(author): connect to your controller here
        self.reached: np.ndarray | None = None

    def execute(
        self, joint_names: Sequence[str], times_s: np.ndarray, q: np.ndarray
    ) -> np.ndarray | None:
        # refuse, before anything moves, what the robot cannot do (limits, jumps, speed)
        check_trajectory(self.setup.model, joint_names, np.asarray(q), np.asarray(times_s))
        # TODO(author): send the trajectory, wait for the motion, return the measured states
        self.reached = np.array(q, dtype=float)
        return self.reached

    def stop(self) -> None:
        """Stop now (Ctrl-C, SIGTERM, an error)."""
        # TODO(author): halt the robot

    def close(self) -> None:
        """Release the robot when the run ends."""
        # TODO(author): close the connection


@hookimpl
def rcmcal_robot_drivers() -> list[RobotDriverSpec]:
    return [
        RobotDriverSpec(
            name=NAME,
            description="TODO(author): one line shown by rcmcal plugins",
            factory=Driver,
            options=(
                DriverOption("host", "str", "127.0.0.1", help="the controller's address"),
                DriverOption("port", "int", 30002, help="its TCP port", minimum=1, maximum=65535),
            ),
        )
    ]
'''

CAMERA_DRIVER = '''\
from __future__ import annotations

import time

import numpy as np
from rcmcal.plugin import BackgroundCapture, CameraDriverSpec, DriverOption, Frame, hookimpl, now_s

NAME = __NAME__


class Camera(BackgroundCapture):
    """A camera of one working plane. BackgroundCapture gives start(), frames(), stop() and
    abort() from grab(); pixel_size_mm (mm per px) gives the scale without a camera file."""

    def __init__(
        self, width: int = 640, height: int = 480, fps: float = 30.0, pixel_size_mm: float = 0.05
    ) -> None:
        self.width, self.height, self.period_s = width, height, 1.0 / fps
        self.pixel_size_mm = pixel_size_mm
        self.frame_size = (width, height)
        self._count = 0

    def open(self) -> None:
        """TODO(author): open the device (its SDK)."""

    def close(self) -> None:
        """TODO(author): release the device; safe to call twice."""

    def grab(self, count: int, timeout_s: float | None = None) -> list[Frame]:
        frames = []
        for _ in range(count):
            time.sleep(self.period_s)  # TODO(author): wait for the device's next image
            image = np.full((self.height, self.width), 128, np.uint8)
            frames.append(Frame(image, self._count, now_s()))
            self._count += 1
        return frames


@hookimpl
def rcmcal_camera_drivers() -> list[CameraDriverSpec]:
    return [
        CameraDriverSpec(
            name=NAME,
            description="TODO(author): one line shown by rcmcal plugins",
            factory=Camera,
            options=(
                DriverOption("width", "int", 640, "px", "image width", minimum=16),
                DriverOption("height", "int", 480, "px", "image height", minimum=16),
                DriverOption("fps", "float", 30.0, "Hz", "frame rate", minimum=0.1),
                DriverOption("pixel_size_mm", "float", 0.05, "mm", "mm per px at the plane"),
            ),
        )
    ]
'''

TRACKER_DRIVER = '''\
from __future__ import annotations

import time

import numpy as np
from rcmcal.plugin import DriverOption, PoseSeries, TrackerDriverBase, TrackerDriverSpec, hookimpl

NAME = __NAME__


class Tracker(TrackerDriverBase):
    """An optical tracker: the marker's poses (4x4, mm) between start() and stop().
    TrackerDriverBase gives the optional tool its default (None: the --tool file gives it)."""

    def __init__(self, rate_hz: float = 60.0) -> None:
        self.rate_hz = rate_hz
        self._started_s = 0.0
        self._poses = PoseSeries(np.empty((0, 4, 4)), np.empty(0), ())

    def open(self) -> None:
        """TODO(author): connect to the tracker."""

    def close(self) -> None:
        """TODO(author): let the tracker go."""

    def start(self) -> None:
        self._started_s = time.monotonic()  # TODO(author): begin tracking

    def stop(self) -> None:
        # TODO(author): end tracking and keep the poses tracked; here a still marker
        count = max(2, int((time.monotonic() - self._started_s) * self.rate_hz))
        matrices = np.tile(np.eye(4), (count, 1, 1))
        matrices[:, :3, 3] = (10.0, -20.0, -1500.0)  # mm, in the tracker's frame
        times = self._started_s + np.arange(count) / self.rate_hz
        self._poses = PoseSeries(matrices, times, tuple(f"pose {k}" for k in range(count)))

    def poses(self) -> PoseSeries:
        return self._poses


@hookimpl
def rcmcal_tracker_drivers() -> list[TrackerDriverSpec]:
    return [
        TrackerDriverSpec(
            name=NAME,
            description="TODO(author): one line shown by rcmcal plugins",
            factory=Tracker,
            options=(DriverOption("rate_hz", "float", 60.0, "Hz", "tracking rate", minimum=1),),
        )
    ]
'''

SEGMENTER = '''\
from __future__ import annotations

import numpy as np
from rcmcal.plugin import Segmentation, SegmenterBase, SegmenterSpec, hookimpl

NAME = __NAME__
#: Grey level below which a pixel is the needle (uint8).
DARK = 100


class Segmenter(SegmenterBase):
    """Finds the needle and its shoulder (hub) coarsely; rcmcal measures the edges itself.
    SegmenterBase gives the optional members their defaults; this one asks for grey frames."""

    image_need = "grey"

    def segment(self, image: np.ndarray) -> Segmentation:
        # TODO(author): your segmentation; here the dark pixels, the widest rows the hub
        grey = image if image.ndim == 2 else image.mean(axis=2)
        if grey.dtype == np.uint16:
            grey = grey / 257.0
        dark = grey < DARK
        widths = dark.sum(axis=1)
        hub_rows = widths > 2 * np.median(widths[widths > 0]) if dark.any() else widths > 0
        shoulder = dark & hub_rows[:, None]
        return Segmentation(dark & ~shoulder, shoulder)


@hookimpl
def rcmcal_segmenters() -> list[SegmenterSpec]:
    return [
        SegmenterSpec(
            name=NAME,
            description="TODO(author): one line shown by rcmcal segmenters",
            factory=Segmenter,
        )
    ]
'''

#: The body of each kind's module, by its ``--kind`` name.
BODIES = {
    "robot-driver": ROBOT_DRIVER,
    "camera-driver": CAMERA_DRIVER,
    "tracker-driver": TRACKER_DRIVER,
    "segmenter": SEGMENTER,
}
