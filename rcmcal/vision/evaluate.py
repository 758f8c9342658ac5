"""RCM from camera frames: frames -> per-frame observations -> the shared RCM estimator.

Each frame's observation (ideal image pixels: u right, v down) is mapped into right-handed plane
coordinates in millimetres by a :mod:`rcmcal.vision.plane_map` map before it reaches
:func:`rcmcal.geometry.estimate.estimate_rcm` (which the analyzer also uses, on exact geometry): through
the camera model (undistortion, then the plane's homography) when one with a plane pose is
given, else ``(u, -v) * pixel_size_mm``. Uncertainty: bootstrap over frames.

Two entry points: :func:`evaluate_frames` (in-memory frames, for the calibration loop) and
:func:`evaluate_folder` (a recorded maneuver on disk, ``rcmcal evaluate``).
"""

from __future__ import annotations

import logging
import os
from collections import Counter
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rcmcal.geometry.estimate import EstimationError, RcmEstimate, bootstrap_std, estimate_rcm
from rcmcal.vision.camera import Camera
from rcmcal.vision.camera_model import CameraModel
from rcmcal.vision.frames import VisionInputError, as_needed, image_need, list_frames
from rcmcal.vision.measurement_budget import camera_budget, weak_camera
from rcmcal.vision.needle_depth import NEEDLE_DIAMETER_MM, needle_depth
from rcmcal.vision.needle_offset import NeedleOffset
from rcmcal.vision.observation import FrameObservation
from rcmcal.vision.parallel import (
    FileResult,
    FollowerLanes,
    FrameCallback,
    observe_files,
    resolve_workers,
)
from rcmcal.vision.plane_map import (
    PixelScale,
    PlaneMap,
    PlaneMetric,
    directions_mm,
    shoulders_mm,
)
from rcmcal.vision.segment import Segmenter

log = logging.getLogger(__name__)

REASON_UNREADABLE = "unreadable or corrupt image"
#: Bootstrap resamples for the uncertainty.
BOOTSTRAP_SAMPLES = 200
#: Needle width (px) below which the result carries a precision warning.
NARROW_NEEDLE_PX = 8.0
#: Relative mismatch between measured and given needle length that triggers a warning.
LENGTH_WARNING_FRACTION = 0.05


def _summarise_rejections(rejected: Counter, total: int) -> str:
    parts = ", ".join(f"{reason}: {n}" for reason, n in rejected.most_common())
    return f"{sum(rejected.values())} of {total} frames rejected ({parts})"


def _plane_inputs(used: list[FrameObservation], plane_map: PlaneMap) -> tuple:
    """Shoulder points (mm) and unit directions of the used frames, in the plane."""
    shoulders_px = np.array([o.shoulder_px for o in used])
    dirs_px = np.array([o.direction_px for o in used])
    return shoulders_mm(plane_map, used), directions_mm(plane_map, shoulders_px, dirs_px)


def _measured_length_mm(used: list[FrameObservation], plane_map: PlaneMap) -> float:
    with_tip = [o for o in used if o.tip_px is not None]
    if not with_tip:
        return float("nan")
    tips = plane_map.to_plane_mm(np.array([o.tip_px for o in with_tip]))
    shoulders = plane_map.to_plane_mm(np.array([o.shoulder_px for o in with_tip]))
    return float(np.median(np.linalg.norm(tips - shoulders, axis=1)))


def _quality_warnings(
    used: list[FrameObservation], measured: float, rcm_to_tip: float, needle_length_mm: float
) -> list[str]:
    warnings = []
    if np.isfinite(measured) and (
        abs(measured - needle_length_mm) > LENGTH_WARNING_FRACTION * needle_length_mm
    ):
        warnings.append(
            f"the needle measures {measured:.2f} mm from shoulder to tip in the frames, "
            f"not {needle_length_mm:g} mm: check the needle length and the camera's scale"
        )
    width = float(np.median([o.width_px for o in used]))
    if width < NARROW_NEEDLE_PX:
        warnings.append(
            f"the needle is only {width:.1f} px wide in the frames: expect errors of a few "
            "hundredths of a mm; a finer pixel size measures better"
        )
    if rcm_to_tip <= 0 or rcm_to_tip >= 2 * needle_length_mm:
        warnings.append(
            f"the RCM lies {rcm_to_tip:.2f} mm from the tip, outside the needle: "
            "is this a pivot maneuver?"
        )
    return warnings


