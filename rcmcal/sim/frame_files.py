"""Frames written as numbered image files (``frame_0000.png ...``), the folders ``evaluate``
reads."""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from rcmcal.errors import RcmcalError


def write_frames(
    folder: str | os.PathLike,
    frames: Iterable[np.ndarray],
    start: int = 0,
    ext: str = ".png",
) -> list[Path]:
    """Write frames as ``frame_0000.png ...`` (fast PNG compression). Returns the paths."""
    import cv2

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    params = [cv2.IMWRITE_PNG_COMPRESSION, 1] if ext.lower() == ".png" else []
    paths = []
    for i, frame in enumerate(frames, start):
        p = out / f"frame_{i:04d}{ext}"
        if not cv2.imwrite(str(p), frame, params):
            raise RcmcalError(f"cannot write {p}")
        paths.append(p)
    return paths
