"""Training the U-Net (torch): the loop, its checkpoints and its resumption.

AdamW with a one-cycle learning-rate schedule on random crops of the samples
(:mod:`rcmcal.unet.training_data`), minimising :mod:`rcmcal.unet.scoring`'s loss. A
checkpoint (model, optimiser, schedule, epoch) is written after every epoch
(:mod:`rcmcal.unet.weights`); ``resume`` continues from it. Deterministic for a given seed on
one device and thread count. Settings and result: :mod:`rcmcal.unet.train_config`.
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from rcmcal.unet.model import UNet, count_parameters
from rcmcal.unet.scoring import loss_fn, score
from rcmcal.unet.train_config import TrainConfig, TrainingError, TrainResult
from rcmcal.unet.training_data import Sample, batch
from rcmcal.unet.weights import load_state, load_weights, read_checkpoint, save_weights

log = logging.getLogger(__name__)


def resolve_device(device: str) -> str:
    """``device`` (``cpu``, ``cuda`` or ``cuda:N``), checked: CUDA must be there to be asked for."""
    if device == "cuda" and not torch.cuda.is_available():
        raise TrainingError("--device cuda: no CUDA device (or a CPU-only torch); use --device cpu")
    if device not in ("cpu", "cuda") and not device.startswith("cuda:"):
        raise TrainingError(f"unknown device {device!r} (cpu or cuda)")
    return device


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
    device = resolve_device(config.device)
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
        x, y = batch(samples, self.crop_px, rng, self.device)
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
    load_state(model, state["model"], path, "model")
    load_state(opt, state["optimizer"], path, "optimizer")
    load_state(sched, state["scheduler"], path, "scheduler")
    log.info("resumed from %s at epoch %d", checkpoint, state["epoch"] + 2)
    return state["epoch"] + 1, list(state["history"])


def describe(model: UNet) -> dict[str, Any]:
    return {"widths": list(model.widths), "parameters": count_parameters(model)}