def evaluate_observations(
    observations: Sequence[FrameObservation],
    pixel_size_mm: float | None = None,
    needle_length_mm: float = 35.0,
    frames_total: int | None = None,
    extra_rejections: Counter | None = None,
    warnings: list[str] | None = None,
    bootstrap_samples: int = BOOTSTRAP_SAMPLES,
    include_observations: bool = False,
    plane_map: PlaneMap | None = None,
    needle_diameter_mm: float = NEEDLE_DIAMETER_MM,
    scale_sigmas: tuple[float | None, float | None] = (None, None),
) -> dict[str, Any]:
    """RCM result (``rcmcal evaluate``'s JSON) from per-frame observations (ideal pixels).

    ``plane_map`` turns pixels into plane millimetres; without it, ``pixel_size_mm`` (mm per
    pixel at the needle's plane) does. ``needle_length_mm``: shoulder to tip. ``scale_sigmas``:
    a hand-given pixel size's relative sigma and a depth correction's sigma (mm), None when
    exact or absent, for ``uncertainty`` (:mod:`rcmcal.vision.measurement_budget`).
    """
    plane_map = plane_map or PixelScale(_checked_pixel_size(pixel_size_mm))
    _check_length(needle_length_mm)
    warnings = list(warnings or [])
    used, rejected, total = _tally(observations, frames_total, extra_rejections)
    if rejected:
        warnings.append(_summarise_rejections(rejected, total))
    if not used:
        detail = _summarise_rejections(rejected, total) if rejected else "none"
        raise VisionInputError("no usable frames: " + detail)
    shoulders, directions = _plane_inputs(used, plane_map)
    try:
        est = estimate_rcm(shoulders, directions, needle_length_mm)
    except EstimationError as exc:
        detail = f"; {_summarise_rejections(rejected, total)}" if rejected else ""
        raise EstimationError(f"{exc}{detail}") from None
    std_mm, std_rad = bootstrap_std(shoulders, directions, needle_length_mm, bootstrap_samples)
    measured = _measured_length_mm(used, plane_map)
    warnings += _quality_warnings(used, measured, est.rcm_to_tip, needle_length_mm)
    depth = needle_depth(used, plane_map, needle_diameter_mm)
    warnings += depth.warnings(est.shoulder_to_rcm)
    std = (std_mm, std_rad)
    budget = camera_budget(used, plane_map, est, std, needle_length_mm, depth, *scale_sigmas)
    result = {
        "frames": int(total),
        "frames_used": len(used),
        **_estimate_keys(est, plane_map, std_mm, std_rad),
        "warnings": warnings,
        "frames_rejected": dict(rejected),
        "shoulder_to_rcm_mm": float(est.shoulder_to_rcm),
        "angle_spread_deg": float(np.rad2deg(est.angle_spread_rad)),
        "line_residual_rms_mm": float(est.line_residual_rms),
        "needle_length_measured_mm": measured,
        "pixel_size_mm": float(plane_map.pixel_size_mm),
        "scale": plane_map.kind,
        "needle_diameter_measured_mm": depth.measured_diameter_mm,
        "needle_depth_mm": depth.depth_mm,
        "needle_depth_std_mm": depth.depth_std_mm,
        "needle_depth": depth.as_dict(),
        "uncertainty": {**budget.as_dict(), "weak": weak_camera(plane_map)},
    }
    if include_observations:  # the estimator's input, for figures (plane mm, right-handed)
        result["observations"] = {
            "shoulders_mm": shoulders.tolist(),
            "directions": directions.tolist(),
        }
    return result


def _tally(
    observations: Sequence[FrameObservation],
    frames_total: int | None,
    extra_rejections: Counter | None,
) -> tuple[list[FrameObservation], Counter, int]:
    """The usable observations, the rejections by reason and the frame count."""
    rejected = Counter(extra_rejections or {})
    used = [o for o in observations if o.ok]
    for o in observations:
        if not o.ok:
            rejected[o.reason or "rejected"] += 1
    total = (
        frames_total
        if frames_total is not None
        else len(observations) + sum((extra_rejections or {}).values())
    )
    return used, rejected, total


def _estimate_keys(est: RcmEstimate, plane_map: PlaneMap, std_mm: float, std_rad: float) -> dict:
    """The RCM and its uncertainty (mm, degrees; ``rcm_px``: image pixels)."""
    rcm_px = plane_map.to_image_px(est.rcm_point[None, :])[0]
    return {
        "rcm_to_tip_mm": float(est.rcm_to_tip),
        "deviation_deg": float(np.rad2deg(est.deviation_rad)),
        "rcm_px": [float(rcm_px[0]), float(rcm_px[1])],
        "rcm_to_tip_std_mm": float(std_mm),
        "deviation_std_deg": float(np.rad2deg(std_rad)),
    }


