"""RCM from camera frames: frames -> per-frame observations -> the shared RCM estimator.

Image coordinates (u right, v down) are turned into right-handed plane coordinates in
millimetres as ``(u, -v) * pixel_size_mm`` before they reach :func:`rcmcal.estimate.estimate_rcm`
(which the analyzer also uses, on exact geometry). Uncertainty: bootstrap over frames.

Two entry points: :func:`evaluate_frames` (in-memory frames, for the calibration loop) and
:func:`evaluate_folder` (a recorded maneuver on disk, ``rcmcal evaluate``).
"""

from __future__ import annotations

import logging
import os
import re
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from rcmcal.errors import RcmcalError
from rcmcal.estimate import EstimationError, bootstrap_std, estimate_rcm
from rcmcal.vision.camera import Camera, image_to_plane_mm, plane_mm_to_image
from rcmcal.vision.observe import FrameObservation, observe_frame
from rcmcal.vision.segment import SegmentationError, Segmenter, get_segmenter

log = logging.getLogger(__name__)

#: File extensions read as frames (case-insensitive); everything else in the folder is ignored.
IMAGE_EXTENSIONS = (
    ".png",
    ".jpg",
    ".jpeg",
    ".jpe",
    ".tif",
    ".tiff",
    ".bmp",
    ".dib",
    ".webp",
    ".pgm",
    ".ppm",
    ".pbm",
    ".pnm",
    ".jp2",
)
REASON_UNREADABLE = "unreadable or corrupt image"
#: Bootstrap resamples for the uncertainty.
BOOTSTRAP_SAMPLES = 200
#: Needle width (px) below which the result carries a precision warning.
NARROW_NEEDLE_PX = 8.0
#: Relative mismatch between measured and given needle length that triggers a warning.
LENGTH_WARNING_FRACTION = 0.05


class VisionInputError(RcmcalError):
    """Frames or settings that cannot be evaluated (empty folder, mixed sizes, ...)."""


def _natural_key(path: Path) -> list:
    return [int(tok) if tok.isdigit() else tok.lower() for tok in re.split(r"(\d+)", path.name)]


def list_frames(folder: str | os.PathLike) -> list[Path]:
    """Image files of ``folder`` in file-name order (numbers compared as numbers)."""
    root = Path(folder)
    if not root.exists():
        raise VisionInputError(f"frames folder {root} does not exist")
    if not root.is_dir():
        raise VisionInputError(f"{root} is not a folder (give the folder holding the frames)")
    files = [p for p in root.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_EXTENSIONS]
    if not files:
        raise VisionInputError(
            f"no image files in {root} (looked for {', '.join(IMAGE_EXTENSIONS[:6])}, ...)"
        )
    return sorted(files, key=_natural_key)


def read_frame(path: str | os.PathLike) -> np.ndarray | None:
    """Decode an image file (8/16-bit, grey/colour kept as stored); ``None`` when unreadable."""
    import cv2

    try:
        data = np.fromfile(str(path), dtype=np.uint8)
    except OSError:
        return None
    if data.size == 0:
        return None
    try:
        image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
    except cv2.error:
        return None
    if image is None or image.ndim not in (2, 3) or image.size == 0:
        return None
    if image.ndim == 3 and image.shape[2] == 4:
        image = image[:, :, :3]
    elif image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    return image


def observe_image(
    image: np.ndarray, segmenter: Segmenter, camera: Camera | None = None
) -> FrameObservation:
    """Segment and observe one frame; bad frames come back rejected, never raise."""
    try:
        seg = segmenter.segment(image)
    except SegmentationError as exc:
        return FrameObservation(ok=False, reason=str(exc))
    return observe_frame(image, seg, camera)


def _summarise_rejections(rejected: Counter, total: int) -> str:
    parts = ", ".join(f"{reason}: {n}" for reason, n in rejected.most_common())
    return f"{sum(rejected.values())} of {total} frames rejected ({parts})"


