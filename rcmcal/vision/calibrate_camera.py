"""Camera calibration from checkerboard images (Zhang's method through OpenCV).

The paper's board: 9 x 7 inner corners (OpenCV's pattern convention: corners, not squares) of
1 mm squares. The resulting camera model's plane pose is the board pose of the *plane image*
(``plane_image``; default the first image given, and the result says which), and its pixel size
is the one at that board: put the board in the needle's plane for that image (a board 1 mm off
the needle's plane at 150 mm gives a 0.67 % scale error; see docs/vision.md and
:mod:`rcmcal.vision.camera_model`).

The lens model is chosen by held-out evidence or forced (:mod:`rcmcal.vision.lens`); the views
are fitted in a canonical order, so the model and K do not depend on the order of the images.
A calibration whose focal length is known to worse than :data:`WEAK_FOCAL_SIGMA` (one sigma,
relative) is ``quality: weak``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rcmcal.errors import RcmcalError
from rcmcal.geometry.plane import Plane
from rcmcal.vision.boards import BoardSpec, BoardView, detect
from rcmcal.vision.calibration_quality import (
    intrinsics_std,
    outlier_views,
    tilt_spread_deg,
    weak_warnings,
)
from rcmcal.vision.camera import Camera, CameraModelError
from rcmcal.vision.camera_model import CameraModel
from rcmcal.vision.lens import (
    MODEL_NAMES,
    LensChoice,
    candidates_for_file,
    canonical_order,
    choose_lens_model,
    with_model_spread,
)

#: Fewest usable board views Zhang's method gets a full intrinsic matrix from.
MIN_VIEWS = 3
#: The views' board normals must spread by at least this much (degrees).
MIN_TILT_SPREAD_DEG = 3.0
#: A fitted focal length above this many image diagonals is parallel views' runaway fit.
RUNAWAY_FOCAL_DIAGONALS = 10.0
#: A calibration whose focal length's sigma exceeds this fraction of it is ``quality: weak``.
WEAK_FOCAL_SIGMA = 0.01


class CalibrationError(RcmcalError):
    """The images cannot calibrate a camera (no board found, too few views, ...)."""


@dataclass(frozen=True)
class CameraCalibration:
    """Result of :func:`calibrate_camera`."""

    camera: Camera
    rms_px: float
    images_used: int
    images_total: int
    pixel_size_mm: float
    rejected: list[str] = field(default_factory=list)
    per_view_rms_px: list[float] = field(default_factory=list)
    model: CameraModel | None = None
    distortion_model: str = ""
    holdout_rms_px: float = float("nan")
    intrinsics_std: dict[str, float] = field(default_factory=dict)
    views: list[str] = field(default_factory=list)
    flagged_views: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    board: str = ""
    lens: LensChoice | None = None
    intrinsics_std_fit: dict[str, float] = field(default_factory=dict)
    plane_image: str = ""
    plane_image_chosen_by: str = ""
    quality: str = "good"

    def to_json(self) -> dict:
        lens = self.lens
        return {
            "images_used": self.images_used,
            "images_total": self.images_total,
            "rms_px": self.rms_px,
            "camera_matrix": self.camera.K.tolist(),
            "dist_coeffs": self.camera.dist.tolist(),
            "pixel_size_mm": self.pixel_size_mm,
            "image_width": self.camera.width,
            "image_height": self.camera.height,
            "rejected": list(self.rejected),
            "intrinsics_std": dict(self.intrinsics_std),
            "per_view_rms_px": dict(zip(self.views, self.per_view_rms_px)),
            "flagged_views": list(self.flagged_views),
            "warnings": list(self.warnings),
            "board": self.board,
            "distortion_model": self.distortion_model,
            "lens_model": self.distortion_model,
            "lens_model_chosen_by": None if lens is None else lens.how,
            "model_candidates": []
            if lens is None
            else [c.to_json() for c in lens.candidates.values()],
            "plausible_models": [] if lens is None else list(lens.plausible),
            "intrinsics_std_fit": dict(self.intrinsics_std_fit),
            "quality": self.quality,
            "plane_image": self.plane_image,
            "plane_image_chosen_by": self.plane_image_chosen_by,
            "holdout_rms_px": self.holdout_rms_px,
            "plane_rvec": None if self.model is None else self.model.plane_rvec.tolist(),
            "plane_tvec_mm": None if self.model is None else (self.model.plane_tvec * 1e3).tolist(),
        }


#: Most inner corners per side a board pattern may have.
MAX_PATTERN_SIDE = 200


def parse_pattern(text: str) -> tuple[int, int]:
    """``"9x7"`` -> (9, 7) inner corners (columns, rows), each side 2 .. MAX_PATTERN_SIDE."""
    try:
        cols, rows = (int(v) for v in str(text).lower().replace("*", "x").split("x"))
    except ValueError:
        raise CalibrationError(
            f"pattern must look like 9x7 (inner corners per row x per column), got {text!r}"
        ) from None
    if cols < 2 or rows < 2:
        raise CalibrationError(f"a pattern needs at least 2x2 inner corners, got {text!r}")
    if cols > MAX_PATTERN_SIDE or rows > MAX_PATTERN_SIDE:
        raise CalibrationError(
            f"pattern {text!r} is too large (at most {MAX_PATTERN_SIDE} inner corners a side)"
        )
    return cols, rows


def _to_gray(image: np.ndarray) -> np.ndarray:
    import cv2

    if image.ndim == 3 and image.shape[2] >= 3:
        return cv2.cvtColor(np.ascontiguousarray(image[:, :, :3]), cv2.COLOR_BGR2GRAY)
    if image.ndim == 3:
        return image[:, :, 0]
    return image


def pixel_size_at_board(
    K: np.ndarray, rvec: np.ndarray, tvec: np.ndarray, pattern: tuple[int, int], square_m: float
) -> float:
    """Metres per pixel at the centre of a chessboard's corner grid (ideal pinhole)."""
    center = ((pattern[0] - 1) * square_m / 2, (pattern[1] - 1) * square_m / 2)
    return _pixel_size_at(K, rvec, tvec, center)


