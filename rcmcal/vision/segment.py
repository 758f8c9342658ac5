"""The segmenter protocol explained (declared in :mod:`rcmcal.contracts`, re-exported here):
a backend finds the needle and its plastic shoulder (hub) in a frame.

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

from rcmcal.contracts import Segmentation, SegmentationError, Segmenter, SegmenterBase

__all__ = ["Segmentation", "SegmentationError", "Segmenter", "SegmenterBase"]
