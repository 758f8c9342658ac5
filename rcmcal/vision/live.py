"""Live measurement: follow the needle's window from frame to frame.

The full-frame path (:func:`segment_and_observe`) segments the whole
sensor on every frame. A :class:`NeedleFollower` segments only a window around the previous
frame's needle and hub, widened by a margin that covers the motion between two frames of a
pivot maneuver, then observes the frame as usual. It falls back to the full-frame path on the
first frame, after a rejected frame, and whenever the needle or the hub touches the window's
border (it moved farther than the margin, or the frame is cut).

Same result as the full frame: the window is a window of the segmenter's own working grid
(``segment_window`` of the builtin ``opencv`` segmenter). Its background is fitted on the whole
frame's coarse grid, and its foreground threshold is the full frame's: the contrast floor,
reused from the last frame while the noise stays well below it (the usual backlit case, and the
fast one; the noise is estimated on a whole frame again every ``NOISE_RECHECK_FRAMES``), else
the frame's own noise estimate on the whole working grid (a noisy frame: exact, but it costs
most of a full-frame segmentation). Inside the window the masks are then the full
frame's, pixel for pixel, and the observation (made at full resolution on the full image, same
strips) is the same to the last bit. Only another object elsewhere in the frame, which the full
frame's needle-width estimate would see and the window does not, can make them differ.
Segmenters without ``segment_window`` are used on the full frame only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rcmcal.contracts import complete
from rcmcal.vision.observation import FrameObservation
from rcmcal.vision.observe import observe_frame
from rcmcal.vision.segment import Segmentation, SegmentationError, Segmenter

if TYPE_CHECKING:
    from rcmcal.vision.camera import Camera
    from rcmcal.vision.camera_model import CameraModel

#: Pivot amplitude and sampling the default margin covers (+-6 deg, 60 samples per cycle).
AMPLITUDE_DEG = 6.0
SAMPLES_PER_CYCLE = 60
#: Safety factor on the largest motion between two frames.
MARGIN_FACTOR = 3.0
#: Smallest window side, in working-grid samples.
MIN_WINDOW_SAMPLES = 24
#: Frames a reused foreground threshold is trusted for before the noise is estimated again on
#: the whole frame (about a second at the cameras' frame rates; the noise follows exposure,
#: gain and light, which do not change within a maneuver).
NOISE_RECHECK_FRAMES = 30


def segment_and_observe(
    image: np.ndarray, segmenter: Segmenter, lens: Camera | CameraModel | None = None
) -> FrameObservation:
    """Segment and observe one frame on its own, the full-frame path (``lens``: undistorts);
    bad frames come back rejected."""
    try:
        seg = segmenter.segment(image)
    except SegmentationError as exc:
        return FrameObservation(ok=False, reason=str(exc))
    return observe_frame(image, seg, lens)


@dataclass
class FollowerStats:
    """How the frames were measured: followed in the window, or on the full frame."""

    followed: int = 0
    full: int = 0
    fallbacks: int = 0  # attempts in the window that had to be redone on the full frame


class NeedleFollower:
    """Segment and observe frames one by one, searching only around the last needle.

    Args:
        segmenter: any segmenter; one with ``segment_window`` (the builtin ``opencv``) is
            followed, others are used on the full frame.
        lens: passed to :func:`observe_frame` (undistortion; None: ideal pixels already).
        amplitude_deg, samples_per_cycle: the pivot motion the margin must cover.
    """

    def __init__(
        self,
        segmenter: Segmenter,
        lens: Camera | CameraModel | None = None,
        amplitude_deg: float = AMPLITUDE_DEG,
        samples_per_cycle: int = SAMPLES_PER_CYCLE,
    ) -> None:
        self.segmenter = segmenter
        self.lens = lens
        # largest angular step of a sine of this amplitude sampled this often (rad)
        self.step_rad = np.deg2rad(amplitude_deg) * 2 * np.pi / samples_per_cycle
        self.stats = FollowerStats()
        self._box: tuple[int, int, int, int] | None = None  # needle + hub, image px
        self._k = 1  # image px per working-grid sample of the last full frame
        self._threshold: float | None = None  # the last segmentation's window_threshold
        self._reused = 0  # frames in the window since the noise was last estimated on a full frame
        self._followable = callable(complete(segmenter, "segmenter").segment_window)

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
        if not seg.reason:
            self._k = max(1, int(round(float(seg.scale))))
            self._reused = 0
        return observe_frame(image, seg, self.lens), seg

    def _window(self, H: int, W: int) -> tuple[tuple[int, int], tuple[int, int]]:
        """Working-grid rows and columns ``[start, stop)`` around the last needle."""
        k = self._k
        u0, v0, u1, v1 = self._box  # type: ignore[misc]
        length = float(np.hypot(u1 - u0, v1 - v0))
        margin = MARGIN_FACTOR * self.step_rad * length + 4 * k + 16
        h, w = -(-H // k), -(-W // k)
        return _span(v0 - margin, v1 + margin, h, k), _span(u0 - margin, u1 + margin, w, k)

    def _in_window(self, image: np.ndarray) -> tuple[FrameObservation, Segmentation] | None:
        H, W = image.shape[:2]
        k = self._k
        (r0, r1), (c0, c1) = self._window(H, W)
        h, w = -(-H // k), -(-W // k)
        if r1 - r0 >= h and c1 - c0 >= w:
            return None  # the window is the frame
        threshold = self._threshold if self._reused < NOISE_RECHECK_FRAMES else None
        try:
            s = self.segmenter.segment_window(image, (r0, r1), (c0, c1), threshold)
        except SegmentationError:
            return None
        self._reused = self._reused + 1 if threshold is not None else 0
        if s.reason or float(s.scale) != k:
            return None
        mh, mw = s.needle_mask.shape
        for mask in (s.needle_mask, s.shoulder_mask):
            rows = np.flatnonzero(mask.any(axis=1))
            cols = np.flatnonzero(mask.any(axis=0))
            if rows.size == 0:
                return None
            # touching the window's border (where it is not the frame's border): lost
            if (rows[0] == 0 and r0 > 0) or (cols[0] == 0 and c0 > 0):
                return None
            if (rows[-1] == mh - 1 and r1 < h) or (cols[-1] == mw - 1 and c1 < w):
                return None
        obs = observe_frame(image, s, self.lens)
        if not obs.ok:
            return None
        return obs, s

    # -- per frame -------------------------------------------------------------------------

    def observe(self, image: np.ndarray) -> FrameObservation:
        """One frame's observation (in the window when possible, else on the full frame)."""
        image = np.asarray(image)
        out = None
        if self._box is not None and self._followable:
            out = self._in_window(image)
            if out is None:
                self.stats.fallbacks += 1
            else:
                self.stats.followed += 1
        if out is None:
            out = self._full(image)
        obs, seg = out
        self._box = _box_of(seg) if obs.ok and seg is not None else None
        if seg is not None and not seg.reason:
            self._threshold = seg.info.get("window_threshold")
        return obs


def _span(lo: float, hi: float, n: int, k: int) -> tuple[int, int]:
    """Working-grid ``[a, b)`` (samples of stride ``k``) covering image px ``[lo, hi]``."""
    if hi - lo < MIN_WINDOW_SAMPLES * k:
        mid = 0.5 * (lo + hi)
        lo, hi = mid - 0.5 * MIN_WINDOW_SAMPLES * k, mid + 0.5 * MIN_WINDOW_SAMPLES * k
    a = max(0, int(np.floor(lo / k)))
    b = min(n, int(np.ceil(hi / k)) + 1)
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