def _checked_pixel_size(pixel_size_mm: float | None) -> float:
    if pixel_size_mm is None or not np.isfinite(pixel_size_mm) or pixel_size_mm <= 0:
        raise VisionInputError(
            f"pixel_size_mm must be a positive number of mm, got {pixel_size_mm}"
        )
    return float(pixel_size_mm)


def _check_length(needle_length_mm: float) -> None:
    if not np.isfinite(needle_length_mm) or needle_length_mm <= 0:
        raise VisionInputError(
            f"needle_length_mm must be a positive number of mm, got {needle_length_mm}"
        )


def plane_map_for(
    pixel_size_mm: float | None = None,
    camera: Camera | CameraModel | None = None,
    hub_diameter_mm: float | None = None,
) -> PlaneMap:
    """The map from ideal pixels to plane mm for these settings.

    A :class:`CameraModel` with a plane pose measures through the plane (unless
    ``pixel_size_mm`` is given, which then overrides its scale, the lens still undistorting).
    Otherwise the pixel size (given, or the camera's own) scales undistorted pixels.
    ``hub_diameter_mm`` (the hub's front face) turns on the thick-part model
    (:mod:`rcmcal.vision.thick_parts`), which needs a camera model.
    """
    if isinstance(camera, CameraModel) and camera.has_plane and pixel_size_mm is None:
        return PlaneMetric(camera, hub_diameter_mm)
    if hub_diameter_mm is not None:
        raise VisionInputError(
            "hub_diameter_mm (the thick-part model) needs a camera model with a plane pose"
        )
    if pixel_size_mm is None and camera is not None:
        own = camera.pixel_size_mm if isinstance(camera, CameraModel) else None
        if isinstance(camera, Camera) and camera.pixel_size_m is not None:
            own = camera.pixel_size_m * 1e3
        if own is None:
            source = getattr(camera, "source", "the camera")
            raise VisionInputError(
                f"{source} has no plane pose and no pixel size: give pixel_size_mm, or "
                "calibrate with `rcmcal camera-calibrate` (board in the needle's plane first)"
            )
        pixel_size_mm = own
    if pixel_size_mm is None:
        raise VisionInputError("give pixel_size_mm or a camera model")
    return PixelScale(_checked_pixel_size(pixel_size_mm), camera)


def _check_size(shape: tuple[int, ...], first: tuple[int, ...], name: str, first_name: str) -> None:
    if shape[:2] != first[:2]:
        raise VisionInputError(
            f"images of different sizes: {name} is {shape[1]}x{shape[0]}, "
            f"{first_name} is {first[1]}x{first[0]} (one maneuver, one camera)"
        )


def _check_camera_size(camera: Any, shape: tuple[int, ...], name: str) -> None:
    if camera is not None and (camera.width, camera.height) != (shape[1], shape[0]):
        raise VisionInputError(
            f"{name} is {shape[1]}x{shape[0]} but the camera file is for "
            f"{camera.width}x{camera.height} images"
        )


