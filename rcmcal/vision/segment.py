"""The segmenter protocol: a backend finds the needle and its plastic shoulder (hub) in a frame.

A backend (registered through the ``rcmcal_segmenters`` hook) is any object with
``segment(image) -> Segmentation``; the command resolves its name once and hands the instance
to the vision pipeline. Masks may be at a reduced resolution: ``scale`` and
``offset`` map a mask pixel centre to image pixel coordinates (``image = mask * scale +
offset``). The per-frame observation (:mod:`rcmcal.vision.observe`) uses the masks only to
locate the needle and the hub coarsely, then measures edges at full resolution in the image
itself, so a backend need not be sub-pixel accurate.

A backend may declare the image it needs as ``image_need``: ``"grey"`` (frame files are then
decoded to luma only, and frames in memory converted to it), ``"colour"`` (BGR), or
``"stored"`` (the default: as the file holds it); see :mod:`rcmcal.vision.frames`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from rcmcal.errors import RcmcalError


class SegmentationError(RcmcalError):
    """A frame cannot be segmented at all (unsupported image type)."""


@dataclass
class Segmentation:
    """Needle and shoulder masks of one frame.

    Attributes:
        needle_mask: boolean mask of the needle shaft (without the hub).
        shoulder_mask: boolean mask of the plastic shoulder (hub).
        scale: image pixels per mask pixel.
        offset: image coordinate of the centre of mask pixel (0, 0), per axis.
        reason: set when the backend rejects the frame (``"blank frame"`` ...): why.
        info: backend-specific extras (e.g. ``needle_radius_px``), for diagnostics.
    """

    needle_mask: np.ndarray
    shoulder_mask: np.ndarray
    scale: float = 1.0
    offset: float = 0.0
    reason: str | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def to_image(self, rows_cols: np.ndarray) -> np.ndarray:
        """Image pixel coordinates (u, v) of mask pixel indices (row, col), shape (N, 2)."""
        rc = np.asarray(rows_cols, float).reshape(-1, 2)
        return np.stack([rc[:, 1], rc[:, 0]], axis=1) * self.scale + self.offset

    @classmethod
    def rejected(cls, reason: str, shape: tuple[int, int] = (1, 1)) -> Segmentation:
        empty = np.zeros(shape, bool)
        return cls(empty, empty.copy(), reason=reason)


@runtime_checkable
class Segmenter(Protocol):
    """What a segmentation backend provides."""

    def segment(self, image: np.ndarray) -> Segmentation:
        """Segment one frame: (H, W) grey or (H, W, 3) BGR, uint8, uint16 or float."""
        ...
