"""U-Net weight files and training checkpoints: written atomically, read with
``weights_only`` (tensors and built-in types only: a crafted pickle cannot run code), their
format, keys and types checked, every refusal one line naming the file."""

from __future__ import annotations

import os
import pickle
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch

from rcmcal.errors import RcmcalError
from rcmcal.unet import CLASS_NAMES
from rcmcal.unet.model import UNet

if TYPE_CHECKING:
    from rcmcal.unet.train_config import TrainConfig


#: Format tag of weight files.
WEIGHTS_FORMAT = "rcmcal-unet"
WEIGHTS_VERSION = 1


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
    load_state(model, doc.get("state_dict"), p)
    return model.to(device).to(memory_format=torch.channels_last).eval(), doc


def load_state(module: Any, state: Any, path: Path, key: str = "state_dict") -> None:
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
