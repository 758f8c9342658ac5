"""Camera files: OpenCV FileStorage YAML, ROS camera_info YAML, rcmcal's earlier format.

Read (docs/vision.md, "Camera files"):

- **OpenCV FileStorage YAML** (``%YAML:1.0`` or ``%YAML 1.2``, ``!!opencv-matrix`` nodes):
  ``camera_matrix``, ``distortion_coefficients``, ``image_width``, ``image_height``, and
  rcmcal's keys ``plane_rvec``, ``plane_tvec`` (metres), ``rms_px``, ``intrinsics_std`` (a
  mapping: ``fx``, ``fy``, ``cx``, ``cy`` in px, each distortion coefficient unitless).
- **ROS camera_info YAML** (``camera_calibration`` output): the same names with ``{rows, cols,
  data}`` matrices, ``distortion_model`` ``plumb_bob`` or ``rational_polynomial``; the plane
  pose keys are read when present.
- **rcmcal's earlier format** (``format_version: 1``, ``dist_coeffs``, ``rotation``,
  ``translation_m``, ``pixel_size_mm``): read as before, measured through its pixel size.

Written: FileStorage YAML, which ``cv2.FileStorage`` reads back.

Every value is checked before use, and a bad one is one :class:`CameraModelError` naming the file,
the key and the value: types (a boolean is not a number), shapes, finiteness, ranges, and a
distortion that the image cannot have (its inverse must exist over the frame).
"""

from __future__ import annotations

import functools
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rcmcal.documents import At, Field, Schema, parse_yaml, yaml_loader
from rcmcal.files import atomic_write_text, read_text_file
from rcmcal.vision.camera import Camera, CameraModelError, camera_file_error
from rcmcal.vision.camera_model import DIST_SIZES, CameraModel

#: Largest camera file read, bytes (a camera is a few hundred bytes).
MAX_CAMERA_FILE_BYTES = 1 << 20
#: Largest image side accepted, pixels.
MAX_IMAGE_SIDE_PX = 65536
_SIDE = {"kind": "integer", "unit": "px", "low": 1, "high": MAX_IMAGE_SIDE_PX}
_OPTIONAL = {"default": None, "null_is_absent": True}
#: The scalar keys of a camera file (pixels, mm); the matrices are read by :func:`_matrix`,
#: and other keys (a ROS camera_info's camera_name, projection_matrix ...) are left alone.
SCALARS = Schema(
    (
        Field("image_width", **_SIDE),
        Field("image_height", **_SIDE),
        Field(
            "distortion_model",
            "choice",
            choices=("plumb_bob", "rational_polynomial", "radtan"),
            default="plumb_bob",
        ),  # fmt: skip
        Field("pixel_size_mm", "number", "mm", 1e-6, 1e3, **_OPTIONAL),
        Field("rms_px", "number", "px", 0.0, 1e6, **_OPTIONAL),
        Field("intrinsics_std", "mapping", means="(name: standard deviation)", **_OPTIONAL),
        Field("quality", "choice", choices=("good", "weak"), **_OPTIONAL),
        Field("lens_model", "text", **_OPTIONAL),
    ),
    others=True,
)
#: A matrix's rows and columns, and a standard deviation of ``intrinsics_std``.
_ROWS = Field("rows", "integer", low=0, high=64)
_COLS = Field("cols", "integer", low=0, high=64)
_STD = Field("std", "number", low=0.0, high=math.inf)


@functools.cache
def _loader() -> type:
    """The documents' safe loader (:func:`rcmcal.documents.yaml_loader`), which also knows OpenCV's
    ``!!opencv-matrix`` (as a plain mapping)."""

    class CameraLoader(yaml_loader()):  # type: ignore[misc]
        pass

    def matrix(loader: yaml.SafeLoader, node: yaml.Node) -> dict:
        return loader.construct_mapping(node, deep=True)

    CameraLoader.add_constructor("tag:yaml.org,2002:opencv-matrix", matrix)
    CameraLoader.add_constructor("!opencv-matrix", matrix)
    return CameraLoader


def parse_camera_text(text: str, source: str) -> dict:
    """The mapping of a camera file's text (the FileStorage ``%YAML`` directive tolerated)."""
    lines = text.splitlines()
    if lines and lines[0].startswith("%YAML"):
        lines = lines[1:]
    if "\x00" in text:
        raise CameraModelError(f"camera file {source} is not text (binary data)")
    doc = parse_yaml("\n".join(lines), f"camera file {source}", CameraModelError, _loader())
    if not isinstance(doc, dict):
        raise CameraModelError(
            f"camera file {source}: not a camera description (expected a mapping)"
        )
    return doc


def load_camera_model(path: str | os.PathLike) -> CameraModel:
    """Read any supported camera file into a :class:`CameraModel`."""
    p = Path(path)
    text = read_text_file(p, "camera file", CameraModelError, MAX_CAMERA_FILE_BYTES)
    return model_from_dict(parse_camera_text(text, str(p)), str(p))


