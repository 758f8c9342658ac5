"""The needle's depth off a camera's board plane, measured through a second camera.

A needle that lies ``d`` off the board plane its camera was calibrated on scales every length
measured in that plane by about ``Z / (Z - d)`` (0.67 % per mm at 150 mm). The camera of the
other working plane sees that depth side-on. Both cameras grab during the maneuver; their
camera files share one rig frame (``rig_rvec``, ``rig_tvec``: each board's pose in it). Per
frame pair:

- the side camera's needle axis (its observed centre line) and its centre span a plane in the
  rig frame: the needle's axis lies in it;
- the plane camera's ray through its observed shoulder point meets that plane at the shoulder,
  in 3-D;
- the shoulder's distance off the plane camera's board (towards that camera: +) is the depth.

This is exact under the pinhole for any camera pose (no small-angle approximation); it uses the
side camera's centre line only (not its shoulder point, which a hub seen obliquely can shift
along the needle). Frames are paired by their position in the maneuver (frame ``i`` of ``n``
with frame ``round(i (m - 1) / (n - 1))`` of ``m``; the same index when both cameras delivered
the same count). The depth is the median over the pairs, its uncertainty the pairs' scatter
(1.4826 MAD / sqrt(pairs)). Units: millimetres at the interface.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rcmcal.errors import RcmcalError

if TYPE_CHECKING:
    from rcmcal.vision.camera_model import CameraModel
    from rcmcal.vision.observation import FrameObservation

#: Fewest frame pairs a depth is measured from.
MIN_PAIRS = 3
#: Pixels along the side camera's centre line between its two points that span the plane.
_LINE_STEP_PX = 256.0
#: The plane camera's ray must meet the side camera's needle plane at more than this angle's
#: sine (the two views must not look along each other).
MIN_CROSSING_SINE = 0.2


class NeedleOffsetError(RcmcalError):
    """The depth cannot be measured through the other camera (named reason)."""


@dataclass(frozen=True)
class NeedleOffset:
    """The needle's depth off a camera's board plane (mm, towards that camera: +).

    Attributes:
        depth_mm: the median over the frame pairs.
        std_mm: its uncertainty (1.4826 MAD of the pairs / sqrt(pairs)).
        spread_mm: the pairs' own scatter (1.4826 MAD), mm.
        pairs: frame pairs used.
        side: the name of the camera (its plane) that measured it.
        matched_by: how the frames were paired: "order" (the loop's) or "time_stamp"
            (:mod:`rcmcal.vision.side_camera`).
    """

    depth_mm: float
    std_mm: float
    spread_mm: float
    pairs: int
    side: str
    matched_by: str = "order"

    def as_dict(self) -> dict:
        return {
            "depth_mm": self.depth_mm,
            "std_mm": self.std_mm,
            "spread_mm": self.spread_mm,
            "pairs": self.pairs,
            "from_camera": self.side,
            "matched_by": self.matched_by,
        }


def pair_indices(n: int, m: int) -> list[tuple[int, int]]:
    """Frame ``i`` of ``n`` with the frame at the same position in the maneuver of ``m``."""
    if n <= 0 or m <= 0:
        return []
    if n == 1:
        return [(0, 0)]
    return [(i, int(round(i * (m - 1) / (n - 1)))) for i in range(n)]


def _side_plane(side: CameraModel, obs: FrameObservation) -> tuple[np.ndarray, np.ndarray]:
    """The plane (a point on it, unit normal; rig frame, m) through the side camera's centre
    that holds the needle's axis as that camera sees it."""
    on_line = obs.axis_px if obs.axis_px is not None else obs.shoulder_px
    p = np.asarray(on_line, float)
    q = p + _LINE_STEP_PX * np.asarray(obs.direction_px, float)
    rays = side.rays_rig(np.stack([p, q]))
    normal = np.cross(rays[0], rays[1])
    return side.centre_rig_m(), normal / np.linalg.norm(normal)


def _shoulder_rig(
    plane_camera: CameraModel, obs: FrameObservation, point: np.ndarray, normal: np.ndarray
) -> np.ndarray | None:
    """Where the plane camera's ray through its shoulder point meets the side plane (rig, m);
    None when the ray runs (nearly) along that plane."""
    ray = plane_camera.rays_rig(np.asarray(obs.shoulder_px, float))[0]
    crossing = float(ray @ normal)
    if abs(crossing) < MIN_CROSSING_SINE:
        return None
    centre = plane_camera.centre_rig_m()
    return centre + ((point - centre) @ normal / crossing) * ray


def needle_offset(
    plane_observations: Sequence[FrameObservation | None],
    plane_camera: CameraModel,
    side_observations: Sequence[FrameObservation | None],
    side_camera: CameraModel,
    side: str = "other",
) -> NeedleOffset:
    """The needle's depth off ``plane_camera``'s board, from both cameras' observations of the
    same maneuver (ideal pixels; see the module docstring).

    Raises:
        NeedleOffsetError: a camera file without a rig pose, fewer than :data:`MIN_PAIRS`
            frame pairs in which both cameras saw the needle, or views that look along each
            other.
    """
    for model in (plane_camera, side_camera):
        if not model.has_rig_pose:
            raise NeedleOffsetError(
                f"{model.source}: no rig pose (rig_rvec, rig_tvec), so the other camera "
                "cannot measure the needle's depth"
            )
    depths, crossing_failures = [], 0
    for i, j in pair_indices(len(plane_observations), len(side_observations)):
        a, b = plane_observations[i], side_observations[j]
        if a is None or b is None or not a.ok or not b.ok:
            continue
        point, normal = _side_plane(side_camera, b)
        shoulder = _shoulder_rig(plane_camera, a, point, normal)
        if shoulder is None:
            crossing_failures += 1
            continue
        depths.append(float(plane_camera.depth_off_board_m(shoulder)[0]) * 1e3)
    if len(depths) < MIN_PAIRS:
        why = (
            f"; in {crossing_failures} the two cameras look along each other"
            if (crossing_failures)
            else ""
        )
        raise NeedleOffsetError(
            f"the needle's depth through camera {side} needs {MIN_PAIRS} frame pairs in "
            f"which both cameras saw the needle, got {len(depths)}{why}"
        )
    values = np.array(depths)
    median = float(np.median(values))
    spread = float(1.4826 * np.median(np.abs(values - median)))
    return NeedleOffset(median, spread / np.sqrt(len(values)), spread, len(values), side)