class FrameEvaluator:
    """One maneuver's evaluation, fed a frame at a time as the frames arrive.

    :meth:`add` checks, segments and observes each frame at once and keeps only its
    observation, never its pixels; :meth:`result` measures the RCM once the maneuver is over.
    The result is the one of :func:`evaluate_frames` on the same frames, to the last bit.

    Args:
        pixel_size_mm: millimetres per pixel at the needle's plane (the fallback scale).
        needle_length_mm: shoulder-to-tip needle length.
        segmenter: a segmenter object, a registered name, or ``None`` for the default.
        camera: a :class:`CameraModel` (with a plane pose: measured through it) or a
            :class:`~rcmcal.vision.camera.Camera` (its distortion removed, its pixel size).
        workers: lanes (threads) measuring the frames, frame ``i`` in lane ``i mod workers``,
            each following the needle through its own frames (default: one per available core for a
            ``thread_safe`` segmenter, else 1); the same result, in the same order, as 1.
        include_observations: add the per-frame shoulder points and needle directions (plane
            mm, the estimator's input) under ``observations``.
        needle_diameter_mm: the gauge's outer diameter, for the depth check.
        hub_diameter_mm: the hub's front-face diameter: with a camera model, the shoulder is
            found under the pinhole from the face's silhouette (thick-part model).
        follow: the live path (the default): segment each frame only in a window around the
            previous frame's needle (:class:`rcmcal.vision.live.NeedleFollower`, in order, one
            thread), falling back to the full frame when the needle is lost. With a segmenter
            that can segment a window (the builtin ``opencv``) the result is the full-frame
            one to the last bit, at about half the CPU time; other segmenters measure every
            frame on its own. ``False``: every frame on its own, in parallel threads.

    Raises:
        VisionInputError: bad settings (here), a frame that is not an image or whose size
            differs from the first frame's or the camera file's (:meth:`add`), no frames.
    """

    def __init__(
        self,
        pixel_size_mm: float | None = None,
        needle_length_mm: float = 35.0,
        segmenter: Segmenter | str | None = None,
        camera: Camera | CameraModel | None = None,
        workers: int | None = None,
        bootstrap_samples: int = BOOTSTRAP_SAMPLES,
        include_observations: bool = False,
        needle_diameter_mm: float = NEEDLE_DIAMETER_MM,
        hub_diameter_mm: float | None = None,
        follow: bool = True,
        *,
        pixel_size_rel_std: float | None = None,
    ) -> None:
        self.plane_map = plane_map_for(pixel_size_mm, camera, hub_diameter_mm)
        _check_length(needle_length_mm)
        seg = segmenter
        self.count = 0  #: frames added
        self._camera = camera
        self._first: tuple[int, ...] | None = None
        self._need = image_need(seg)
        self._observer = FollowerLanes(
            seg, self.plane_map.lens, follow, resolve_workers(workers, seg)
        )
        self._observed: list[FrameObservation | None] | None = None
        self._estimate = {
            "needle_length_mm": needle_length_mm,
            "bootstrap_samples": bootstrap_samples,
            "include_observations": include_observations,
            "needle_diameter_mm": needle_diameter_mm,
        }
        self._pixel_size_rel_std = pixel_size_rel_std

    def add(self, image: np.ndarray) -> None:
        """Check and observe the next frame, (H, W) grey or (H, W, 3) BGR."""
        arr, i = np.asarray(image), self.count
        if arr.ndim not in (2, 3) or arr.size == 0:
            raise VisionInputError(f"frame {i} is not an image (shape {arr.shape})")
        if np.issubdtype(arr.dtype, np.floating) and not np.all(np.isfinite(arr)):
            raise VisionInputError(f"frame {i} holds NaN or infinite samples")
        if self._first is None:
            self._first = arr.shape
            _check_camera_size(self._camera, arr.shape, "frame 0")
        _check_size(arr.shape, self._first, f"frame {i}", "frame 0")
        self.count += 1
        self._observer.add(as_needed(arr, self._need))

    def observations(self) -> list[FrameObservation | None]:
        """Every added frame's observation (ideal pixels), in order, once all were added."""
        if not self.count:
            raise VisionInputError("no frames to evaluate")
        if self._observed is None:
            self._observed = list(self._observer.finish())
        return self._observed

    def result(self, offset: NeedleOffset | None = None) -> dict[str, Any]:
        """The ``rcmcal evaluate`` result of the frames added (docs/vision.md, "evaluate");
        with ``offset`` (the needle's depth off the board, measured through another camera)
        on the plane at that depth, and the offset under ``depth_correction``."""
        observations = self.observations()
        plane_map = self.plane_map if offset is None else self.plane_map.at_depth(offset.depth_mm)
        sigmas = (self._pixel_size_rel_std, None if offset is None else offset.std_mm)
        kwargs = {**self._estimate, "plane_map": plane_map, "scale_sigmas": sigmas}
        result = evaluate_observations(observations, **kwargs)
        if offset is not None:
            result["depth_correction"] = offset.as_dict()
        return result

    def close(self) -> None:
        """Release the lanes' threads (after an error; :meth:`result` does it too)."""
        self._observer.close()