def evaluate_observations(
    observations: Sequence[FrameObservation],
    pixel_size_mm: float,
    needle_length_mm: float,
    frames_total: int | None = None,
    extra_rejections: Counter | None = None,
    warnings: list[str] | None = None,
    bootstrap_samples: int = BOOTSTRAP_SAMPLES,
    include_observations: bool = False,
) -> dict[str, Any]:
    """RCM result (``rcmcal evaluate``'s JSON) from per-frame observations."""
    _check_settings(pixel_size_mm, needle_length_mm)
    warnings = list(warnings or [])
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
    if rejected:
        warnings.append(_summarise_rejections(rejected, total))
    if not used:
        raise VisionInputError(
            "no usable frames: " + (_summarise_rejections(rejected, total) if rejected else "none")
        )
    shoulders = image_to_plane_mm(np.array([o.shoulder_px for o in used]), pixel_size_mm)
    dirs_px = np.array([o.direction_px for o in used])
    directions = np.stack([dirs_px[:, 0], -dirs_px[:, 1]], axis=1)
    try:
        est = estimate_rcm(shoulders, directions, needle_length_mm)
    except EstimationError as exc:
        detail = f"; {_summarise_rejections(rejected, total)}" if rejected else ""
        raise EstimationError(f"{exc}{detail}") from None
    std_mm, std_rad = bootstrap_std(shoulders, directions, needle_length_mm, bootstrap_samples)
    tips = [o.tip_px for o in used if o.tip_px is not None]
    if tips:
        lengths = np.linalg.norm(
            np.array(tips) - np.array([o.shoulder_px for o in used if o.tip_px is not None]),
            axis=1,
        )
        measured = float(np.median(lengths)) * pixel_size_mm
        if abs(measured - needle_length_mm) > LENGTH_WARNING_FRACTION * needle_length_mm:
            warnings.append(
                f"the needle measures {measured:.2f} mm from shoulder to tip in the frames, "
                f"not {needle_length_mm:g} mm: check --needle-length-mm and the pixel size"
            )
    else:
        measured = float("nan")
    width = float(np.median([o.width_px for o in used]))
    if width < NARROW_NEEDLE_PX:
        warnings.append(
            f"the needle is only {width:.1f} px wide in the frames: expect errors of a few "
            "hundredths of a mm; a finer pixel size measures better"
        )
    if est.rcm_to_tip <= 0 or est.rcm_to_tip >= 2 * needle_length_mm:
        warnings.append(
            f"the RCM lies {est.rcm_to_tip:.2f} mm from the tip, outside the needle: "
            "is this a pivot maneuver?"
        )
    rcm_px = plane_mm_to_image(est.rcm_point[None, :], pixel_size_mm)[0]
    result = {
        "frames": int(total),
        "frames_used": len(used),
        "rcm_to_tip_mm": float(est.rcm_to_tip),
        "deviation_deg": float(np.rad2deg(est.deviation_rad)),
        "rcm_px": [float(rcm_px[0]), float(rcm_px[1])],
        "rcm_to_tip_std_mm": float(std_mm),
        "deviation_std_deg": float(np.rad2deg(std_rad)),
        "warnings": warnings,
        "frames_rejected": dict(rejected),
        "shoulder_to_rcm_mm": float(est.shoulder_to_rcm),
        "angle_spread_deg": float(np.rad2deg(est.angle_spread_rad)),
        "line_residual_rms_mm": float(est.line_residual_rms),
        "needle_length_measured_mm": measured,
        "pixel_size_mm": float(pixel_size_mm),
    }
    if include_observations:  # the estimator's input, for figures (plane mm, right-handed)
        result["observations"] = {
            "shoulders_mm": shoulders.tolist(),
            "directions": directions.tolist(),
        }
    return result


def _check_settings(pixel_size_mm: float | None, needle_length_mm: float) -> None:
    if pixel_size_mm is None or not np.isfinite(pixel_size_mm) or pixel_size_mm <= 0:
        raise VisionInputError(f"the pixel size must be a positive number, got {pixel_size_mm}")
    if not np.isfinite(needle_length_mm) or needle_length_mm <= 0:
        raise VisionInputError(
            f"the needle length must be a positive number of mm, got {needle_length_mm}"
        )


def _resolve(
    pixel_size_mm: float | None, camera: Camera | None, segmenter: Segmenter | str | None
) -> tuple[float, Segmenter]:
    if camera is not None and pixel_size_mm is None:
        if camera.pixel_size_m is None:
            raise VisionInputError(
                "the camera file has no pixel_size_mm: give --pixel-size-mm, or calibrate with "
                "`rcmcal camera-calibrate` (board in the needle's plane in the first image)"
            )
        pixel_size_mm = camera.pixel_size_m * 1e3
    if pixel_size_mm is None:
        raise VisionInputError("give the pixel size (--pixel-size-mm) or a camera (--camera)")
    seg = segmenter if (segmenter is not None and not isinstance(segmenter, str)) else None
    if seg is None:
        seg = get_segmenter(segmenter if isinstance(segmenter, str) else None)
    return float(pixel_size_mm), seg


def _workers(segmenter: Segmenter, workers: int | None) -> int:
    if workers is not None:
        return max(1, int(workers))
    if not getattr(segmenter, "thread_safe", False):
        return 1
    return max(1, min(os.cpu_count() or 1, 8))