def _pixel_size_at(
    K: np.ndarray, rvec: np.ndarray, tvec: np.ndarray, center_m: tuple[float, float]
) -> float:
    """Metres per pixel at a point (board coordinates, m) of the board (ideal pinhole)."""
    import cv2

    R = cv2.Rodrigues(np.asarray(rvec, float).reshape(3))[0]
    cam = Camera(width=1, height=1, K=K)
    plane = Plane(np.asarray(tvec, float).reshape(3), R[:, 0], R[:, 1])
    return cam.pixel_size_at(plane, center_m)


def _labels(images: Sequence, names: Sequence[str] | None) -> list[str]:
    if names is not None:
        return list(names)
    return [
        str(im) if isinstance(im, (str, os.PathLike)) else f"image {i}"
        for i, im in enumerate(images)
    ]


def _load_view(item: np.ndarray | str | os.PathLike, label: str, plane: bool) -> np.ndarray | None:
    """The image of one view (None: unreadable, skipped); the plane image must be readable."""
    from rcmcal.vision.frames import read_frame

    if not isinstance(item, (str, os.PathLike)):
        return np.asarray(item)
    image = read_frame(item)
    if image is None:
        if not Path(item).exists():
            raise CalibrationError(f"{item}: no such file")
        if plane:
            raise CalibrationError(f"{label} cannot be decoded (it sets the plane pose)")
    return image


def _plane_index(images: Sequence, labels: list[str], plane_image: str | None) -> int:
    """Which image sets the plane pose: ``plane_image`` (a label or a path to one of the
    images), else the first."""
    if plane_image is None:
        return 0
    for i, (item, label) in enumerate(zip(images, labels)):
        if label == str(plane_image):
            return i
        if isinstance(item, (str, os.PathLike)) and Path(plane_image).exists():
            try:
                if Path(item).exists() and os.path.samefile(item, plane_image):
                    return i
            except OSError:
                continue
    raise CalibrationError(f"--plane-image {plane_image} is not one of the images given")


