"""Perspective of thick parts: the hub's front face seen obliquely, undone under the pinhole.

The needle and the hub are cylinders whose axis lies in the measurement plane. A camera ray
through a plane point at lateral distance ``s`` from the axis crosses a cylinder of radius
``r`` between heights ``z-`` and ``z+`` above the plane, and along the axis its position changes
by ``k_t`` per unit height (``k_t``, ``k_s``: the ray's slopes along and across the axis,
relative to the plane normal; about ``x / Z`` for a point ``x`` off the optical axis at working
distance ``Z``). So the hub (``t <= 0`` behind its flat front face at the shoulder) is hit by
rays whose plane point lies up to ``|k_t| h(s)`` in front of the face, ``h = sqrt(r^2 - s^2)``:
its silhouette moves towards the tip by up to ``x r / Z`` (0.06 mm at x = 8 mm, r = 1.1 mm,
Z = 150 mm), and the shoulder with it. With the hub's front radius known, each observed face
point is moved back by the chord's nearest offset, and the face line fitted again.

With ``q = 1 + k_s^2``: ``z = (-s k_s +- sqrt(r^2 q - s^2)) / q``; the nearest offset along the axis
is ``k_t z_c - |k_t| h`` with ``z_c = -s k_s / q`` and ``h = sqrt(r^2 q - s^2) / q``.
"""

from __future__ import annotations

import numpy as np

from rcmcal.vision.camera_model import CameraModel
from rcmcal.vision.hub_face import face_line_offset


def chord_offsets(
    s: np.ndarray, r: float, k_t: np.ndarray, k_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(r_eff - |s|, nearest and farthest t offset of the chord) of rays at lateral ``s``."""
    q = 1.0 + k_s * k_s
    inside = r * np.sqrt(q) - np.abs(s)
    h = np.sqrt(np.maximum(r * r * q - s * s, 0.0)) / q
    zc = -s * k_s / q
    return inside, k_t * zc - np.abs(k_t) * h, k_t * zc + np.abs(k_t) * h


def ray_slopes(
    model: CameraModel, ideal_px: np.ndarray, d_mm: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Slopes (k_t, k_s) of the rays through ``ideal_px`` along the plane direction ``d_mm``
    and across it, per unit height above the plane towards the camera."""
    p = np.atleast_2d(np.asarray(ideal_px, float))
    rays_c = np.hstack([p, np.ones((len(p), 1))]) @ np.linalg.inv(model.K).T
    w = rays_c @ model.R  # board frame (R: board -> camera)
    flip = model._flip
    w1, w2, wn = w[:, 0], flip * w[:, 1], flip * w[:, 2]  # plane axes e1, e2 and normal
    perp = np.array([-d_mm[1], d_mm[0]])
    k_t = (w1 * d_mm[0] + w2 * d_mm[1]) / wn
    k_s = (w1 * perp[0] + w2 * perp[1]) / wn
    return k_t, k_s


def shoulder_mm(
    model: CameraModel,
    face_px: np.ndarray,
    axis_px: np.ndarray,
    direction_px: np.ndarray,
    hub_radius_mm: float,
) -> np.ndarray:
    """The shoulder point (plane mm) from one frame's face points, undoing the oblique face.

    Args:
        face_px: (N, 2) ideal pixels of the observed face silhouette.
        axis_px, direction_px: the center line in ideal pixels.
        hub_radius_mm: radius of the hub's front face.
    """
    c = model.ideal_to_plane_mm(np.asarray(axis_px)[None, :])[0]
    q = model.ideal_to_plane_mm((np.asarray(axis_px) + 256.0 * np.asarray(direction_px))[None, :])
    d = (q[0] - c) / np.linalg.norm(q[0] - c)
    n = np.array([-d[1], d[0]])
    pts = model.ideal_to_plane_mm(face_px) - c
    ss, tt = pts @ n, pts @ d
    k_t, k_s = ray_slopes(model, face_px, d)
    _, lo, _ = chord_offsets(ss, hub_radius_mm, k_t, k_s)
    return c + face_line_offset(ss, tt + lo) * d
