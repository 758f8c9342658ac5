"""Camera files: OpenCV FileStorage YAML, ROS camera_info YAML, rcmcal's earlier format.

Read (docs/vision.md, "Camera files"):

- **OpenCV FileStorage YAML** (``%YAML:1.0`` or ``%YAML 1.2``, ``!!opencv-matrix`` nodes):
  ``camera_matrix``, ``distortion_coefficients``, ``image_width``, ``image_height``, and
  rcmcal's keys ``plane_rvec``, ``plane_tvec`` (metres), ``rms_px``.
- **ROS camera_info YAML** (``camera_calibration`` output): the same names with ``{rows, cols,
  data}`` matrices, ``distortion_model`` ``plumb_bob`` or ``rational_polynomial``; the plane
  pose keys are read when present.
- **rcmcal's earlier format** (``format_version: 1``, ``dist_coeffs``, ``rotation``,
  ``translation_m``, ``pixel_size_mm``): read as before, measured through its pixel size.

Written: FileStorage YAML, which ``cv2.FileStorage`` reads back.

Every value is checked before use, and a bad one is one :class:`CameraError` naming the file,
the key and the value: types (a boolean is not a number), shapes, finiteness, ranges, and a
distortion that the image cannot have (its inverse must exist over the frame).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from rcmcal.vision.camera import CameraError

if TYPE_CHECKING:
    from rcmcal.vision.camera_model import CameraModel

#: Largest camera file read, bytes (a camera is a few hundred bytes).
MAX_CAMERA_FILE_BYTES = 1 << 20
#: Largest image side accepted, pixels.
MAX_IMAGE_SIDE_PX = 65536
#: Distortion is refused when undistorting and distorting again misses by more than this (px).
DISTORTION_ROUND_TRIP_PX = 0.5
#: ... or when it moves a pixel of the frame by more than this fraction of the image diagonal.
MAX_DISTORTION_SHIFT = 0.5
#: The plane must be seen at less than about 84 degrees from its normal.
MIN_VIEW_COSINE = 0.1
#: Undistortion may scale a frame corner's distance from the centre by at most this (or 1/it).
MAX_DISTORTION_SCALE = 4.0
_DIST_SIZES = (4, 5, 8, 12, 14)


class _Loader(yaml.SafeLoader):
    """SafeLoader that also knows OpenCV's ``!!opencv-matrix`` (as a plain mapping)."""


def _opencv_matrix(loader: yaml.SafeLoader, node: yaml.Node) -> dict:
    return loader.construct_mapping(node, deep=True)


_Loader.add_constructor("tag:yaml.org,2002:opencv-matrix", _opencv_matrix)
_Loader.add_constructor("!opencv-matrix", _opencv_matrix)


