"""U-Net inference on camera frames of any size (the ``unet`` segmenter; imports torch).

A 4024 x 3036 frame is reduced by an integer factor (area averaging, 8 for the paper's
camera: 503 x 380 px, the needle about 5 px wide) and segmented there. The coarse masks go
back with their scale and offset; :func:`rcmcal.vision.observe.observe_frame` uses them only
to locate the needle and the hub, and measures the needle's edges and the shoulder face in the
full-resolution frame (sub-pixel), so nothing is lost to the reduction. See ``docs/unet.md``.
"""

from __future__ import annotations

import os
import threading
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import torch

from rcmcal.errors import RcmcalError
from rcmcal.unet import NEEDLE, SHOULDER, work_factor
from rcmcal.unet.data import normalize, reduce_image
from rcmcal.unet.scoring import predict
from rcmcal.unet.weights import load_weights
from rcmcal.vision.segment import Segmentation, SegmentationError

#: Environment variables: a lab's own weights file, and the device (cpu, cuda).
WEIGHTS_ENV = "RCMCAL_UNET_WEIGHTS"
DEVICE_ENV = "RCMCAL_UNET_DEVICE"
SHIPPED_WEIGHTS = "unet.pt"


def shipped_weights() -> Path:
    """Path of the weights shipped in the package (``rcmcal_plugins/weights/unet.pt``)."""
    return Path(str(resources.files("rcmcal_plugins") / "weights" / SHIPPED_WEIGHTS))


def _device(device: str | None) -> str:
    dev = device or os.environ.get(DEVICE_ENV, "").strip() or "cpu"
    if dev.startswith("cuda") and not torch.cuda.is_available():
        raise RcmcalError(f"{DEVICE_ENV}={dev}: no CUDA device here (or a CPU-only torch)")
    return dev


def _clean(needle: np.ndarray, shoulder: np.ndarray, min_area: int) -> tuple:
    """The needle: its largest component plus pieces on the same line; the hub touching it."""
    import cv2

    n, lab, st, cen = cv2.connectedComponentsWithStats(needle.astype(np.uint8), connectivity=8)
    if n <= 1:
        return needle, shoulder
    areas = st[1:, cv2.CC_STAT_AREA]
    best = 1 + int(np.argmax(areas))
    keep = [best]
    pts = np.argwhere(lab == best).astype(float)
    if len(pts) >= 3:  # fragments of a thin needle lie on the best component's line
        c = pts.mean(axis=0)
        _, vecs = np.linalg.eigh(np.cov((pts - c).T))
        normal, axis = vecs[:, 0], vecs[:, 1]
        along = (pts - c) @ axis
        length = max(float(np.ptp(along)), 1.0)
        width = max(areas[best - 1] / length, 1.0)
        reach = 3 * width + 6.0  # gaps of a broken-up thin needle, not specks further out
        for i in range(1, n):
            if i != best and areas[i - 1] >= min_area:
                rc = np.array([cen[i][1], cen[i][0]])
                t = float((rc - c) @ axis)
                gap = max(t - along.max(), along.min() - t, 0.0)
                if abs((rc - c) @ normal) <= 1.5 * width + 1.0 and gap <= reach:
                    keep.append(i)
    needle_out = np.isin(lab, keep)
    n3, lab3, st3, _ = cv2.connectedComponentsWithStats(shoulder.astype(np.uint8), connectivity=8)
    shoulder_out = np.zeros_like(needle_out)
    if n3 > 1:
        grown = cv2.dilate(needle_out.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
        touching = np.unique(lab3[grown & (lab3 > 0)])
        if touching.size:
            pick = touching[np.argmax(st3[touching, cv2.CC_STAT_AREA])]
            shoulder_out = lab3 == pick
    return needle_out, shoulder_out


class UNetSegmenter:
    """Needle and hub segmentation by the U-Net (shipped weights unless told otherwise).

    Args:
        weights: a weights file from ``rcmcal train`` (default: ``$RCMCAL_UNET_WEIGHTS``, else
            the shipped weights).
        device: ``cpu`` or ``cuda`` (default: ``$RCMCAL_UNET_DEVICE``, else cpu).
        work_size_px: longest side of the working resolution (default: the weights' own).
    """

    name = "unet"
    #: forward passes of an eval-mode model only read it: frames may run in parallel threads
    thread_safe = True

    def __init__(
        self,
        weights: str | os.PathLike | None = None,
        device: str | None = None,
        work_size_px: int | None = None,
    ):
        path = weights or os.environ.get(WEIGHTS_ENV, "").strip() or shipped_weights()
        self.device = _device(device)
        self.model, self.document = load_weights(path, self.device)
        self.weights_path = Path(path)
        self.work_size_px = int(work_size_px or self.document.get("work_size_px", 512))
        self._lock = threading.Lock() if self.device != "cpu" else None

    @property
    def meta(self) -> dict[str, Any]:
        return dict(self.document.get("meta", {}))

    def class_map(self, image: np.ndarray) -> tuple[np.ndarray, int, np.ndarray]:
        """Classes at the working resolution, the reduction factor, the reduced frame."""
        arr = np.asarray(image)
        if arr.ndim == 3 and arr.shape[2] == 4:
            arr = arr[:, :, :3]
        if arr.ndim not in (2, 3) or (arr.ndim == 3 and arr.shape[2] not in (1, 3)):
            raise SegmentationError(f"unsupported image shape {arr.shape}")
        if not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
            raise SegmentationError(f"unsupported image type {arr.dtype}")
        H, W = arr.shape[:2]
        k = work_factor(H, W, self.work_size_px)
        small = reduce_image(arr, k)
        if small.shape[0] < 16 or small.shape[1] < 16:
            raise SegmentationError(f"image too small: {W}x{H}")
        x = normalize(small)
        if self._lock is None:
            classes = predict(self.model, x, self.device)
        else:
            with self._lock:
                classes = predict(self.model, x, self.device)
        return classes, k, small

    def segment(self, image: np.ndarray) -> Segmentation:
        classes, k, small = self.class_map(image)
        h, w = classes.shape
        full = 65535.0 if small.dtype == np.uint16 else (255.0 if small.dtype == np.uint8 else 1.0)
        s = small[::4, ::4].astype(np.float32) / full
        if float(np.percentile(s, 90)) < 0.02 or float(s.max() - s.min()) < 0.02:
            return Segmentation.rejected("blank frame (no backlight or no contrast)", (h, w))
        needle, shoulder = _clean(classes == NEEDLE, classes == SHOULDER, min_area=3)
        if not needle.any():
            return Segmentation.rejected("no needle found (the U-Net sees none)", (h, w))
        return Segmentation(
            needle_mask=needle,
            shoulder_mask=shoulder,
            scale=float(k),
            offset=(k - 1) / 2.0,
            info={"work_factor": k, "weights": str(self.weights_path)},
        )
