"""Training data for the U-Net: the synthetic generator and the dataset folder format (no torch).

Dataset folder (the synthetic generator writes it; a lab brings its own labelled images in it)::

    DATASET/
      images/NAME.png      a frame: grey or BGR colour, 8 or 16 bit (png, tif, bmp, jpg, ...)
      labels/NAME.png      its labels: single-channel 8-bit PNG, same size as the image,
                           0 background, 1 needle shaft, 2 shoulder (hub)
      dataset.json         optional: how it was made (the generator writes it)

Images may have any size: before training, each image (and its labels) is brought to the
network's working resolution exactly as a frame is at inference (:func:`reduce_image`, area
averaging by an integer factor; labels by majority), so full-resolution camera frames work as
they are. The synthetic generator renders straight at the working resolution.

Domain randomisation (:func:`random_scene`): background brightness, tint, gradient and
vignetting; needle level and specular highlight; hub colour (grey or coloured, translucent),
front and back radius, taper, length, edge darkening, needle visibility through the hub;
needle gauge, length and bevel; pixel size (the needle 2.5-10 px wide at the working
resolution); position and orientation (any angle, either end in view, the needle cut by the
image border); defocus blur; read and shot noise; 8 or 16 bit; JPEG compression; a few empty
frames. Every sample is drawn from a seeded generator: the same seed gives the same dataset.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rcmcal.errors import RcmcalError
from rcmcal.unet import CLASS_NAMES, work_factor

if TYPE_CHECKING:
    from rcmcal.sim.looks import Look

#: Format tag of ``dataset.json``.
DATASET_FORMAT = "rcmcal-segmentation-dataset"
DATASET_VERSION = 1
IMAGE_DIR, LABEL_DIR = "images", "labels"
IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".bmp", ".jpg", ".jpeg", ".pgm", ".ppm", ".webp")


class DatasetError(RcmcalError):
    """A dataset folder that cannot be used (missing labels, wrong sizes, unknown classes)."""


@dataclass(frozen=True)
class SyntheticConfig:
    """Ranges of the synthetic generator (lengths in mm, sizes in working-resolution pixels).

    Attributes:
        width, height: image size.
        pixel_size_mm: working-resolution pixel size range (log-uniform).
        needle_width_px: accepted needle diameters in pixels (gauge and pixel size redrawn
            until inside).
        needle_length_mm: shoulder-to-tip length range.
        supersample: render at r times the size and reduce by area averaging (as inference
            reduces a camera frame), r drawn from these.
        color_fraction, jpeg_fraction, bit16_fraction, empty_fraction: probabilities.
    """

    width: int = 160
    height: int = 160
    pixel_size_mm: tuple[float, float] = (0.07, 0.22)
    needle_width_px: tuple[float, float] = (2.5, 10.0)
    needle_length_mm: tuple[float, float] = (8.0, 50.0)
    supersample: tuple[int, ...] = (1, 2, 3)
    color_fraction: float = 0.5
    jpeg_fraction: float = 0.3
    bit16_fraction: float = 0.15
    empty_fraction: float = 0.03


# ---- working resolution -----------------------------------------------------------------------


def reduce_image(image: np.ndarray, k: int) -> np.ndarray:
    """A frame reduced by the integer factor ``k`` (area averaging; dtype kept).

    The frame is padded (edge replicated) to a multiple of ``k``, so reduced pixel (i, j) is
    the mean of frame pixels ``[i*k, (i+1)*k) x [j*k, (j+1)*k)``: its centre maps to frame
    coordinate ``i * k + (k - 1) / 2``.
    """
    import cv2

    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 4:
        img = img[:, :, :3]
    if k <= 1:
        return img
    h, w = img.shape[:2]
    ph, pw = (-h) % k, (-w) % k
    if ph or pw:
        img = cv2.copyMakeBorder(img, 0, ph, 0, pw, cv2.BORDER_REPLICATE)
    if img.dtype not in (np.uint8, np.uint16, np.float32):
        img = img.astype(np.float32)
    small = cv2.resize(img, ((w + pw) // k, (h + ph) // k), interpolation=cv2.INTER_AREA)
    return small


def reduce_labels(labels: np.ndarray, k: int) -> np.ndarray:
    """Labels reduced by ``k`` like :func:`reduce_image`: the majority class of each block."""
    import cv2

    lab = np.asarray(labels)
    if k <= 1:
        return lab.astype(np.uint8)
    h, w = lab.shape
    ph, pw = (-h) % k, (-w) % k
    lab = np.pad(lab, ((0, ph), (0, pw)), mode="edge")
    frac = [
        cv2.resize(
            (lab == c).astype(np.float32),
            ((w + pw) // k, (h + ph) // k),
            interpolation=cv2.INTER_AREA,
        )
        for c in range(len(CLASS_NAMES))
    ]
    return np.argmax(np.stack(frac, axis=0), axis=0).astype(np.uint8)


def normalize(small: np.ndarray) -> np.ndarray:
    """The network's input: float32 (H, W, 3), each channel divided by its backlight level.

    Grey frames are repeated into three channels. The backlight level of a channel is its 90th
    percentile (the background covers most of any frame), so brightness, tint and bit depth
    do not matter; the background comes out near 0 and the needle near -1.
    """
    arr = np.asarray(small)
    if arr.ndim == 2:
        arr = arr[:, :, None]
    arr = arr[:, :, :3].astype(np.float32)
    step = max(1, int(np.sqrt(arr.shape[0] * arr.shape[1] / 40000.0)))
    sample = arr[::step, ::step].reshape(-1, arr.shape[2])
    level = np.percentile(sample, 90, axis=0).astype(np.float32)
    level = np.maximum(level, np.float32(1e-6) + np.float32(1e-3) * float(arr.max()))
    out = arr / level[None, None, :] - np.float32(1.0)
    if out.shape[2] == 1:
        out = np.repeat(out, 3, axis=2)
    return np.clip(out, -2.0, 2.0)


def prepare(image: np.ndarray, labels: np.ndarray | None = None, work_size_px: int = 512):
    """An image (and labels) at the working resolution: ``(normalized image, labels, k)``."""
    img = np.asarray(image)
    k = work_factor(img.shape[0], img.shape[1], work_size_px)
    small = normalize(reduce_image(img, k))
    lab = None if labels is None else reduce_labels(labels, k)
    return small, lab, k


# ---- the synthetic generator ------------------------------------------------------------------


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def random_scene(rng: np.random.Generator, config: SyntheticConfig) -> dict:
    """Draw one scene: the look, the pixel size, the needle geometry, post-processing."""
    gauge, px_mm = _draw_gauge(rng, config)
    look = _draw_look(rng, config, gauge)
    r = int(rng.choice(config.supersample))
    noise = _log_uniform(rng, 5e-4, 0.03)
    blur = float(rng.uniform(0.0, 1.5))
    look = look.with_(noise_std=noise * r, blur_sigma_px=blur * r)
    shoulder, d, length_mm = _draw_placement(rng, config, px_mm)
    jpeg = look.bit_depth == 8 and rng.random() < config.jpeg_fraction
    return {
        "look": look,
        "pixel_size_mm": px_mm,
        "supersample": r,
        "shoulder_m": shoulder,
        "direction": d,
        "needle_length_m": length_mm * 1e-3,
        "jpeg_quality": int(rng.integers(35, 96)) if jpeg else None,
        "noise_seed": int(rng.integers(0, 2**31 - 1)),
    }


def _draw_gauge(rng: np.random.Generator, config: SyntheticConfig) -> tuple[int, float]:
    """A needle gauge and a pixel size (mm) that make the needle ``config.needle_width_px``
    wide (redrawn up to 100 times; the last draw otherwise)."""
    from rcmcal.sim.looks import GAUGE_DIAMETER_M

    gauges = sorted(GAUGE_DIAMETER_M)
    for _ in range(100):
        gauge = int(rng.choice(gauges))
        px_mm = _log_uniform(rng, *config.pixel_size_mm)
        width_px = GAUGE_DIAMETER_M[gauge] * 1e3 / px_mm
        if config.needle_width_px[0] <= width_px <= config.needle_width_px[1]:
            break
    return gauge, px_mm


def _draw_colours(rng: np.random.Generator, color: bool) -> tuple[np.ndarray, np.ndarray]:
    """The hub's transmittance and the background tint per channel (grey: all equal)."""
    if color:
        hub_t = rng.uniform(0.08, 0.95, 3)
        if hub_t.min() > 0.7:
            hub_t[rng.integers(3)] = rng.uniform(0.1, 0.6)
        tint = rng.uniform(0.85, 1.0, 3)
    else:
        hub_t = np.full(3, rng.uniform(0.12, 0.8))
        tint = np.ones(3)
    return hub_t, tint


