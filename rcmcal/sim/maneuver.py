"""Exact 2-D pivot maneuvers in a working plane: the geometry behind simulated frames.

A perfect rotation stage (the paper's validation setup, Fig. 12) turns a rigidly held needle
about a fixed point ``pivot``; when the needle line passes the pivot at a lateral offset, the
motion shows a radial deviation. All lengths in metres, plane coordinates, angles in radians.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rcmcal.geometry.plane import Plane

if TYPE_CHECKING:
    from rcmcal.sim.looks import Look
    from rcmcal.vision.camera import Camera


@dataclass(frozen=True)
class PlaneManeuver:
    """Per-frame needle geometry: shoulder points and unit directions (hub -> tip), (N, 2)."""

    shoulders: np.ndarray
    directions: np.ndarray
    needle_length: float
    angles: np.ndarray


def rotation(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def stage_maneuver(
    pivot: Sequence[float] | np.ndarray = (0.0, 0.0),
    needle_angle: float = np.pi,
    needle_length: float = 0.035,
    rcm_to_tip: float = 0.020,
    lateral_offset: float = 0.0,
    amplitude: float = np.deg2rad(6.0),
    cycles: float = 2.0,
    frames: int = 60,
) -> PlaneManeuver:
    """A symmetric pivot maneuver of a rigid needle on a perfect rotation stage.

    Args:
        pivot: the stage's rotation centre (plane coordinates, m).
        needle_angle: needle direction (hub -> tip) at stage angle 0, radians from axis 1.
        needle_length: shoulder-to-tip length (m).
        rcm_to_tip: distance from the tip of the pivot's projection onto the needle line (m).
        lateral_offset: distance of the needle line from the pivot (m), signed along the
            needle's left normal: a nonzero offset gives a radial deviation.
        amplitude: stage angle amplitude (radians): the stage turns +-amplitude.
        cycles: full back-and-forth cycles (the paper: two at +-6 deg, three at +-14 deg).
        frames: number of frames, evenly spaced in time over the maneuver.
    """
    q = np.asarray(pivot, float)
    d0 = np.array([np.cos(needle_angle), np.sin(needle_angle)])
    n0 = np.array([-d0[1], d0[0]])
    s0 = q - (needle_length - rcm_to_tip) * d0 + lateral_offset * n0
    phase = np.linspace(0.0, 1.0, int(frames))
    theta = amplitude * np.sin(2 * np.pi * cycles * phase)
    rots = np.array([rotation(t) for t in theta])
    shoulders = q[None, :] + np.einsum("kij,j->ki", rots, s0 - q)
    directions = np.einsum("kij,j->ki", rots, d0)
    return PlaneManeuver(shoulders, directions, float(needle_length), theta)


def truth_of(maneuver: PlaneManeuver) -> dict:
    """The geometric truth of a maneuver: the shared estimator on the exact 2-D geometry."""
    from rcmcal.geometry.estimate import estimate_rcm

    est = estimate_rcm(maneuver.shoulders, maneuver.directions, maneuver.needle_length)
    return {
        "rcm_to_tip_mm": float(est.rcm_to_tip * 1e3),
        "deviation_deg": float(np.rad2deg(est.deviation_rad)),
        "rcm_m": est.rcm_point.tolist(),
    }


def render_plane_maneuver(
    maneuver: PlaneManeuver,
    pixel_size_m: float = 0.016e-3,
    width: int = 4024,
    height: int = 3036,
    look: Look | None = None,
    seed: int = 0,
    plane: Plane | None = None,
    center: Sequence[float] | None = None,
) -> tuple[list[np.ndarray], Camera, Plane]:
    """Frames of ``maneuver`` seen by the simulated camera of its plane: (frames, camera, plane).

    The camera is centred on the mean needle midpoint unless ``center`` (plane coordinates, m)
    is given.
    """
    from rcmcal.sim.render import NeedleRenderer
    from rcmcal.vision.camera import plane_camera

    if plane is None:
        plane = Plane(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    if center is None:
        mids = maneuver.shoulders + 0.5 * maneuver.needle_length * maneuver.directions
        center = tuple(np.mean(mids, axis=0))
    camera = plane_camera(
        plane, pixel_size_m=pixel_size_m, width=width, height=height, center=center
    )
    renderer = NeedleRenderer(camera, plane, look, seed)
    frames = [
        renderer.render(s, d, maneuver.needle_length)
        for s, d in zip(maneuver.shoulders, maneuver.directions)
    ]
    return frames, camera, plane