def _board_views(
    images: Sequence, board: BoardSpec, labels: list[str], plane: int, subpix_half: int | None
) -> tuple[list[BoardView], list[int], list[str], tuple[int, int]]:
    """The board of every view that shows one: (views, used indices, rejected with the
    reason, image size)."""
    views, used, rejected = [], [], []
    size = None
    for i, item in enumerate(images):
        image = _load_view(item, labels[i], i == plane)
        if image is None:
            rejected.append(f"{labels[i]}: unreadable image")
            continue
        h, w = image.shape[:2]
        if size is None:
            size = (w, h)
        elif size != (w, h):
            raise CalibrationError(
                f"images of different sizes: {labels[i]} is {w}x{h}, the first is "
                f"{size[0]}x{size[1]}"
            )
        found = detect(board, _to_gray8(image), subpix_half)
        if isinstance(found, str):
            if i == plane:
                raise CalibrationError(
                    f"{labels[i]}, the plane image (its board sets the plane pose): {found}; "
                    "check the board (--board, inner corners for a chessboard) and the image"
                )
            rejected.append(f"{labels[i]}: {found}")
            continue
        views.append(found)
        used.append(i)
    assert size is not None
    return views, used, rejected, size


def _to_gray8(image: np.ndarray) -> np.ndarray:
    """A grey 8-bit image of a view (other depths stretched to 0..255)."""
    g = _to_gray(image)
    if g.dtype != np.uint8:
        g = g.astype(np.float64)
        g = (255 * (g - g.min()) / max(np.ptp(g), 1e-12)).astype(np.uint8)
    return np.ascontiguousarray(g)


@dataclass(frozen=True)
class LensOptions:
    """How the lens is fitted: ``model`` (a name of :data:`rcmcal.vision.lens.MODEL_NAMES`, or
    None: chosen by held-out evidence), ``fix_aspect_ratio`` (fx = fy, OpenCV's
    ``CALIB_FIX_ASPECT_RATIO``) and ``subpix_half`` (the corner refinement half-window, px;
    None: sized from the corner spacing)."""

    model: str | None = None
    fix_aspect_ratio: bool = False
    subpix_half: int | None = None

    def __post_init__(self) -> None:
        if self.model is not None and self.model not in MODEL_NAMES:
            raise CalibrationError(f"--model {self.model!r}: not one of {', '.join(MODEL_NAMES)}")
        if self.subpix_half is not None and not 1 <= self.subpix_half <= 64:
            raise CalibrationError(f"--subpix-window half-size {self.subpix_half}: 1 .. 64 px")


