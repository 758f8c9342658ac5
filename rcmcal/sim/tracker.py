"""The simulated optical tracker: the marker poses of the simulated robot's needle, with the
noise of a real tracker.

A marker is mounted rigidly on the physical robot's tip frame (:data:`MARKER_BACK_MM` back
along the needle and :data:`MARKER_SIDE_MM` to its side, turned); the tracker looks at it from
about 1.5 m (:data:`TRACKER_POSE`). Between :meth:`SimTracker.start` and
:meth:`SimTracker.stop` it tracks what the robot driver reached (a ``sim`` robot, the
``pybullet`` dry run), ``oversample`` poses per commanded sample (a 60 Hz tracker on a 15 Hz
trajectory; the joints interpolated linearly in between). Each pose gets Gaussian noise of a
3-D RMS of ``noise_mm`` on the marker's position and of ``noise_deg`` on its orientation (about
the marker's own axes), as trackers state their RMS error; a pose is dropped with probability ``drop_fraction`` (the marker out of view). The
true tool definition is :attr:`SimTracker.tool`. Units: mm and degrees at the interface.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from rcmcal.contracts import RobotDriver, TrackerDriverBase, complete
from rcmcal.errors import RcmcalError
from rcmcal.tracking.poses import PoseSeries
from rcmcal.tracking.tool import ToolDefinition

if TYPE_CHECKING:
    from rcmcal.robot.setup import RobotSetup

#: The marker's mount on the tip frame: back along the needle, to its side (mm), turned (rad).
MARKER_BACK_MM = 90.0
MARKER_SIDE_MM = 40.0
MARKER_TURN_RAD = (0.3, -0.2, 0.5)
#: The robot's world in the tracker's frame: a rotation vector (rad) and a translation (mm).
TRACKER_POSE = ((0.4, -1.1, 0.7), (120.0, -60.0, -1500.0))
DEFAULT_NOISE_MM = 0.1
DEFAULT_NOISE_DEG = 0.05
DEFAULT_OVERSAMPLE = 4


def _transform(rotvec: tuple[float, float, float], translation: np.ndarray) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, :3] = pin.exp3(np.asarray(rotvec, float))
    matrix[:3, 3] = translation
    return matrix


def marker_mount(needle_axis: np.ndarray) -> np.ndarray:
    """The marker's pose in the tip frame (4x4, mm) for a needle along ``needle_axis``."""
    axis = np.asarray(needle_axis, float) / np.linalg.norm(needle_axis)
    side = np.cross(axis, [1.0, 0.0, 0.0])
    if np.linalg.norm(side) < 1e-6:
        side = np.cross(axis, [0.0, 1.0, 0.0])
    side /= np.linalg.norm(side)
    return _transform(MARKER_TURN_RAD, -MARKER_BACK_MM * axis + MARKER_SIDE_MM * side)


def interpolate(q: np.ndarray, oversample: int) -> np.ndarray:
    """``oversample`` joint states per step between consecutive rows of ``q`` (and the last)."""
    if oversample <= 1 or len(q) < 2:
        return np.asarray(q, float)
    fractions = np.arange(oversample) / oversample
    steps = q[:-1, None, :] + fractions[None, :, None] * np.diff(q, axis=0)[:, None, :]
    return np.vstack([steps.reshape(-1, q.shape[1]), q[-1:]])


class SimTracker(TrackerDriverBase):
    """The simulated tracker of a simulated robot driver (see the module docstring)."""

    def __init__(
        self,
        setup: RobotSetup,
        robot: RobotDriver,
        noise_mm: float = DEFAULT_NOISE_MM,
        noise_deg: float = DEFAULT_NOISE_DEG,
        drop_fraction: float = 0.0,
        oversample: int = DEFAULT_OVERSAMPLE,
        seed: int = 0,
    ) -> None:
        if complete(robot, "robot driver").physical is None:  # physical and reached: sim only
            raise RcmcalError(
                "the sim tracker tracks a simulated robot: use it with the sim or pybullet "
                "robot driver"
            )
        self.setup, self.robot = setup, robot
        self.noise_mm, self.noise_deg = noise_mm, noise_deg
        self.drop_fraction, self.oversample = drop_fraction, oversample
        self._rng = np.random.default_rng(seed)
        self.mount = marker_mount(setup.needle.axis)
        self.tracker_from_world = _transform(TRACKER_POSE[0], np.asarray(TRACKER_POSE[1]))
        inverse = np.linalg.inv(self.mount)
        #: the true tool definition (the needle in the marker frame)
        self.tool = ToolDefinition(
            inverse[:3, 3], inverse[:3, :3] @ setup.needle.axis, setup.needle_length_m * 1e3, "sim"
        )

    def open(self) -> None:
        pass

    def close(self) -> None:
        pass

    def start(self) -> None:
        self.robot.reached = None

    def stop(self) -> None:
        pass

    def exact_poses(self, q: np.ndarray) -> np.ndarray:
        """(N, 4, 4) noise-free marker poses in the tracker frame (mm) at joint states ``q``."""
        model = self.robot.physical
        frame = model.frame_id(self.setup.needle.tip_frame)
        poses = np.empty((len(q), 4, 4))
        for k, row in enumerate(q):
            pose = model.frame_pose(row, frame)
            world = np.eye(4)
            world[:3, :3] = pose.rotation
            world[:3, 3] = pose.translation * 1e3
            poses[k] = self.tracker_from_world @ world @ self.mount
        return poses

    def poses(self) -> PoseSeries:
        """What the tracker saw of the motion since :meth:`start` (noisy, some dropped)."""
        reached = self.robot.reached
        if reached is None:
            raise RcmcalError("the sim tracker saw no motion")
        exact = self.exact_poses(interpolate(np.asarray(reached, float), self.oversample))
        count = len(exact)
        noisy = exact.copy()
        per_axis = 1.0 / np.sqrt(3.0)  # the noise figures are 3-D RMS, as trackers specify
        turns = self._rng.normal(0.0, per_axis * np.radians(self.noise_deg), (count, 3))
        for k in range(count):
            noisy[k, :3, :3] = exact[k, :3, :3] @ pin.exp3(turns[k])
        noisy[:, :3, 3] += self._rng.normal(0.0, per_axis * self.noise_mm, (count, 3))
        keep = self._rng.random(count) >= self.drop_fraction
        times = np.full(count, np.nan)  # the simulation keeps no clock
        labels = tuple(f"sim pose {k}" for k in np.flatnonzero(keep))
        return PoseSeries(noisy[keep], times[keep], labels, int(count - keep.sum()))
