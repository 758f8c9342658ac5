"""Training the U-Net (torch): data in memory, random crops and flips, checkpoints, held-out IoU.

The loss is cross-entropy plus a soft Dice term on the two foreground classes (thin needles
are a small fraction of the pixels). AdamW with a one-cycle learning-rate schedule. A
checkpoint (model, optimiser, schedule, epoch) is written after every epoch; ``resume``
continues from it. Deterministic for a given seed on one device and thread count.
"""

from __future__ import annotations

import logging
import math
import os
import pickle
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from rcmcal.errors import RcmcalError
from rcmcal.unet import CLASS_NAMES, WORK_SIZE_PX
from rcmcal.unet.data import SyntheticConfig, list_dataset, prepare, read_pair, synthetic_samples
from rcmcal.unet.model import DEFAULT_WIDTHS, UNet, count_parameters

log = logging.getLogger(__name__)

#: Format tag of weight files.
WEIGHTS_FORMAT = "rcmcal-unet"
WEIGHTS_VERSION = 1
IGNORE = 255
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
class Sample:
    image: np.ndarray  # float16 (H, W, 3), normalized, working resolution
    labels: np.ndarray  # uint8 (H, W)
    name: str = ""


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


# ---- data -------------------------------------------------------------------------------------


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


def _batch(
    samples: Sequence[Sample], size: int, rng: np.random.Generator, device: str
) -> tuple[torch.Tensor, torch.Tensor]:
    pairs = [_crop(s, size, rng) for s in samples]
    x = torch.from_numpy(np.stack([p[0] for p in pairs]).astype(np.float32)).permute(0, 3, 1, 2)
    y = torch.from_numpy(np.stack([p[1] for p in pairs]).astype(np.int64))
    return x.to(device).contiguous(memory_format=torch.channels_last), y.to(device)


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


# ---- checkpoints and weights ------------------------------------------------------------------


def weights_document(
    model: UNet, config: TrainConfig, meta: dict[str, Any] | None = None
) -> dict[str, Any]:
    """What a weights file holds (plain tensors and built-in types: ``weights_only`` loads it)."""
    return {
        "format": WEIGHTS_FORMAT,
        "version": WEIGHTS_VERSION,
        "widths": list(model.widths),
        "classes": list(CLASS_NAMES),
        "work_size_px": int(config.work_size_px),
        "state_dict": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()},
        "meta": dict(meta or {}),
    }


def save_weights(path: str | os.PathLike, document: dict[str, Any]) -> Path:
    """Write a weights document or a checkpoint atomically (never a half-written file)."""
    from rcmcal.files import atomic_write

    return atomic_write(path, lambda tmp: torch.save(document, tmp))


def safe_load(path: str | os.PathLike, what: str, device: str = "cpu") -> Any:
    """``torch.load(..., weights_only=True)``: tensors and built-in types only, so a crafted
    pickle that would build any other object (and run code doing so) is refused.

    Raises:
        RcmcalError: one line naming the file: missing, not a torch file, or refused.
    """
    from rcmcal.files import check_regular_file

    p = Path(path)
    if not p.exists():
        raise RcmcalError(f"{what} {p} not found")
    check_regular_file(p, what, RcmcalError)
    try:
        return torch.load(p, map_location=device, weights_only=True)
    except pickle.UnpicklingError as exc:
        if "Weights only load failed" not in str(exc):  # not a pickle at all
            raise RcmcalError(f"cannot read {what} {p}: {_first_line(exc)}") from None
        raise RcmcalError(_refusal(exc, what, p)) from None
    except Exception as exc:  # corrupt, truncated or foreign file
        raise RcmcalError(f"cannot read {what} {p}: {_first_line(exc)}") from None


def _refusal(exc: pickle.UnpicklingError, what: str, path: Path) -> str:
    """The one line for a pickle that ``weights_only`` refused: what it met (an object to
    build, an opcode), never torch's advice to load it unsafely."""
    found = [line.strip() for line in str(exc).splitlines() if line.strip()]
    detail = next(
        (line for line in found if line.startswith(("Unsupported", "WeightsUnpickler error: U"))),
        "",
    )
    detail = detail.removeprefix("WeightsUnpickler error: ").split(". Please use")[0]
    detail = detail.split(" was not an allowed global")[0].rstrip(".")
    if "Unsupported global" in detail:  # weights_only refused to build an object: code
        return (
            f"refused to read {what} {path}: it holds Python objects, not only tensors "
            f"({detail}); loading it could run code"
        )
    shown = f" ({detail})" if detail else ""
    return f"cannot read {what} {path}: not a torch file of tensors{shown}"


def _first_line(exc: BaseException) -> str:
    lines = str(exc).strip().splitlines()
    return lines[0] if lines else type(exc).__name__