def load_camera(path: str | os.PathLike) -> Camera:
    """Read any camera file as a :class:`~rcmcal.vision.camera.Camera`.

    World = the plane's board frame when the file has a plane pose; the pixel size is the
    file's ``pixel_size_mm`` when given.
    """
    return load_camera_model(path).to_camera()


# ---- values ------------------------------------------------------------------------------------


def _at(source: str) -> At:
    return At(f"camera file {source}", CameraModelError)


def _number(value: Any, source: str, key: str) -> float:
    """A finite number (a matrix value)."""
    return Field(key, "number").check(value, _at(source))


def _matrix(doc: dict, key: str, source: str, sizes: tuple[int, ...]) -> np.ndarray:
    """A matrix node: ``{rows, cols, data}`` (OpenCV, ROS) or a (nested) list; flat float array."""
    value = doc[key]
    data = value
    if isinstance(value, dict):
        if "data" not in value:
            raise camera_file_error(source, key, value, "a matrix needs rows, cols and data")
        data = value["data"]
        rows, cols = value.get("rows"), value.get("cols")
        if rows is not None or cols is not None:
            rows = _ROWS.check(rows, _at(source).child(key))
            cols = _COLS.check(cols, _at(source).child(key))
            if not isinstance(data, list) or len(data) != rows * cols:
                raise camera_file_error(
                    source, f"{key}.data", data, f"needs {rows} x {cols} values"
                )
    if isinstance(data, list) and data and all(isinstance(r, list) for r in data):
        if len(data) > 64 or any(len(r) > 64 for r in data):
            raise camera_file_error(source, key, value, "too many values")
        data = [x for r in data for x in r]
    if not isinstance(data, list):
        raise camera_file_error(source, key, value, "malformed matrix (expected a list of numbers)")
    if len(data) not in sizes:
        sizes_text = ", ".join(str(s) for s in sizes)
        raise camera_file_error(source, key, value, f"needs {sizes_text} values, got {len(data)}")
    return np.array([_number(x, source, f"{key}[{i}]") for i, x in enumerate(data)], float)


def _optional_matrix(doc: dict, key: str, source: str, sizes: tuple[int, ...]) -> np.ndarray | None:
    if doc.get(key) is None:
        return None
    return _matrix(doc, key, source, sizes)


def _missing(doc: dict, source: str) -> None:
    missing = [k for k in ("image_width", "image_height", "camera_matrix") if k not in doc]
    if missing:
        raise CameraModelError(f"camera file {source}: missing key(s) {', '.join(missing)}")


def _scalars(doc: dict, source: str) -> dict[str, Any]:
    """The typed scalar keys (:data:`SCALARS`; ``avg_reprojection_error``: ``rms_px``)."""
    if "rms_px" not in doc and "avg_reprojection_error" in doc:
        doc = {**doc, "rms_px": doc["avg_reprojection_error"]}
    values = SCALARS.read(doc, _at(source))
    stds = values["intrinsics_std"]
    if stds is not None:
        at = _at(source).child("intrinsics_std")
        values["intrinsics_std"] = {name: _STD.check(v, at) for name, v in stds.items()}
    return values


def model_from_dict(doc: dict, source: str = "camera") -> CameraModel:
    """A :class:`CameraModel` from a parsed camera file (any supported format)."""
    if "format_version" in doc or "dist_coeffs" in doc:
        return _legacy_model(doc, source)
    _missing(doc, source)
    values = _scalars(doc, source)
    dist = _optional_matrix(doc, "distortion_coefficients", source, DIST_SIZES)
    rvec = _optional_matrix(doc, "plane_rvec", source, (3,))
    tvec = _optional_matrix(doc, "plane_tvec", source, (3,))
    if (rvec is None) != (tvec is None):
        raise CameraModelError(f"camera file {source}: plane_rvec and plane_tvec go together")
    rig_rvec = _optional_matrix(doc, "rig_rvec", source, (3,))
    rig_tvec = _optional_matrix(doc, "rig_tvec", source, (3,))
    return CameraModel(
        width=values["image_width"],
        height=values["image_height"],
        K=_matrix(doc, "camera_matrix", source, (9,)),
        dist=np.zeros(5) if dist is None else dist,
        plane_rvec=rvec,
        plane_tvec=tvec,
        rms_px=values["rms_px"],
        pixel_size_mm=values["pixel_size_mm"],
        source=source,
        intrinsics_std=values["intrinsics_std"],
        rig_rvec=rig_rvec,
        rig_tvec=rig_tvec,
        quality=values["quality"],
        lens_model=values["lens_model"],
    )