def evaluate_frames(
    frames: Iterable[np.ndarray],
    pixel_size_mm: float | None = None,
    needle_length_mm: float = 35.0,
    *,
    segmenter: Segmenter,
    camera: Camera | CameraModel | None = None,
    workers: int | None = None,
    bootstrap_samples: int = BOOTSTRAP_SAMPLES,
    include_observations: bool = False,
    camera_model: CameraModel | None = None,
    needle_diameter_mm: float = NEEDLE_DIAMETER_MM,
    hub_diameter_mm: float | None = None,
    follow: bool = True,
) -> dict[str, Any]:
    """Evaluate one maneuver from frames in memory or arriving (an iterator is consumed a frame
    at a time: only each frame's observation is kept).

    ``frames``: the maneuver's frames in order, (H, W) grey or (H, W, 3) BGR arrays;
    ``camera_model`` is the same as ``camera`` (the name the calibration loop uses); the other
    arguments are :class:`FrameEvaluator`'s.

    Returns:
        The ``rcmcal evaluate`` result (docs/vision.md, "evaluate"), plus diagnostics.
    """
    evaluator = FrameEvaluator(
        pixel_size_mm,
        needle_length_mm,
        segmenter,
        camera_model if camera_model is not None else camera,
        workers,
        bootstrap_samples,
        include_observations,
        needle_diameter_mm,
        hub_diameter_mm,
        follow,
    )
    try:
        for frame in frames:
            evaluator.add(frame)
        return evaluator.result()
    finally:
        evaluator.close()


def evaluate_folder(
    folder: str | os.PathLike,
    pixel_size_mm: float | None = None,
    needle_length_mm: float = 35.0,
    *,
    segmenter: Segmenter,
    camera: Camera | CameraModel | None = None,
    workers: int | None = None,
    bootstrap_samples: int = BOOTSTRAP_SAMPLES,
    needle_diameter_mm: float = NEEDLE_DIAMETER_MM,
    hub_diameter_mm: float | None = None,
    follow: bool = True,
    on_frame: FrameCallback | None = None,
    pixel_size_rel_std: float | None = None,
) -> dict[str, Any]:
    """Evaluate a recorded maneuver: every image file of ``folder`` in file-name order;
    ``progress(done, total)`` is called as each file has been measured.

    Each frame is decoded as the segmenter needs it (luma only for a grey one) and never all
    held in memory. ``workers`` processes (default: one per available core for a
    ``thread_safe`` segmenter) each decode and measure contiguous runs of frames
    (:func:`rcmcal.vision.parallel.observe_files`): the same result, in the same order, as one
    worker. ``follow`` (the default): within a run the needle's window is followed
    (:class:`~rcmcal.vision.live.NeedleFollower`, the full-frame result to the last bit, see
    :class:`FrameEvaluator`); ``False``: each frame is measured on its own. ``on_frame(done,
    total)`` is called once per frame, in order. Unreadable files are rejected (counted, named
    in a warning); mixed image sizes are an error.
    """
    paths = list_frames(folder)
    plane_map = plane_map_for(pixel_size_mm, camera, hub_diameter_mm)
    _check_length(needle_length_mm)
    size = None if camera is None else (camera.width, camera.height)
    results = observe_files(
        paths,
        segmenter,
        plane_map.lens,
        size,
        resolve_workers(workers, segmenter),
        follow,
        on_frame,
    )
    observations, warnings, extra = _check_files(folder, paths, results, camera)
    return evaluate_observations(
        observations,
        needle_length_mm=needle_length_mm,
        frames_total=len(paths),
        extra_rejections=extra,
        warnings=warnings,
        bootstrap_samples=bootstrap_samples,
        plane_map=plane_map,
        needle_diameter_mm=needle_diameter_mm,
        scale_sigmas=(pixel_size_rel_std, None),
    )


def _check_files(
    folder: str | os.PathLike, paths: list[Path], results: list[FileResult], camera: Any
) -> tuple[list[FrameObservation | None], list[str], Counter]:
    """The readable files' observations, the warnings and the extra rejections; raises for
    no readable file, mixed sizes, or a size the camera file is not for."""
    unreadable = [p.name for p, (shape, _) in zip(paths, results) if shape is None]
    readable = [(p, shape, obs) for p, (shape, obs) in zip(paths, results) if shape is not None]
    if not readable:
        raise VisionInputError(
            f"none of the {len(paths)} image files in {folder} could be decoded "
            f"(first: {paths[0].name})"
        )
    p0, shape0, _ = readable[0]
    for p, shape, _ in readable[1:]:
        _check_size(shape, shape0, p.name, p0.name)
    _check_camera_size(camera, shape0, p0.name)
    warnings: list[str] = []
    extra: Counter = Counter()
    if unreadable:
        extra[REASON_UNREADABLE] = len(unreadable)
        names = ", ".join(unreadable[:3]) + (" ..." if len(unreadable) > 3 else "")
        warnings.append(f"{len(unreadable)} file(s) could not be decoded: {names}")
    return [obs for _, _, obs in readable], warnings, extra