def load_weights(path: str | os.PathLike, device: str = "cpu") -> tuple[UNet, dict[str, Any]]:
    """A model (eval mode) and its weights document; no network, no code execution."""
    doc = safe_load(path, "U-Net weights", device)
    p = Path(path)
    if not isinstance(doc, dict) or doc.get("format") != WEIGHTS_FORMAT:
        raise RcmcalError(f"{p} is not an rcmcal U-Net weights file (from `rcmcal train`)")
    version = doc.get("version", 0)
    if not isinstance(version, int) or version > WEIGHTS_VERSION:
        raise RcmcalError(f"{p}: weights format version {version!r} is not one rcmcal reads")
    widths = doc.get("widths")
    if not isinstance(widths, list | tuple) or not all(
        isinstance(w, int) and w > 0 for w in widths
    ):
        raise RcmcalError(f"{p}: 'widths' must be a list of positive integers, got {widths!r}")
    model = UNet(tuple(widths))
    _load_state(model, doc.get("state_dict"), p)
    return model.to(device).to(memory_format=torch.channels_last).eval(), doc


def _load_state(module: Any, state: Any, path: Path, key: str = "state_dict") -> None:
    """``module.load_state_dict(state)``, a mismatch as one line naming the file."""
    try:
        module.load_state_dict(state)
    except Exception as exc:  # wrong shapes, missing keys, not a mapping
        raise RcmcalError(f"{path}: {key!r} does not fit: {_first_line(exc)}") from None


#: The keys of a training checkpoint, and the type each holds.
CHECKPOINT_KEYS = {
    "model": dict,
    "optimizer": dict,
    "scheduler": dict,
    "epoch": int,
    "history": list,
    "config": dict,
}


def read_checkpoint(path: str | os.PathLike, device: str = "cpu") -> dict[str, Any]:
    """A training checkpoint (tensors only, :func:`safe_load`), its keys and types checked."""
    state = safe_load(path, "checkpoint", device)
    if not isinstance(state, dict):
        raise RcmcalError(f"checkpoint {path}: not a checkpoint of `rcmcal train`")
    for key, kind in CHECKPOINT_KEYS.items():
        if not isinstance(state.get(key), kind) or isinstance(state.get(key), bool):
            raise RcmcalError(
                f"checkpoint {path}: {key!r} must be a {kind.__name__}, got "
                f"{type(state.get(key)).__name__}"
            )
    return state


def _resolve_device(device: str) -> str:
    if device == "cuda" and not torch.cuda.is_available():
        raise TrainingError("--device cuda: no CUDA device (or a CPU-only torch); use --device cpu")
    if device not in ("cpu", "cuda") and not device.startswith("cuda:"):
        raise TrainingError(f"unknown device {device!r} (cpu or cuda)")
    return device


# ---- the loop ---------------------------------------------------------------------------------


def train(
    train_samples: list[Sample],
    val_samples: list[Sample],
    config: TrainConfig,
    checkpoint: str | os.PathLike | None = None,
    resume: bool = False,
    progress: Callable[..., None] | None = None,
    on_epoch: Callable[[dict[str, float]], None] | None = None,
    max_steps: int | None = None,
    init: str | os.PathLike | None = None,
) -> TrainResult:
    """Train a U-Net; returns the model (eval mode) and its held-out IoU per class.

    Args:
        train_samples, val_samples: working-resolution samples (:func:`synthetic_set`,
            :func:`folder_set`, :func:`split`).
        checkpoint: written after every epoch; with ``resume``, training continues from it.
        progress: called as ``progress(steps done, steps in all, note)`` after each step
            (the note: epoch and running loss).
        max_steps: stop after this many optimisation steps (tests).
        init: start from these weights (fine-tuning; their channel widths win).
    """
    if not train_samples:
        raise TrainingError("no training samples")
    device = _resolve_device(config.device)
    threads = torch.get_num_threads()
    if config.threads:
        torch.set_num_threads(int(config.threads))
    try:
        return _train(
            train_samples,
            val_samples,
            config,
            device,
            checkpoint,
            resume,
            progress,
            on_epoch,
            max_steps,
            init,
        )
    finally:
        torch.set_num_threads(threads)