def _read_text(p: Path) -> str:
    try:
        size = p.stat().st_size
        if size > MAX_CAMERA_FILE_BYTES:
            raise CameraError(f"camera file {p} is {size} bytes: not a camera file")
        return p.read_bytes().decode("utf-8")
    except OSError as exc:
        raise CameraError(f"cannot read camera file {p}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise CameraError(f"camera file {p} is not text (binary data)") from None


def parse_camera_text(text: str, source: str) -> dict:
    """The mapping of a camera file's text (the FileStorage ``%YAML`` directive tolerated)."""
    lines = text.splitlines()
    if lines and lines[0].startswith("%YAML"):
        lines = lines[1:]
    if "\x00" in text:
        raise CameraError(f"camera file {source} is not text (binary data)")
    try:
        doc = yaml.load("\n".join(lines), Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise CameraError(f"camera file {source} is not valid YAML: {first}") from None
    except RecursionError:
        raise CameraError(f"camera file {source}: nested too deeply") from None
    if not isinstance(doc, dict):
        raise CameraError(f"camera file {source}: not a camera description (expected a mapping)")
    return doc


def load_camera_model(path: str | os.PathLike) -> CameraModel:
    """Read any supported camera file into a :class:`CameraModel`."""
    p = Path(path)
    return model_from_dict(parse_camera_text(_read_text(p), str(p)), str(p))


# ---- values ------------------------------------------------------------------------------------


def _fail(source: str, key: str, value: Any, why: str) -> CameraError:
    shown = repr(value)
    if len(shown) > 60:
        shown = shown[:57] + "..."
    return CameraError(f"camera file {source}: {key} = {shown}: {why}")


def _number(value: Any, source: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(source, key, value, "not a number")
    x = float(value)
    if not math.isfinite(x):
        raise _fail(source, key, value, "not a finite number")
    return x


def _integer(value: Any, source: str, key: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise _fail(source, key, value, "not an integer")
    if not low <= value <= high:
        raise _fail(source, key, value, f"must lie between {low} and {high}")
    return int(value)


def _matrix(doc: dict, key: str, source: str, sizes: tuple[int, ...]) -> np.ndarray:
    """A matrix node: ``{rows, cols, data}`` (OpenCV, ROS) or a (nested) list; flat float array."""
    value = doc[key]
    data = value
    if isinstance(value, dict):
        if "data" not in value:
            raise _fail(source, key, value, "a matrix needs rows, cols and data")
        data = value["data"]
        rows, cols = value.get("rows"), value.get("cols")
        if rows is not None or cols is not None:
            rows = _integer(rows, source, f"{key}.rows", 0, 64)
            cols = _integer(cols, source, f"{key}.cols", 0, 64)
            if not isinstance(data, list) or len(data) != rows * cols:
                raise _fail(source, f"{key}.data", data, f"needs {rows} x {cols} values")
    if isinstance(data, list) and data and all(isinstance(r, list) for r in data):
        if len(data) > 64 or any(len(r) > 64 for r in data):
            raise _fail(source, key, value, "too many values")
        data = [x for r in data for x in r]
    if not isinstance(data, list):
        raise _fail(source, key, value, "malformed matrix (expected a list of numbers)")
    if len(data) not in sizes:
        sizes_text = ", ".join(str(s) for s in sizes)
        raise _fail(source, key, value, f"needs {sizes_text} values, got {len(data)}")
    return np.array([_number(x, source, f"{key}[{i}]") for i, x in enumerate(data)], float)


def _optional_matrix(doc: dict, key: str, source: str, sizes: tuple[int, ...]):  # noqa: ANN202
    if doc.get(key) is None:
        return None
    return _matrix(doc, key, source, sizes)


def model_from_dict(doc: dict, source: str = "camera") -> CameraModel:
    """A :class:`CameraModel` from a parsed camera file (any supported format)."""
    from rcmcal.vision.camera_model import CameraModel

    if "format_version" in doc or "dist_coeffs" in doc:
        return _legacy_model(doc, source)
    missing = [k for k in ("image_width", "image_height", "camera_matrix") if k not in doc]
    if missing:
        raise CameraError(f"camera file {source}: missing key(s) {', '.join(missing)}")
    model = str(doc.get("distortion_model", "plumb_bob"))
    if model not in ("plumb_bob", "rational_polynomial", "radtan"):
        raise _fail(source, "distortion_model", model, "only plumb_bob and rational_polynomial")
    dist = _optional_matrix(doc, "distortion_coefficients", source, _DIST_SIZES)
    rvec = _optional_matrix(doc, "plane_rvec", source, (3,))
    tvec = _optional_matrix(doc, "plane_tvec", source, (3,))
    if (rvec is None) != (tvec is None):
        raise CameraError(f"camera file {source}: plane_rvec and plane_tvec go together")
    rms = doc.get("rms_px", doc.get("avg_reprojection_error"))
    if rms is not None:
        rms = _number(rms, source, "rms_px")
        if rms < 0:
            raise _fail(source, "rms_px", rms, "must not be negative")
    return CameraModel(
        width=_integer(doc["image_width"], source, "image_width", 1, MAX_IMAGE_SIDE_PX),
        height=_integer(doc["image_height"], source, "image_height", 1, MAX_IMAGE_SIDE_PX),
        K=_matrix(doc, "camera_matrix", source, (9,)),
        dist=np.zeros(5) if dist is None else dist,
        plane_rvec=rvec,
        plane_tvec=tvec,
        rms_px=rms,
        pixel_size_mm=_pixel_size(doc, source),
        source=source,
    )


def _pixel_size(doc: dict, source: str) -> float | None:
    pixel = doc.get("pixel_size_mm")
    if pixel is None:
        return None
    pixel = _number(pixel, source, "pixel_size_mm")
    if not 1e-6 <= pixel <= 1e3:
        raise _fail(source, "pixel_size_mm", pixel, "must lie between 1e-6 and 1000")
    return pixel


def _legacy_model(doc: dict, source: str) -> CameraModel:
    """rcmcal's first camera format: K, dist_coeffs and a pixel size (no plane pose used)."""
    from rcmcal.vision.camera_model import CameraModel

    version = doc.get("format_version", 1)
    if version != 1 or isinstance(version, bool):
        raise _fail(source, "format_version", version, "unsupported (expected 1)")
    missing = [k for k in ("image_width", "image_height", "camera_matrix") if k not in doc]
    if missing:
        raise CameraError(f"camera file {source}: missing key(s) {', '.join(missing)}")
    dist = _optional_matrix(doc, "dist_coeffs", source, _DIST_SIZES)
    pixel = _pixel_size(doc, source)
    for key, size in (("rotation", 9), ("translation_m", 3)):
        if doc.get(key) is not None:
            _matrix(doc, key, source, (size,))  # checked, as before; not used for measuring
    return CameraModel(
        width=_integer(doc["image_width"], source, "image_width", 1, MAX_IMAGE_SIDE_PX),
        height=_integer(doc["image_height"], source, "image_height", 1, MAX_IMAGE_SIDE_PX),
        K=_matrix(doc, "camera_matrix", source, (9,)),
        dist=np.zeros(5) if dist is None else dist,
        pixel_size_mm=pixel,
        source=source,
    )


# ---- checks on the whole model ------------------------------------------------------------------


def validate_model(m: CameraModel) -> None:
    """Raise :class:`CameraError` (naming the file and key) unless ``m`` is usable."""
    src = m.source
    K = m.K
    if not np.all(np.isfinite(K)):
        raise _fail(src, "camera_matrix", K.ravel().tolist(), "not finite")
    if abs(K[1, 0]) > 1e-12 or abs(K[2, 0]) > 1e-12 or abs(K[2, 1]) > 1e-12 or K[2, 2] != 1.0:
        raise _fail(
            src, "camera_matrix", K.ravel().tolist(), "must be [[fx,s,cx],[0,fy,cy],[0,0,1]]"
        )
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise _fail(src, "camera_matrix", K.ravel().tolist(), "focal lengths must be positive")
    diag = float(np.hypot(m.width, m.height))
    if max(K[0, 0], K[1, 1]) > 1e3 * diag or min(K[0, 0], K[1, 1]) < 1e-3 * diag:
        raise _fail(src, "camera_matrix", [K[0, 0], K[1, 1]], "focal length absurd for the image")
    if not (-m.width <= K[0, 2] <= 2 * m.width and -m.height <= K[1, 2] <= 2 * m.height):
        raise _fail(src, "camera_matrix", [K[0, 2], K[1, 2]], "principal point far off the image")
    if m.dist.size not in _DIST_SIZES or not np.all(np.isfinite(m.dist)):
        raise _fail(
            src, "distortion_coefficients", m.dist.tolist(), "needs 4, 5, 8, 12 or 14 finite values"
        )
    if m.has_distortion:
        _check_distortion(m)
    if m.plane_tvec is not None:
        t = m.plane_tvec
        if not 0 < t[2] < 1e3 or np.linalg.norm(t) > 1e3:
            raise _fail(
                src, "plane_tvec", t.tolist(), "the plane must lie in front of the camera (metres)"
            )
        if np.linalg.norm(m.plane_rvec) > 4 * np.pi:
            raise _fail(src, "plane_rvec", m.plane_rvec.tolist(), "not a rotation vector")
        normal = m.R[:, 2]
        if abs(normal @ t) / np.linalg.norm(t) < MIN_VIEW_COSINE:
            raise _fail(src, "plane_rvec", m.plane_rvec.tolist(), "the plane is seen edge-on")


def _check_distortion(m: CameraModel) -> None:
    """The distortion must be invertible over the frame, and move no pixel absurdly far."""
    u = np.linspace(0, m.width - 1, 9)
    v = np.linspace(0, m.height - 1, 7)
    grid = np.stack(np.meshgrid(u, v), axis=-1).reshape(-1, 2)
    with np.errstate(all="ignore"):
        try:
            ideal = m.undistort_pixels(grid)
            back = m.distort_pixels(ideal)
        except Exception:  # noqa: BLE001 - OpenCV refuses the coefficients: same message
            ideal = back = np.full_like(grid, np.nan)
    diag = float(np.hypot(m.width, m.height))
    miss = np.linalg.norm(back - grid, axis=1)
    shift = np.linalg.norm(ideal - grid, axis=1)
    ok = np.all(np.isfinite(miss)) and np.all(np.isfinite(shift))
    if ok:
        c = m.K[:2, 2]
        far = np.linalg.norm(grid - c, axis=1) > 0.25 * diag
        ratio = np.linalg.norm(ideal[far] - c, axis=1) / np.linalg.norm(grid[far] - c, axis=1)
        ok = bool(np.all(ratio < MAX_DISTORTION_SCALE) and np.all(ratio > 1 / MAX_DISTORTION_SCALE))
    if not ok or miss.max() > DISTORTION_ROUND_TRIP_PX or shift.max() > MAX_DISTORTION_SHIFT * diag:
        raise _fail(
            m.source,
            "distortion_coefficients",
            m.dist.tolist(),
            "absurd for this image (not invertible over the frame)",
        )


# ---- writing -------------------------------------------------------------------------------------


def _fs_matrix(name: str, values: np.ndarray, rows: int, cols: int) -> str:
    data = ", ".join(repr(float(x)) for x in np.asarray(values, float).ravel())
    return f"{name}: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d\n   data: [ {data} ]\n"


def _fs_scalar(name: str, value: Any) -> str:
    if isinstance(value, bool) or value is None:
        raise CameraError(f"cannot write {name} = {value!r} into a camera file")
    if isinstance(value, (int, np.integer)):
        return f"{name}: {int(value)}\n"
    if isinstance(value, (float, np.floating)):
        return f"{name}: {float(value)!r}\n"
    return f'{name}: "{str(value)}"\n'


def camera_model_text(m: CameraModel, extra: dict | None = None) -> str:
    """OpenCV FileStorage YAML of ``m`` (``extra``: further scalar keys, for people)."""
    parts = ["%YAML:1.0\n---\n"]
    parts.append(_fs_scalar("image_width", m.width))
    parts.append(_fs_scalar("image_height", m.height))
    parts.append(_fs_matrix("camera_matrix", m.K, 3, 3))
    parts.append(_fs_matrix("distortion_coefficients", m.dist, 1, m.dist.size))
    if m.has_plane:
        parts.append(_fs_matrix("plane_rvec", m.plane_rvec, 3, 1))
        parts.append(_fs_matrix("plane_tvec", m.plane_tvec, 3, 1))
    if m.rms_px is not None:
        parts.append(_fs_scalar("rms_px", float(m.rms_px)))
    for key, value in (extra or {}).items():
        parts.append(_fs_scalar(key, value))
    return "".join(parts)


def save_camera_model(path: str | os.PathLike, m: CameraModel, extra: dict | None = None) -> Path:
    """Write ``m`` as OpenCV FileStorage YAML, atomically."""
    from rcmcal.io import atomic_write_text

    return atomic_write_text(path, camera_model_text(m, extra))


def camera_models_from_specs(specs: list[str] | tuple[str, ...]) -> dict[str, CameraModel]:
    """``["xz=cam_xz.yaml", "yz=cam_yz.yaml"]`` -> {plane name: loaded camera model}.

    For the calibration loop's ``--camera PLANE=CAMERA.yaml`` (one per plane). Raises
    :class:`CameraError` for a spec without ``=``, an empty plane name, a plane given twice, or
    a camera file that does not load.
    """
    models: dict[str, CameraModel] = {}
    for spec in specs:
        plane, sep, path = str(spec).partition("=")
        plane = plane.strip()
        if not sep or not plane or not path.strip():
            raise CameraError(f"camera spec {spec!r} must look like PLANE=CAMERA.yaml")
        if plane in models:
            raise CameraError(f"camera spec {spec!r}: plane {plane!r} is given twice")
        models[plane] = load_camera_model(path.strip())
    return models
