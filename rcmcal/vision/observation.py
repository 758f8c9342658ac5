"""What the per-frame measurement finds: the observation of a frame, the stable texts of the
reasons a frame is rejected, and the intermediate findings its steps hand on (the coarse
needle of the segmentation, the sub-pixel center line). Image pixel coordinates."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# rejection reasons (stable texts: they are counted and shown to users)
REASON_NO_NEEDLE = "no needle found"
REASON_BORDER = "needle cut by the image border"
REASON_NO_HUB = "no hub (shoulder) found"
REASON_HUB_DETACHED = "hub not at an end of the needle"
REASON_NO_EDGES = "needle edges not measurable"
REASON_NO_FACE = "shoulder face not measurable"


@dataclass(frozen=True)
class FrameObservation:
    """One frame's measurement, image pixel coordinates (undistorted when a camera is given).

    Attributes:
        ok: the frame gave a measurement.
        reason: why not, when ``ok`` is false.
        shoulder_px: (u, v) shoulder point.
        direction_px: unit needle direction hub -> tip, image axes (u right, v down).
        tip_px: approximate tip position (end of the shaft on the center line).
        width_px: measured needle width (edges at the half level: biased by blur and shading).
        diameter_px: the silhouette's width between its edges' steepest points
            (:func:`silhouette_width`), for the depth check.
        line_rms_px: RMS orthogonal residual of the center points about the fitted line.
        points: center points used in the line fit.
        face_points: face-edge points used for the shoulder.
        face_px: (N, 2) those face-edge points (for the thick-part model).
        axis_px: a point of the center line (with ``direction_px``, the line).
        rim_px: light rims inside the silhouette, px per side (about 0 for a matte needle;
            :func:`rcmcal.vision.needle_rims.rim_width`).
        foot_px: how far outside the steepest point each edge leaves the background, px.
        stripe_frac: the part of the silhouette's interior lit far above its darkest level (a
            mirrored light on polished metal; :func:`rcmcal.vision.needle_rims.light_stripe`).
        blur_px: the shaft edges' blur (Gaussian sigma), px.
        face_near_shaft: the face too small for rows clear of the shaft's blur: the shoulder
            was read on the rows right beside the shaft (:func:`rcmcal.vision.hub_face.face_of`).
    """

    ok: bool
    reason: str | None = None
    shoulder_px: np.ndarray | None = None
    direction_px: np.ndarray | None = None
    tip_px: np.ndarray | None = None
    width_px: float = float("nan")
    diameter_px: float = float("nan")
    line_rms_px: float = float("nan")
    points: int = 0
    face_points: int = 0
    face_px: np.ndarray | None = None
    axis_px: np.ndarray | None = None
    rim_px: float = float("nan")
    foot_px: float = float("nan")
    stripe_frac: float = float("nan")
    blur_px: float = float("nan")
    face_near_shaft: bool = False


class FrameRejected(Exception):
    """Internal: the frame cannot be measured, for ``reason``."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True)
class CoarseNeedle:
    """The segmentation's coarse needle: axis, ends and scale, image pixels."""

    e_t: np.ndarray  # unit axis hub -> tip
    shoulder0: np.ndarray
    tip0: np.ndarray
    width0: float  # coarse needle width
    k: float  # image pixels per mask pixel
    hub: np.ndarray  # hub pixel centres (N, 2)


@dataclass(frozen=True)
class CenterLine:
    """The sub-pixel center line: center points, the realigned axis, widths, edge blur."""

    points: np.ndarray
    p_line: np.ndarray
    e_line: np.ndarray
    widths: np.ndarray
    blur: float
    diameter: float  # silhouette width for the depth check (:func:`silhouette_width`)
    rms: float  # of the fit through ``points`` that gave ``p_line``, ``e_line``
    rim: float = float("nan")  # light rims inside the silhouette, px per side (needle_rims)
    foot: float = float("nan")  # the silhouette's foot outside its steepest point, px per side
    stripe: float = float("nan")  # the interior's lit part (needle_rims.light_stripe), 0..1
