"""How much of the hub's front face a frame shows beside the shaft, and the shoulder bias that
follows: one rule for the measurement (:mod:`rcmcal.vision.hub_face`, the budget of
:mod:`rcmcal.vision.measurement_budget`) and the prediction before moving
(:mod:`rcmcal.uncertainty.predict`). Pixels, except where a name says mm.

The observer first takes the face rows clear of the shaft's blur (:func:`far_margin_px`
outside its edge); where the face has fewer than :data:`MIN_FACE_ROWS` of them a side, it reads
the rows right beside the shaft (:data:`NEAR_MARGIN_PX`), whose common bias along the needle
grows with the blur (:data:`NEAR_FACE_BIAS_PER_BLUR`). Measured in docs/vision.md ("The
shoulder on a small hub face").
"""

from __future__ import annotations

from dataclasses import dataclass

#: Face rows wanted on each side of the shaft with the blur margin before nearer rows are used.
MIN_FACE_ROWS = 3
#: The near rows: from this far outside the shaft's measured edge, px.
NEAR_MARGIN_PX = 1.0
#: One sigma of a shoulder-point bias along the needle common to all frames, on a face with rows
#: clear of the shaft's blur, px (type B; ``benchmarks/uncertainty_coverage.py``).
SHOULDER_BIAS_PX = 0.1
#: One sigma of the shoulder's bias along the needle where the face was read beside the shaft,
#: px per px of blur sigma: measured on the project's renderer at 0.08-0.15 mm/px, 0.05-0.17 px
#: at a blur of 1.2 px and 0.61 px at 2.2 px (``benchmarks/shoulder_bias.py --pixel-size-mm``).
NEAR_FACE_BIAS_PER_BLUR = 0.25
#: One sigma of the centre line's offset across the needle common to all frames, px (the
#: deviation's share of the budget's segmentation term; measured 0.008-0.027 px on the
#: renderer's looks, ``benchmarks/shoulder_bias.py``).
SHOULDER_ACROSS_BIAS_PX = 0.03
#: The edge blur a prediction assumes when the rig's is not given (the renderer's), px.
DEFAULT_BLUR_PX = 1.2


def far_margin_px(blur: float) -> float:
    """The first choice of face rows: this far outside the shaft's measured edge, px."""
    return 2.5 * max(blur, 0.5) + 2.0


def near_face_bias_px(blur: float) -> float:
    """One sigma of the common shoulder bias along the needle of a face read beside the shaft
    at an edge blur of ``blur`` px (never under :data:`SHOULDER_BIAS_PX`)."""
    return max(SHOULDER_BIAS_PX, NEAR_FACE_BIAS_PER_BLUR * blur)


@dataclass(frozen=True)
class FaceSize:
    """What a prediction knows of the needle and hub as the camera will see them.

    Attributes:
        needle_diameter_mm: the needle's outer diameter.
        face_diameter_mm: the hub's front-face diameter (its flat face, where the shaft enters).
        blur_px: the camera's edge blur, Gaussian sigma in pixels.
    """

    needle_diameter_mm: float
    face_diameter_mm: float
    blur_px: float = DEFAULT_BLUR_PX

    def is_small(self, pixel_size_mm: float) -> bool:
        """Whether, at ``pixel_size_mm``, the face leaves fewer than :data:`MIN_FACE_ROWS` rows
        a side clear of the blur (beyond its corner row, which the observer drops)."""
        band = 0.5 * (self.face_diameter_mm - self.needle_diameter_mm) / pixel_size_mm
        return band - far_margin_px(self.blur_px) < MIN_FACE_ROWS + 1

    def shoulder_bias_px(self, pixel_size_mm: float) -> float:
        """The shoulder's along-needle sigma the measurement will state, px."""
        if self.is_small(pixel_size_mm):
            return near_face_bias_px(self.blur_px)
        return SHOULDER_BIAS_PX