def _draw_look(rng: np.random.Generator, config: SyntheticConfig, gauge: int) -> Look:
    """The look of a scene (lengths in m) before noise and blur (set per supersampling)."""
    from rcmcal.sim.looks import GAUGE_DIAMETER_M, Look

    r_n = 0.5 * GAUGE_DIAMETER_M[gauge]
    color = bool(rng.random() < config.color_fraction)
    hub_t, tint = _draw_colours(rng, color)
    r_f = max(1.7 * r_n, r_n + rng.uniform(0.3e-3, 1.1e-3))
    return Look(
        gauge=gauge,
        needle_level=float(rng.uniform(0.04, 0.45)),
        needle_highlight=float(rng.uniform(0.0, 0.6)),
        highlight_offset=float(rng.uniform(-0.8, 0.8)),
        highlight_width=float(rng.uniform(0.08, 0.4)),
        tip_bevel_m=float(rng.uniform(0.0, 4.0) * r_n),
        hub_transmittance=tuple(float(x) for x in hub_t),
        hub_front_radius_m=float(r_f),
        hub_radius_m=float(r_f + rng.uniform(0.0, 1.6e-3)),
        hub_taper_m=float(rng.uniform(0.0, 3.0e-3)),
        hub_length_m=float(rng.uniform(3.0e-3, 16.0e-3)),
        hub_edge_dark=float(rng.uniform(0.0, 0.8)),
        needle_in_hub=float(rng.uniform(0.0, 0.8)),
        background_level=float(rng.uniform(0.25, 0.97)),
        background_tint=tuple(float(x) for x in tint),
        gradient=float(rng.uniform(0.0, 0.35)),
        gradient_angle_deg=float(rng.uniform(0.0, 360.0)),
        vignetting=float(rng.uniform(0.0, 0.5)),
        noise_std=0.0,
        shot_noise=float(rng.uniform(0.0, 4e-4)),
        blur_sigma_px=0.0,
        color=color,
        bit_depth=16 if rng.random() < config.bit16_fraction else 8,
    )


