"""Live measurement: track the needle's window from frame to frame (opt-in).

The full-frame path (:func:`rcmcal.vision.evaluate.segment_and_observe`) segments the whole
sensor on every frame. A :class:`LiveTracker` segments only a region of interest (ROI) around
the previous frame's needle and hub, widened by a margin that covers the motion between two
frames of a pivot maneuver, then observes the frame as usual. It falls back to the full-frame
path on the first frame, after a rejected frame, and whenever the needle or the hub touches the
ROI's border (it moved farther than the margin, or the frame is cut).

Exact mapping: the ROI's corner is a multiple of the segmenter's stride ``k`` of the full
frame, and the ROI is segmented at that same stride, so every mask pixel of the ROI is a mask
pixel of the full frame's grid: the ROI's masks keep their size and carry the corner as their
offset (``image = mask * k + corner``, exact), so locating the needle costs the ROI's mask, not
the sensor's. A needle touching the ROI's border where that is not the image border is lost; on
the image border the mask's border test is the full frame's. The observation runs on the full
frame itself (same strips, same
interpolation, same border checks). Only the segmentation's own background fit and threshold
see the ROI instead of the sensor, so a mask may differ from the full-frame one by a boundary
pixel; the measurement is made at full resolution from the image and uses the masks only to
place its strips.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rcmcal.vision.observe import FrameObservation, observe_frame
from rcmcal.vision.segment import Segmentation, SegmentationError, Segmenter

#: Pivot amplitude and sampling the default margin covers (+-6 deg, 60 samples per cycle).
AMPLITUDE_DEG = 6.0
SAMPLES_PER_CYCLE = 60
#: Safety factor on the largest motion between two frames.
MARGIN_FACTOR = 3.0
#: Backlight around the needle, as a fraction of its length: the ROI's own background fit
#: needs enough of it beside a wide hub (a hub filling the ROI's edge reads as foreground).
CONTEXT_FRACTION = 0.1
#: Smallest ROI side, in segmenter strides (the background fit needs a few grid cells).
MIN_ROI_STRIDES = 64


@dataclass
class LiveStats:
    """How the frames were measured: tracked in the ROI, or on the full frame."""

    tracked: int = 0
    full: int = 0
    fallbacks: int = 0  # tracked attempts that had to be redone on the full frame


class LiveTracker:
    """Segment and observe frames one by one, searching only around the last needle.

    Args:
        segmenter: a stride-based segmenter (the builtin ``opencv`` one: an object with a
            ``work_size_px`` attribute and a class that takes it). Other segmenters are used
            on the full frame only.
        lens: passed to :func:`observe_frame` (undistortion).
        amplitude_deg, samples_per_cycle: the pivot motion the margin must cover.
    """

    def __init__(
        self,
        segmenter: Segmenter,
        lens=None,  # noqa: ANN001
        amplitude_deg: float = AMPLITUDE_DEG,
        samples_per_cycle: int = SAMPLES_PER_CYCLE,
    ) -> None:
        self.segmenter = segmenter
        self.lens = lens
        # largest angular step of a sine of this amplitude sampled this often (rad)
        self.step_rad = np.deg2rad(amplitude_deg) * 2 * np.pi / samples_per_cycle
        self.stats = LiveStats()
        self._box: tuple[int, int, int, int] | None = None  # needle + hub, image px
        self._roi_segmenters: dict[int, Segmenter] = {}
        self._trackable = hasattr(segmenter, "work_size_px")

    def reset(self) -> None:
        """Forget the last needle: the next frame is searched on the full frame."""
        self._box = None

    # -- the two paths ---------------------------------------------------------------------

    def _full(self, image: np.ndarray) -> tuple[FrameObservation, Segmentation | None]:
        self.stats.full += 1
        try:
            seg = self.segmenter.segment(image)
        except SegmentationError as exc:
            return FrameObservation(ok=False, reason=str(exc)), None
        return observe_frame(image, seg, self.lens), seg

    def _stride(self, H: int, W: int) -> int:
        return max(1, int(round(max(H, W) / self.segmenter.work_size_px)))

    def _roi_segmenter(self, k: int, side: int) -> Segmenter | None:
        # a segmenter whose stride on the ROI is the full frame's stride k
        key = (k, side)
        seg = self._roi_segmenters.get(key)
        if seg is None:
            try:
                seg = type(self.segmenter)(work_size_px=side / k)
            except TypeError:  # a subclass with another constructor: full frames only
                self._trackable = False
                return None
            self._roi_segmenters[key] = seg
        return seg

    def _roi(self, H: int, W: int, k: int) -> tuple[int, int, int, int]:
        u0, v0, u1, v1 = self._box  # type: ignore[misc]
        length = float(np.hypot(u1 - u0, v1 - v0))
        margin = (MARGIN_FACTOR * self.step_rad + CONTEXT_FRACTION) * length + 4 * k + 16
        lo_u, hi_u = u0 - margin, u1 + margin
        lo_v, hi_v = v0 - margin, v1 + margin
        min_side = MIN_ROI_STRIDES * k
        x0, x1 = _span(lo_u, hi_u, W, k, min_side)
        y0, y1 = _span(lo_v, hi_v, H, k, min_side)
        return x0, y0, x1, y1

    def _tracked(self, image: np.ndarray) -> tuple[FrameObservation, Segmentation] | None:
        H, W = image.shape[:2]
        k = self._stride(H, W)
        x0, y0, x1, y1 = self._roi(H, W, k)
        if (x1 - x0) >= W and (y1 - y0) >= H:
            return None  # the ROI is the frame
        crop = image[y0:y1, x0:x1]
        side = max(x1 - x0, y1 - y0)
        roi_seg = self._roi_segmenter(k, side)
        if roi_seg is None:
            return None
        try:
            s = roi_seg.segment(crop)
        except SegmentationError:
            return None
        if s.reason or float(s.scale) != k:
            return None
        mh, mw = s.needle_mask.shape
        for mask in (s.needle_mask, s.shoulder_mask):
            rows = np.flatnonzero(mask.any(axis=1))
            cols = np.flatnonzero(mask.any(axis=0))
            if rows.size == 0:
                return None
            # touching the ROI's border (where the ROI is not the frame's border): lost
            if (rows[0] == 0 and y0 > 0) or (cols[0] == 0 and x0 > 0):
                return None
            if (rows[-1] == mh - 1 and y1 < H) or (cols[-1] == mw - 1 and x1 < W):
                return None
        # the window's mask grid is the full frame's (arr[::k, ::k]) shifted by corner / k: its
        # pixel (r, c) is the image point (c * k + x0, r * k + y0), exact in floating point
        full_seg = Segmentation(
            s.needle_mask,
            s.shoulder_mask,
            scale=float(k),
            offset=np.array([float(x0), float(y0)]),  # (u, v): broadcasts in to_image
            info=dict(s.info),
        )
        obs = observe_frame(image, full_seg, self.lens)
        if not obs.ok:
            return None
        return obs, full_seg

    # -- per frame -------------------------------------------------------------------------

    def observe(self, image: np.ndarray) -> FrameObservation:
        """One frame's observation (tracked when possible, else full frame)."""
        image = np.asarray(image)
        out = None
        if self._box is not None and self._trackable:
            out = self._tracked(image)
            if out is None:
                self.stats.fallbacks += 1
            else:
                self.stats.tracked += 1
        if out is None:
            out = self._full(image)
        obs, seg = out
        self._box = _box_of(seg) if obs.ok and seg is not None else None
        return obs