def weak_camera_warning(m: CameraModel) -> str | None:
    """The warning for a camera file marked ``quality: weak`` (None for any other)."""
    if m.quality != "weak":
        return None
    return (
        f"camera file {m.source} is marked quality: weak (its calibration left the focal length "
        "uncertain by over 1 %): measurements through it carry that scale error; calibrate "
        "the camera again with more tilted views"
    )


def _legacy_model(doc: dict, source: str) -> CameraModel:
    """rcmcal's first camera format: K, dist_coeffs and a pixel size (no plane pose used)."""
    version = doc.get("format_version", 1)
    if version != 1 or isinstance(version, bool):
        raise camera_file_error(source, "format_version", version, "unsupported (expected 1)")
    _missing(doc, source)
    values = _scalars(doc, source)
    dist = _optional_matrix(doc, "dist_coeffs", source, DIST_SIZES)
    for key, size in (("rotation", 9), ("translation_m", 3)):
        if doc.get(key) is not None:
            _matrix(doc, key, source, (size,))  # checked, as before; not used for measuring
    return CameraModel(
        width=values["image_width"],
        height=values["image_height"],
        K=_matrix(doc, "camera_matrix", source, (9,)),
        dist=np.zeros(5) if dist is None else dist,
        pixel_size_mm=values["pixel_size_mm"],
        source=source,
    )


# ---- writing -------------------------------------------------------------------------------------


def _fs_matrix(name: str, values: np.ndarray, rows: int, cols: int) -> str:
    data = ", ".join(repr(float(x)) for x in np.asarray(values, float).ravel())
    return f"{name}: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d\n   data: [ {data} ]\n"


def _fs_scalar(name: str, value: Any) -> str:
    if isinstance(value, bool) or value is None:
        raise CameraModelError(f"cannot write {name} = {value!r} into a camera file")
    if isinstance(value, (int, np.integer)):
        return f"{name}: {int(value)}\n"
    if isinstance(value, (float, np.floating)):
        return f"{name}: {float(value)!r}\n"
    text = " ".join(str(value).split()).replace("\\", "/").replace('"', "'")  # one YAML line
    return f'{name}: "{text}"\n'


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
    if m.has_rig_pose:
        parts.append(_fs_matrix("rig_rvec", m.rig_rvec, 3, 1))
        parts.append(_fs_matrix("rig_tvec", m.rig_tvec, 3, 1))
    if m.rms_px is not None:
        parts.append(_fs_scalar("rms_px", float(m.rms_px)))
    if m.intrinsics_std:
        parts.append("intrinsics_std:\n")
        parts.extend("   " + _fs_scalar(k, float(v)) for k, v in m.intrinsics_std.items())
    for key, value in (extra or {}).items():
        parts.append(_fs_value(key, value, ""))
    return "".join(parts)


def _fs_value(name: str, value: Any, indent: str) -> str:
    """A scalar, or a mapping of them (nested), as FileStorage YAML; None values are left out."""
    if not isinstance(value, dict):
        return indent + _fs_scalar(name, value)
    inner = [_fs_value(k, v, indent + "   ") for k, v in value.items() if v is not None]
    return f"{indent}{name}:\n" + "".join(inner) if inner else ""


def save_camera_model(path: str | os.PathLike, m: CameraModel, extra: dict | None = None) -> Path:
    """Write ``m`` as OpenCV FileStorage YAML, atomically."""
    return atomic_write_text(path, camera_model_text(m, extra))


def camera_yaml_text(camera: Camera, extra: dict | None = None) -> str:
    """rcmcal's earlier camera format (still read; ``camera-calibrate`` writes FileStorage)."""
    doc = camera.to_dict()
    if extra:
        doc.update(extra)
    header = "# rcmcal camera (OpenCV conventions: pixels, x right, y down; lengths in metres)\n"
    return header + yaml.safe_dump(doc, sort_keys=False)


def save_camera(path: str | os.PathLike, camera: Camera, extra: dict | None = None) -> Path:
    """Write a camera file in rcmcal's earlier format, atomically."""
    return atomic_write_text(path, camera_yaml_text(camera, extra))


def camera_models_from_specs(specs: list[str] | tuple[str, ...]) -> dict[str, CameraModel]:
    """``["xz=cam_xz.yaml", "yz=cam_yz.yaml"]`` -> {plane name: loaded camera model}.

    For the calibration loop's ``--camera PLANE=CAMERA.yaml`` (one per plane). Raises
    :class:`CameraModelError` for a spec without ``=``, an empty plane name, a plane given twice, or
    a camera file that does not load.
    """
    models: dict[str, CameraModel] = {}
    for spec in specs:
        plane, sep, path = str(spec).partition("=")
        plane = plane.strip()
        if not sep or not plane or not path.strip():
            raise CameraModelError(f"camera spec {spec!r} must look like PLANE=CAMERA.yaml")
        if plane in models:
            raise CameraModelError(f"camera spec {spec!r}: plane {plane!r} is given twice")
        models[plane] = load_camera_model(path.strip())
    return models