def calibrate_camera(
    images: Sequence[np.ndarray | str | os.PathLike],
    pattern: tuple[int, int] = (9, 7),
    square_mm: float = 1.0,
    names: Sequence[str] | None = None,
    board: BoardSpec | None = None,
    lens: LensOptions | None = None,
    plane_image: str | None = None,
) -> CameraCalibration:
    """Zhang calibration from board images (arrays or files); plane pose of the plane image.

    ``board``: the board (:func:`rcmcal.vision.boards.parse_board`); default a chessboard of
    ``pattern`` inner corners and ``square_mm`` squares. ``lens``: :class:`LensOptions`.
    ``plane_image``: the label (file name) of the image whose board sets the plane pose;
    default the first. Raises :class:`CalibrationError` when the plane image shows no board,
    when fewer than :data:`MIN_VIEWS` images do, when the views are all parallel, when no lens
    model (or not the forced one) is usable, or when the images differ in size.
    """
    if not images:
        raise CalibrationError("no images given")
    lens = lens or LensOptions()
    if board is None:
        if not (np.isfinite(square_mm) and square_mm > 0):
            raise CalibrationError(f"square_mm must be a positive number, got {square_mm}")
        board = BoardSpec("chessboard", pattern[0], pattern[1], float(square_mm))
    labels = _labels(images, names)
    plane = _plane_index(images, labels, plane_image)
    views, used, rejected, size = _board_views(images, board, labels, plane, lens.subpix_half)
    if len(used) < MIN_VIEWS:
        raise CalibrationError(
            f"only {len(used)} image(s) with a {board.label}; at least {MIN_VIEWS} views "
            "at different tilts are needed"
            + (f" ({rejected[0]}{', ...' if len(rejected) > 1 else ''})" if rejected else "")
        )
    order = canonical_order([v.image_points for v in views])
    views, used = [views[i] for i in order], [used[i] for i in order]
    object_points = [v.object_points.astype(np.float32) for v in views]
    image_points = [v.image_points.astype(np.float32).reshape(-1, 1, 2) for v in views]
    choice = _choose(object_points, image_points, size, lens)
    rms, K, dist, rvecs, tvecs, std, per_view = choice.chosen.fit
    per_view = [float(v) for v in np.asarray(per_view, float).ravel()]
    _check_tilts(rvecs, K, size)
    fit_sigmas = choice.chosen.sigmas
    sigmas = with_model_spread(fit_sigmas, choice)
    p = used.index(plane)
    pixel = _pixel_size_at(K, rvecs[p], tvecs[p], board.centre_m())
    model = _model(size, K, dist, rvecs[p], tvecs[p], float(rms), pixel, sigmas)
    view_labels = [labels[i] for i in used]
    warnings, flagged = _quality(sigmas, K, size, rvecs, image_points, per_view, view_labels)
    given = sorted(range(len(used)), key=used.__getitem__)  # report in the order given
    view_labels, per_view = [view_labels[i] for i in given], [per_view[i] for i in given]
    quality = _weakness(sigmas, K)
    if quality == "weak":
        warnings.append(
            f"weak calibration: the focal length is known to +- "
            f"{100 * max(sigmas['fx'], sigmas['fy']) / K[0, 0]:.1f} % (over "
            f"{100 * WEAK_FOCAL_SIGMA:g} %); its camera file is marked quality: weak"
        )
    return CameraCalibration(
        camera=model.to_camera(),
        rms_px=float(rms),
        images_used=len(used),
        images_total=len(images),
        pixel_size_mm=pixel * 1e3,
        rejected=rejected,
        per_view_rms_px=per_view,
        model=model,
        distortion_model=choice.name,
        holdout_rms_px=choice.holdout_rms_px,
        intrinsics_std=sigmas,
        views=view_labels,
        flagged_views=flagged,
        warnings=warnings,
        board=board.text(),
        lens=choice,
        intrinsics_std_fit=dict(fit_sigmas),
        plane_image=labels[plane],
        plane_image_chosen_by="--plane-image" if plane_image is not None else "the first image",
        quality=quality,
    )


def _choose(obj: list, img: list, size: tuple[int, int], lens: LensOptions) -> LensChoice:
    """The lens model (:func:`rcmcal.vision.lens.choose_lens_model`), every fit checked to be a
    usable camera."""
    import cv2

    def check(fit: tuple) -> str:
        try:
            CameraModel(width=int(size[0]), height=int(size[1]), K=fit[1],
                        dist=np.asarray(fit[2], float).ravel(), source="the calibration")  # fmt: skip
        except CameraModelError as exc:
            return str(exc).removeprefix("the calibration: ")
        return ""

    def sigmas_of(fit: tuple) -> dict[str, float]:
        return intrinsics_std(fit[5], np.asarray(fit[2]).size)

    extra = cv2.CALIB_FIX_ASPECT_RATIO if lens.fix_aspect_ratio else 0
    try:
        return choose_lens_model(
            obj, img, size, extra_flags=extra, forced=lens.model, check=check, sigmas_of=sigmas_of
        )
    except ValueError as exc:
        raise CalibrationError(f"the calibration gave no usable camera: {exc}") from None