def _check_size(shape: tuple[int, ...], first: tuple[int, ...], name: str, first_name: str) -> None:
    if shape[:2] != first[:2]:
        raise VisionInputError(
            f"images of different sizes: {name} is {shape[1]}x{shape[0]}, "
            f"{first_name} is {first[1]}x{first[0]} (one maneuver, one camera)"
        )


def _check_camera_size(camera: Camera | None, shape: tuple[int, ...], name: str) -> None:
    if camera is not None and (camera.width, camera.height) != (shape[1], shape[0]):
        raise VisionInputError(
            f"{name} is {shape[1]}x{shape[0]} but the camera file is for "
            f"{camera.width}x{camera.height} images"
        )


def evaluate_frames(
    frames: Iterable[np.ndarray],
    pixel_size_mm: float | None = None,
    needle_length_mm: float = 35.0,
    segmenter: Segmenter | str | None = None,
    camera: Camera | None = None,
    workers: int | None = None,
    bootstrap_samples: int = BOOTSTRAP_SAMPLES,
    include_observations: bool = False,
) -> dict[str, Any]:
    """Evaluate one maneuver from in-memory frames (the calibration loop's entry point).

    Args:
        frames: the maneuver's frames in order, (H, W) grey or (H, W, 3) BGR arrays.
        pixel_size_mm: millimetres per pixel at the needle's plane (or from ``camera``).
        needle_length_mm: shoulder-to-tip needle length.
        segmenter: a segmenter object, a registered name, or ``None`` for OpenCV.
        camera: optional camera: its distortion is removed from the measurements.
        include_observations: add the per-frame shoulder points and needle directions (plane
            mm, the estimator's input) under ``observations``.

    Returns:
        The ``rcmcal evaluate`` result (see SPEC.md), plus diagnostics.
    """
    frames = list(frames)
    if not frames:
        raise VisionInputError("no frames to evaluate")
    pixel_size_mm, seg = _resolve(pixel_size_mm, camera, segmenter)
    _check_settings(pixel_size_mm, needle_length_mm)
    first = np.asarray(frames[0]).shape
    for i, f in enumerate(frames):
        arr = np.asarray(f)
        if arr.ndim not in (2, 3) or arr.size == 0:
            raise VisionInputError(f"frame {i} is not an image (shape {arr.shape})")
        _check_size(arr.shape, first, f"frame {i}", "frame 0")
    _check_camera_size(camera, first, "frame 0")
    observations = _map(lambda f: observe_image(np.asarray(f), seg, camera), frames, seg, workers)
    return evaluate_observations(
        observations,
        pixel_size_mm,
        needle_length_mm,
        bootstrap_samples=bootstrap_samples,
        include_observations=include_observations,
    )


def _map(fn: Callable, items: list, seg: Segmenter, workers: int | None) -> list:
    n = _workers(seg, workers)
    if n <= 1 or len(items) <= 1:
        return [fn(item) for item in items]
    with ThreadPoolExecutor(max_workers=n) as pool:
        return list(pool.map(fn, items))


def evaluate_folder(
    folder: str | os.PathLike,
    pixel_size_mm: float | None = None,
    needle_length_mm: float = 35.0,
    segmenter: Segmenter | str | None = None,
    camera: Camera | None = None,
    workers: int | None = None,
    bootstrap_samples: int = BOOTSTRAP_SAMPLES,
) -> dict[str, Any]:
    """Evaluate a recorded maneuver: every image file of ``folder`` in file-name order.

    Frames are decoded and measured in parallel threads and never all held in memory.
    Unreadable files are rejected (counted, named in a warning); mixed image sizes are an error.
    """
    paths = list_frames(folder)
    pixel_size_mm, seg = _resolve(pixel_size_mm, camera, segmenter)
    _check_settings(pixel_size_mm, needle_length_mm)

    def work(path: Path) -> tuple[tuple[int, ...] | None, FrameObservation | None]:
        image = read_frame(path)
        if image is None:
            return None, None
        if camera is not None and (camera.width, camera.height) != (
            image.shape[1],
            image.shape[0],
        ):
            return image.shape, None  # reported below, in order
        return image.shape, observe_image(image, seg, camera)

    results = _map(work, paths, seg, workers)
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
    observations = [obs for _, _, obs in readable]
    result = evaluate_observations(
        observations,
        pixel_size_mm,
        needle_length_mm,
        frames_total=len(paths),
        extra_rejections=extra,
        warnings=warnings,
        bootstrap_samples=bootstrap_samples,
    )
    return result
