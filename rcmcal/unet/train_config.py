"""What a U-Net training run takes and gives: its settings, its result, and the error when it
cannot run."""

from __future__ import annotations

from dataclasses import dataclass, field

from rcmcal.errors import RcmcalError
from rcmcal.unet import WORK_SIZE_PX
from rcmcal.unet.model import DEFAULT_WIDTHS, UNet

#: Offset between the training seed and the held-out synthetic set's seed.
HELD_OUT_SEED_OFFSET = 1_000_003


@dataclass
class TrainConfig:
    """Training settings (see ``rcmcal train --help``)."""

    epochs: int = 20
    batch_size: int = 16
    crop_px: int = 128
    lr: float = 4e-3
    weight_decay: float = 1e-4
    widths: tuple[int, ...] = DEFAULT_WIDTHS
    device: str = "cpu"
    seed: int = 0
    val_fraction: float = 0.1
    work_size_px: int = WORK_SIZE_PX
    class_weights: tuple[float, ...] = (1.0, 2.0, 2.0)
    threads: int | None = None


@dataclass
class TrainResult:
    model: UNet
    iou: dict[str, float]
    history: list[dict[str, float]] = field(default_factory=list)
    train_samples: int = 0
    val_samples: int = 0
    seconds: float = 0.0


class TrainingError(RcmcalError):
    """Training cannot run (no data, CUDA requested but unavailable, bad checkpoint)."""