def _draw_placement(
    rng: np.random.Generator, config: SyntheticConfig, px_mm: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """Where the needle lies: ``(shoulder (m), direction (unit), length (mm))``; an anchor
    (the shoulder or the tip) anywhere in the image, a little beyond its border; a few
    needles far outside it (empty frames)."""
    length_mm = float(rng.uniform(*config.needle_length_mm))
    angle = float(rng.uniform(0.0, 2 * np.pi))
    half = 0.5 * np.array([config.width, config.height]) * px_mm * 1e-3
    anchor = rng.uniform(-0.95, 0.95, 2) * half
    d = np.array([np.cos(angle), np.sin(angle)])
    shoulder = anchor if rng.random() < 0.6 else anchor - length_mm * 1e-3 * d
    if rng.random() < config.empty_fraction:
        shoulder = shoulder + 100.0 * half.max() * np.array([1.0, 1.0])
    return shoulder, d, length_mm


def scene_labels(scene: dict, width: int, height: int) -> np.ndarray:
    """Exact labels (uint8, (height, width)) of a scene at the working resolution.

    Each pixel takes the class of its centre, from the geometry the renderer draws.
    """
    look = scene["look"]
    px = scene["pixel_size_mm"] * 1e-3
    # plane coordinates of the pixel centres (the simulated camera: u along x, v along -y)
    u = (np.arange(width) - (width - 1) / 2.0) * px
    v = -(np.arange(height) - (height - 1) / 2.0) * px
    S = np.asarray(scene["shoulder_m"], float)
    d = np.asarray(scene["direction"], float)
    perp = np.array([-d[1], d[0]])
    a = u[None, :] - S[0]
    b = v[:, None] - S[1]
    t = a * d[0] + b * d[1]
    s = a * perp[0] + b * perp[1]
    r_n = look.needle_radius_m
    L = scene["needle_length_m"]
    bevel = look.tip_bevel_m
    x = np.clip(s / r_n, -1.0, 1.0)
    t_end = (L - 0.5 * bevel) + 0.5 * bevel * x
    needle = (np.abs(s) <= r_n) & (t >= 0) & (t <= t_end)
    r_f = look.hub_front_radius_m
    r_h = max(look.hub_radius_m, r_f)
    taper = max(look.hub_taper_m, 1e-9)
    r_t = r_f + (r_h - r_f) * np.clip(-t / taper, 0.0, 1.0)
    hub = (np.abs(s) <= r_t) & (t < 0) & (t >= -look.hub_length_m)
    labels = np.zeros((height, width), np.uint8)
    labels[needle] = 1
    labels[hub] = 2
    return labels


def render_scene(scene: dict, width: int, height: int) -> np.ndarray:
    """The frame of a scene at the working resolution (rendered supersampled, then reduced)."""
    import cv2

    from rcmcal.geometry.plane import Plane
    from rcmcal.sim.render import NeedleRenderer
    from rcmcal.vision.camera import plane_camera

    r = int(scene["supersample"])
    plane = Plane(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    px = scene["pixel_size_mm"] * 1e-3
    # the render grid's centre coincides with the working grid's (both centred on (0, 0))
    camera = plane_camera(plane, pixel_size_m=px / r, width=width * r, height=height * r)
    renderer = NeedleRenderer(camera, plane, scene["look"], seed=scene["noise_seed"])
    frame = renderer.render(scene["shoulder_m"], scene["direction"], scene["needle_length_m"])
    if scene["jpeg_quality"] is not None:
        ok, buf = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, scene["jpeg_quality"]])
        if ok:
            frame = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    return reduce_image(frame, r)