def _weakness(sigmas: dict[str, float], K: np.ndarray) -> str:
    """``weak`` when a focal length's sigma exceeds :data:`WEAK_FOCAL_SIGMA` of it."""
    rel = max(sigmas["fx"] / K[0, 0], sigmas["fy"] / K[1, 1])
    return "weak" if rel > WEAK_FOCAL_SIGMA else "good"


def _quality(
    sigmas: dict[str, float],
    K: np.ndarray,
    size: tuple[int, int],
    rvecs: Sequence[np.ndarray],
    image_points: list[np.ndarray],
    per_view: list[float],
    view_labels: list[str],
) -> tuple[list[str], list[str]]:
    """The calibration's warnings (weak quantities, views far off) and the flagged views."""
    warnings = weak_warnings(sigmas, K, size, rvecs, image_points)
    flagged = [view_labels[i] for i in outlier_views(per_view)]
    if flagged:
        warnings.append(
            "view(s) far above the others' reprojection error (bad corners? remove them and "
            "calibrate again): " + ", ".join(flagged)
        )
    return warnings, flagged


def _check_tilts(rvecs: Sequence[np.ndarray], K: np.ndarray, size: tuple[int, int]) -> None:
    """Zhang's method needs boards at different orientations: refuse parallel views (normals
    within :data:`MIN_TILT_SPREAD_DEG` under the fit, or a fit run off to a focal length of
    :data:`RUNAWAY_FOCAL_DIAGONALS` image diagonals, the near-orthographic camera that parallel
    views allow, under which any normals look alike)."""
    spread_deg = tilt_spread_deg(rvecs)
    if max(K[0, 0], K[1, 1]) > RUNAWAY_FOCAL_DIAGONALS * float(np.hypot(*size)):
        raise CalibrationError(
            f"the board views are all parallel (the fit runs off to a focal length of "
            f"{K[0, 0]:.0f} px): tilt the board by at least 10 deg between views"
        )
    if spread_deg < MIN_TILT_SPREAD_DEG:
        raise CalibrationError(
            f"the board views are all parallel (within {spread_deg:.1f} deg): tilt the board "
            f"by at least {MIN_TILT_SPREAD_DEG:g} deg between views"
        )


def _model(
    size: tuple[int, int],
    K: np.ndarray,
    dist: np.ndarray,
    rvec: np.ndarray,
    tvec: np.ndarray,
    rms: float,
    pixel_m: float,
    sigmas: dict[str, float] | None = None,
) -> CameraModel:
    """The calibrated model: image ``size`` (px), the first view's board pose (``rvec``,
    ``tvec`` m), ``rms`` (px), ``pixel_m`` (m per pixel at the board) and the intrinsics'
    standard deviations."""
    try:
        return CameraModel(
            width=int(size[0]),
            height=int(size[1]),
            K=K,
            dist=np.asarray(dist, float).ravel(),
            plane_rvec=np.asarray(rvec, float).ravel(),
            plane_tvec=np.asarray(tvec, float).ravel(),
            rms_px=rms,
            pixel_size_mm=pixel_m * 1e3,
            intrinsics_std=sigmas,
            source="the calibration",
        )
    except CameraModelError as exc:
        raise CalibrationError(f"the calibration gave an unusable camera ({exc})") from None


def calibration_yaml_extra(cal: CameraCalibration, board: BoardSpec) -> dict:
    """Extra keys written beside the camera in the file (for people; ignored on load)."""
    return {
        "images_used": cal.images_used,
        "board": board.text(),
        "square_mm": float(board.square_mm),
        "pixel_size_mm": float(cal.pixel_size_mm),
        "plane_note": "plane pose = the board of the plane image (board -> camera, metres)",
        "plane_image": cal.plane_image,
        "lens_model": cal.distortion_model,
        "quality": cal.quality,
        "model_candidates": {} if cal.lens is None else candidates_for_file(cal.lens),
    }
