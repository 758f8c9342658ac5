"""The U-Net's loss and scores: cross-entropy plus a soft Dice term on the two foreground
classes (thin needles are a small fraction of the pixels), the class map of an image, and the
held-out IoU per class."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
import torch.nn.functional as F

from rcmcal.unet import CLASS_NAMES
from rcmcal.unet.model import UNet
from rcmcal.unet.training_data import IGNORE, Sample


def _pad_to(x: torch.Tensor, multiple: int) -> tuple[torch.Tensor, int, int]:
    h, w = x.shape[-2:]
    ph, pw = (-h) % multiple, (-w) % multiple
    if ph or pw:
        x = F.pad(x, (0, pw, 0, ph), mode="replicate")
    return x, h, w


# ---- loss and scores --------------------------------------------------------------------------


def loss_fn(logits: torch.Tensor, target: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    ce = F.cross_entropy(logits, target, weight=weights, ignore_index=IGNORE)
    valid = (target != IGNORE).unsqueeze(1)
    prob = torch.softmax(logits, dim=1) * valid
    onehot = F.one_hot(target.clamp(max=logits.shape[1] - 1), logits.shape[1]).permute(0, 3, 1, 2)
    onehot = onehot * valid
    dims = (0, 2, 3)
    inter = (prob * onehot).sum(dims)[1:]
    denom = (prob + onehot).sum(dims)[1:]
    dice = 1.0 - (2 * inter + 1.0) / (denom + 1.0)
    return ce + dice.mean()


def iou_counts(pred: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(classes, 2) intersection and union counts of foreground classes 1.. (0 unused)."""
    out = np.zeros((len(CLASS_NAMES), 2), np.int64)
    valid = target != IGNORE
    for c in range(1, len(CLASS_NAMES)):
        p, t = (pred == c) & valid, (target == c) & valid
        out[c] = (np.count_nonzero(p & t), np.count_nonzero(p | t))
    return out


def iou_of(counts: np.ndarray) -> dict[str, float]:
    return {
        CLASS_NAMES[c]: float(counts[c, 0] / counts[c, 1]) if counts[c, 1] else float("nan")
        for c in range(1, len(CLASS_NAMES))
    }


@torch.no_grad()
def predict(model: UNet, image: np.ndarray, device: str = "cpu") -> np.ndarray:
    """Class map (uint8, (H, W)) of a normalized working-resolution image."""
    x = torch.from_numpy(np.ascontiguousarray(image, dtype=np.float32)).permute(2, 0, 1)[None]
    x, h, w = _pad_to(x.to(device), model.multiple)
    x = x.contiguous(memory_format=torch.channels_last)
    return model(x)[0, :, :h, :w].argmax(0).to(torch.uint8).cpu().numpy()


def score(model: UNet, samples: Sequence[Sample], device: str = "cpu") -> dict[str, float]:
    """Held-out IoU per foreground class (pixels pooled over the samples)."""
    was_training = model.training
    model.eval()
    counts = np.zeros((len(CLASS_NAMES), 2), np.int64)
    for s in samples:
        counts += iou_counts(predict(model, s.image, device), s.labels)
    model.train(was_training)
    return iou_of(counts)