def synthetic_samples(
    n: int, seed: int = 0, config: SyntheticConfig | None = None
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """``n`` (image, labels) pairs at the working resolution, drawn from ``seed``."""
    config = config or SyntheticConfig()
    rng = np.random.default_rng(seed)
    for _ in range(int(n)):
        scene = random_scene(rng, config)
        image = render_scene(scene, config.width, config.height)
        yield image, scene_labels(scene, config.width, config.height)


# ---- dataset folders --------------------------------------------------------------------------


def write_dataset(
    folder: str | os.PathLike,
    n: int,
    seed: int = 0,
    config: SyntheticConfig | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Write ``n`` synthetic samples as a dataset folder (see the module docstring)."""
    import cv2

    config = config or SyntheticConfig()
    root = Path(folder)
    (root / IMAGE_DIR).mkdir(parents=True, exist_ok=True)
    (root / LABEL_DIR).mkdir(parents=True, exist_ok=True)
    params = [cv2.IMWRITE_PNG_COMPRESSION, 3]
    for i, (image, labels) in enumerate(synthetic_samples(n, seed, config)):
        name = f"{i:05d}.png"
        if not cv2.imwrite(str(root / IMAGE_DIR / name), image, params):
            raise DatasetError(f"cannot write {root / IMAGE_DIR / name}")
        cv2.imwrite(str(root / LABEL_DIR / name), labels, params)
        if progress:
            progress(i + 1, n)
    meta = {
        "format": DATASET_FORMAT,
        "version": DATASET_VERSION,
        "classes": {str(i): name for i, name in enumerate(CLASS_NAMES)},
        "samples": int(n),
        "generator": {"seed": int(seed), "config": asdict(config)},
    }
    (root / "dataset.json").write_text(json.dumps(meta, indent=2) + "\n")
    return root


def list_dataset(folder: str | os.PathLike) -> list[tuple[Path, Path]]:
    """(image, label) path pairs of a dataset folder, sorted by name; precise errors."""
    root = Path(folder)
    if not root.is_dir():
        raise DatasetError(f"dataset folder {root} does not exist")
    img_dir, lab_dir = root / IMAGE_DIR, root / LABEL_DIR
    if not img_dir.is_dir() or not lab_dir.is_dir():
        raise DatasetError(
            f"{root} is not a dataset folder: it needs {IMAGE_DIR}/ and {LABEL_DIR}/ "
            "(label PNGs with the images' names; 0 background, 1 needle, 2 shoulder)"
        )
    labels = {p.stem: p for p in lab_dir.iterdir() if p.suffix.lower() == ".png"}
    pairs, missing = [], []
    for p in sorted(img_dir.iterdir()):
        if not p.is_file() or p.suffix.lower() not in IMAGE_SUFFIXES:
            continue
        if p.stem in labels:
            pairs.append((p, labels[p.stem]))
        else:
            missing.append(p.name)
    if missing:
        more = " ..." if len(missing) > 3 else ""
        raise DatasetError(
            f"{len(missing)} image(s) in {img_dir} have no label PNG in {lab_dir}: "
            f"{', '.join(missing[:3])}{more}"
        )
    if not pairs:
        raise DatasetError(f"no images in {img_dir}")
    return pairs


def read_pair(image_path: Path, label_path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Decode one (image, labels) pair and check it."""
    from rcmcal.vision.frames import read_frame

    image = read_frame(image_path)
    if image is None:
        raise DatasetError(f"cannot decode {image_path}")
    labels = read_frame(label_path)
    if labels is None:
        raise DatasetError(f"cannot decode {label_path}")
    if labels.ndim != 2 or labels.dtype != np.uint8:
        raise DatasetError(f"{label_path}: labels must be a single-channel 8-bit PNG")
    if labels.shape != image.shape[:2]:
        raise DatasetError(
            f"{label_path} is {labels.shape[1]}x{labels.shape[0]}, its image "
            f"{image.shape[1]}x{image.shape[0]}"
        )
    if labels.max() >= len(CLASS_NAMES):
        raise DatasetError(
            f"{label_path}: label {int(labels.max())} is not a class "
            "(0 background, 1 needle, 2 shoulder)"
        )
    return image, labels
