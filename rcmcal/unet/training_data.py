"""The training samples: synthetic or labelled frames at the working resolution, in memory,
split into training and held-out sets, and their random crops and flips as torch batches."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from rcmcal.unet import WORK_SIZE_PX
from rcmcal.unet.data import SyntheticConfig, list_dataset, prepare, read_pair, synthetic_samples
from rcmcal.unet.train_config import TrainingError

#: Label value of pixels that no class is scored on (padding).
IGNORE = 255


@dataclass
class Sample:
    image: np.ndarray  # float16 (H, W, 3), normalized, working resolution
    labels: np.ndarray  # uint8 (H, W)
    name: str = ""


def synthetic_set(n: int, seed: int, config: SyntheticConfig | None = None) -> list[Sample]:
    out = []
    for i, (image, labels) in enumerate(synthetic_samples(n, seed, config)):
        small, lab, _ = prepare(image, labels)
        out.append(Sample(small.astype(np.float16), lab, f"synthetic-{seed}-{i}"))
    return out


def folder_set(folder: str | os.PathLike, work_size_px: int = WORK_SIZE_PX) -> list[Sample]:
    out = []
    for image_path, label_path in list_dataset(folder):
        image, labels = read_pair(image_path, label_path)
        small, lab, _ = prepare(image, labels, work_size_px)
        out.append(Sample(small.astype(np.float16), lab, image_path.name))
    return out


def split(samples: list[Sample], fraction: float, seed: int) -> tuple[list[Sample], list[Sample]]:
    """Seeded split into (train, held-out); at least one held-out sample when there are two."""
    if len(samples) < 2:
        raise TrainingError("need at least two labelled images (one is held out for scoring)")
    order = np.random.default_rng(seed).permutation(len(samples))
    n_val = min(max(1, int(round(fraction * len(samples)))), len(samples) - 1)
    return [samples[i] for i in order[n_val:]], [samples[i] for i in order[:n_val]]


def _crop(sample: Sample, size: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    img, lab = sample.image, sample.labels
    h, w = lab.shape
    if h < size or w < size:  # pad: background input, ignored labels
        ph, pw = max(0, size - h), max(0, size - w)
        img = np.pad(img, ((0, ph), (0, pw), (0, 0)))
        lab = np.pad(lab, ((0, ph), (0, pw)), constant_values=IGNORE)
        h, w = lab.shape
    # crops favour the objects: half of them centred on a foreground pixel
    fg = np.argwhere(lab[::4, ::4] % IGNORE > 0) * 4
    if len(fg) and rng.random() < 0.5:
        cy, cx = fg[rng.integers(len(fg))]
        y0 = int(np.clip(cy - size // 2 + rng.integers(-size // 4, size // 4 + 1), 0, h - size))
        x0 = int(np.clip(cx - size // 2 + rng.integers(-size // 4, size // 4 + 1), 0, w - size))
    else:
        y0, x0 = int(rng.integers(0, h - size + 1)), int(rng.integers(0, w - size + 1))
    img, lab = img[y0 : y0 + size, x0 : x0 + size], lab[y0 : y0 + size, x0 : x0 + size]
    if rng.random() < 0.5:
        img, lab = img[:, ::-1], lab[:, ::-1]
    if rng.random() < 0.5:
        img, lab = img[::-1], lab[::-1]
    if rng.random() < 0.5:
        img, lab = img.transpose(1, 0, 2), lab.T
    if rng.random() < 0.5:  # channel order: colours are not tied to B, G, R
        img = img[:, :, rng.permutation(3)]
    return img, lab


def batch(
    samples: Sequence[Sample], size: int, rng: np.random.Generator, device: str
) -> tuple[torch.Tensor, torch.Tensor]:
    pairs = [_crop(s, size, rng) for s in samples]
    x = torch.from_numpy(np.stack([p[0] for p in pairs]).astype(np.float32)).permute(0, 3, 1, 2)
    y = torch.from_numpy(np.stack([p[1] for p in pairs]).astype(np.int64))
    return x.to(device).contiguous(memory_format=torch.channels_last), y.to(device)