def _train(
    train_samples: list[Sample],
    val_samples: list[Sample],
    config: TrainConfig,
    device: str,
    checkpoint: str | os.PathLike | None,
    resume: bool,
    progress: Callable[..., None] | None,
    on_epoch: Callable[[dict[str, float]], None] | None,
    max_steps: int | None,
    init: str | os.PathLike | None,
) -> TrainResult:
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    model = _initial_model(config, device, init)
    steps_per_epoch = max(1, math.ceil(len(train_samples) / config.batch_size))
    total = steps_per_epoch * config.epochs
    if max_steps is not None:
        total = min(total, int(max_steps))
    run = _Run.start(model, config, device, total)
    start_epoch, history = 0, []
    if resume and checkpoint and Path(checkpoint).is_file():
        start_epoch, history = _resume(checkpoint, config, device, model, run.opt, run.sched)
        rng = np.random.default_rng([config.seed, start_epoch])
    t0 = time.monotonic()
    step = start_epoch * steps_per_epoch
    model.train()
    for epoch in range(start_epoch, config.epochs):
        order = rng.permutation(len(train_samples))
        batches = (
            order[b * config.batch_size : (b + 1) * config.batch_size]
            for b in range(min(steps_per_epoch, max(total - step, 0)))
        )
        running, n = 0.0, 0
        for idx in batches:
            running += run.step([train_samples[i] for i in idx], rng)
            step += 1
            n += 1
            if progress:
                progress(step, total, f"epoch {epoch + 1}/{config.epochs} loss {running / n:.3f}")
        entry = {"epoch": epoch + 1, "loss": running / max(n, 1), "steps": step}
        history.append(entry)
        if checkpoint:
            _save_checkpoint(checkpoint, model, run.opt, run.sched, epoch, history, config)
        if on_epoch:
            on_epoch(entry)
        if step >= total:
            break
    model.eval()
    return TrainResult(
        model=model,
        iou=score(model, val_samples, device) if val_samples else {},
        history=history,
        train_samples=len(train_samples),
        val_samples=len(val_samples),
        seconds=time.monotonic() - t0,
    )


def _initial_model(config: TrainConfig, device: str, init: str | os.PathLike | None) -> UNet:
    """A fresh U-Net of ``config.widths``, or the weights ``init`` (whose widths win: they are
    written into ``config``), in training mode."""
    if init is not None:
        model, _ = load_weights(init, device)
        config.widths = model.widths
        model.train()
        return model
    return UNet(tuple(config.widths)).to(device).to(memory_format=torch.channels_last)


@dataclass
class _Run:
    """The model with its optimiser, learning-rate schedule and class weights."""

    model: UNet
    opt: torch.optim.AdamW
    sched: torch.optim.lr_scheduler.OneCycleLR
    weights: torch.Tensor
    crop_px: int
    device: str

    @classmethod
    def start(cls, model: UNet, config: TrainConfig, device: str, total: int) -> _Run:
        """AdamW with a one-cycle schedule over ``total`` steps."""
        opt = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
        sched = torch.optim.lr_scheduler.OneCycleLR(
            opt, max_lr=config.lr, total_steps=max(total, 1), pct_start=0.15
        )
        weights = torch.tensor(config.class_weights, dtype=torch.float32, device=device)
        return cls(model, opt, sched, weights, config.crop_px, device)

    def step(self, samples: Sequence[Sample], rng: np.random.Generator) -> float:
        """One optimisation step on random crops of ``samples``; the batch's loss."""
        x, y = _batch(samples, self.crop_px, rng, self.device)
        loss = loss_fn(self.model(x), y, self.weights)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        self.opt.step()
        self.sched.step()
        return float(loss.detach())


def _save_checkpoint(
    checkpoint: str | os.PathLike,
    model: UNet,
    opt: torch.optim.Optimizer,
    sched: torch.optim.lr_scheduler.LRScheduler,
    epoch: int,
    history: list[dict[str, float]],
    config: TrainConfig,
) -> None:
    """Write what :func:`_resume` reads (tensors and built-in types only: ``weights_only``)."""
    state = {
        "model": model.state_dict(),
        "optimizer": opt.state_dict(),
        "scheduler": sched.state_dict(),
        "epoch": epoch,
        "history": history,
        "config": asdict(config),
    }
    save_weights(checkpoint, state)


def _resume(
    checkpoint: str | os.PathLike,
    config: TrainConfig,
    device: str,
    model: UNet,
    opt: torch.optim.Optimizer,
    sched: torch.optim.lr_scheduler.LRScheduler,
) -> tuple[int, list[dict[str, float]]]:
    """Load a checkpoint into the model, optimizer and schedule; (next epoch, history)."""
    state = read_checkpoint(checkpoint, device)
    saved = state["config"]
    for key in ("epochs", "batch_size", "widths"):
        if key in saved and tuple(np.atleast_1d(saved[key])) != tuple(
            np.atleast_1d(getattr(config, key))
        ):
            raise TrainingError(
                f"checkpoint {checkpoint} was made with {key} {saved[key]}, not "
                f"{getattr(config, key)}: resume with the settings it was started with"
            )
    path = Path(checkpoint)
    _load_state(model, state["model"], path, "model")
    _load_state(opt, state["optimizer"], path, "optimizer")
    _load_state(sched, state["scheduler"], path, "scheduler")
    log.info("resumed from %s at epoch %d", checkpoint, state["epoch"] + 2)
    return state["epoch"] + 1, list(state["history"])


def describe(model: UNet) -> dict[str, Any]:
    return {"widths": list(model.widths), "parameters": count_parameters(model)}