def _span(lo: float, hi: float, n: int, k: int, min_side: int) -> tuple[int, int]:
    """``[a, b)`` covering ``[lo, hi]`` within ``[0, n)``, ``a`` a multiple of ``k``."""
    if hi - lo < min_side:
        mid = 0.5 * (lo + hi)
        lo, hi = mid - 0.5 * min_side, mid + 0.5 * min_side
    a = max(0, int(np.floor(lo / k)) * k)
    b = min(n, int(np.ceil(hi)) + 1)
    return a, b


def _box_of(seg: Segmentation) -> tuple[int, int, int, int]:
    """Bounding box (u0, v0, u1, v1), image px, of the needle and hub masks."""
    m = seg.needle_mask | seg.shoulder_mask
    rows = np.flatnonzero(m.any(axis=1))
    cols = np.flatnonzero(m.any(axis=0))
    k = float(seg.scale)
    ou, ov = np.broadcast_to(np.asarray(seg.offset, float), (2,))
    return (
        int(cols[0] * k + ou - k),
        int(rows[0] * k + ov - k),
        int(np.ceil(cols[-1] * k + ou + k)),
        int(np.ceil(rows[-1] * k + ov + k)),
    )


def observe_tracked(
    frames,
    segmenter: Segmenter,
    lens=None,  # noqa: ANN001
) -> tuple[list[FrameObservation], LiveStats]:
    """Observations of ``frames`` in order through one :class:`LiveTracker`."""
    tracker = LiveTracker(segmenter, lens)
    return [tracker.observe(f) for f in frames], tracker.stats
