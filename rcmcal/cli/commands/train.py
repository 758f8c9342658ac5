"""``rcmcal train``: train the U-Net segmenter on a labelled dataset folder and/or synthetic data.

torch is imported only when training runs (``--write-dataset`` and ``--help`` work without it).
"""

from __future__ import annotations

import argparse
import importlib.util
import shlex
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from rcmcal.cli.commands.argtypes import count, fraction, integer, positive, seed
from rcmcal.cli.output import print_json
from rcmcal.cli.progress import Progress, Tick
from rcmcal.documents import to_json_text
from rcmcal.errors import RcmcalError
from rcmcal.files import atomic_write_text, check_outputs

if TYPE_CHECKING:
    from rcmcal.unet.train_config import TrainResult

INSTALL_HINT = "pip install 'rcmcal[unet]'"
#: IoU below which a warning says the weights are probably not good enough.
IOU_WARNING = 0.9


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train",
        help="train the U-Net segmenter (synthetic frames and/or a labelled dataset folder)",
        description="Train the U-Net segmentation backend. DATASET is a folder with images/ and "
        "labels/ (label PNGs with the images' names: 0 background, 1 needle, 2 shoulder); "
        "--synthetic N adds N rendered frames with domain randomisation. The held-out score is "
        "the IoU per class on images not trained on. Use the result with "
        "RCMCAL_UNET_WEIGHTS=weights.pt rcmcal evaluate ... --segmenter unet.",
    )
    p.add_argument("dataset", metavar="DATASET", nargs="?", help="labelled dataset folder")
    p.add_argument("--synthetic", type=integer(0), default=0, metavar="N", help="synthetic samples")
    p.add_argument(
        "--held-out",
        type=count,
        default=None,
        metavar="N",
        help="synthetic held-out samples, drawn from another seed (default N/10, at least 50); "
        "with DATASET the held-out images are --val-fraction of it",
    )
    p.add_argument(
        "--val-fraction", type=fraction, default=0.1, help="share of DATASET held out (0.1)"
    )
    p.add_argument("--epochs", type=count, default=20, help="passes over the data (20)")
    p.add_argument("--batch-size", type=count, default=16, help="crops per step (16)")
    p.add_argument(
        "--crop", type=integer(16, 4096), default=128, help="training crop size, px (128)"
    )
    p.add_argument("--lr", type=positive, default=4e-3, help="peak learning rate (4e-3)")
    p.add_argument(
        "--widths", default="8,16,32,64", help="U-Net channels per level (8,16,32,64: ~120k)"
    )
    p.add_argument("--device", default="cpu", help="cpu or cuda (cpu)")
    p.add_argument("--threads", type=integer(1, 1024), default=None, help="CPU threads for torch")
    p.add_argument("--seed", type=seed, default=0, help="seed of data, split and training (0)")
    p.add_argument("-o", "--output", default="unet.pt", metavar="WEIGHTS.pt", help="(unet.pt)")
    p.add_argument(
        "--checkpoint",
        metavar="PATH",
        help="checkpoint written after every epoch (default WEIGHTS.pt.ckpt)",
    )
    p.add_argument("--resume", action="store_true", help="continue from the checkpoint")
    p.add_argument(
        "--init",
        metavar="WEIGHTS.pt",
        help="start from these weights ('shipped': the shipped ones), e.g. to fine-tune them "
        "on a lab's images",
    )
    p.add_argument(
        "--write-dataset",
        metavar="DIR",
        help="only write the --synthetic samples as a dataset folder (no training, no torch)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=run_train)


def _command_line(args: argparse.Namespace) -> str:
    parts = ["rcmcal", "train"]
    if args.dataset:
        parts.append(args.dataset)
    if args.synthetic:
        parts += ["--synthetic", str(args.synthetic)]
    if args.held_out is not None:
        parts += ["--held-out", str(args.held_out)]
    for flag, value, default in (
        ("--epochs", args.epochs, 20),
        ("--batch-size", args.batch_size, 16),
        ("--crop", args.crop, 128),
        ("--lr", args.lr, 4e-3),
        ("--widths", args.widths, "8,16,32,64"),
        ("--device", args.device, "cpu"),
        ("--threads", args.threads, None),
    ):
        if value != default:
            parts += [flag, str(value)]
    if args.init:
        parts += ["--init", args.init]
    parts += ["--seed", str(args.seed), "-o", args.output]
    return " ".join(shlex.quote(p) for p in parts)


def _progress(args: argparse.Namespace, label: str) -> Tick:
    """The bar ``label`` of images or steps (quiet under ``--json`` or off a terminal)."""
    return Progress.of(args).counter(label, "image" if label != "train" else "step")


def _check_args(args: argparse.Namespace) -> tuple[int, ...]:
    if not args.dataset and args.synthetic <= 0:
        raise RcmcalError("give a DATASET folder or --synthetic N (or both)")
    if args.synthetic < 0 or (args.held_out is not None and args.held_out < 1):
        raise RcmcalError("--synthetic and --held-out must be positive counts")
    if args.epochs < 1 or args.batch_size < 1 or args.crop < 16 or args.crop % 8:
        raise RcmcalError("--epochs and --batch-size >= 1; --crop a multiple of 8, at least 16")
    if not 0 < args.val_fraction < 1:
        raise RcmcalError(f"--val-fraction must be within (0, 1), got {args.val_fraction}")
    if not args.lr > 0:
        raise RcmcalError(f"--lr must be positive, got {args.lr}")
    try:
        widths = tuple(int(w) for w in args.widths.split(","))
    except ValueError:
        widths = ()
    if len(widths) < 2 or min(widths) < 1:
        raise RcmcalError(f"--widths must be two or more positive integers, got {args.widths!r}")
    return widths


def run_train(args: argparse.Namespace) -> int:
    widths = _check_args(args)
    if args.write_dataset:
        return _write_dataset(args)
    if importlib.util.find_spec("torch") is None:
        raise RcmcalError(f"rcmcal train needs torch, which is not installed; {INSTALL_HINT}")
    from rcmcal.unet import data as unet_data
    from rcmcal.unet.train_config import TrainConfig
    from rcmcal.unet.training import resolve_device, train
    from rcmcal.unet.weights import read_checkpoint, save_weights, weights_document

    checkpoint = args.checkpoint or f"{args.output}.ckpt"
    check_outputs([args.output, f"{args.output}.json", checkpoint], [args.dataset])
    init = _init_weights(args.init)
    if args.resume and Path(checkpoint).is_file():
        read_checkpoint(checkpoint)  # tensors only, checked before any rendering
    if args.dataset:
        unet_data.list_dataset(args.dataset)  # precise errors before any rendering
    config = TrainConfig(
        epochs=args.epochs,
        batch_size=args.batch_size,
        crop_px=args.crop,
        lr=args.lr,
        widths=widths,
        device=args.device,
        seed=args.seed,
        val_fraction=args.val_fraction,
        threads=args.threads,
    )
    resolve_device(args.device)
    train_set, val_set, sources = _samples(args)
    result = train(
        train_set,
        val_set,
        config,
        checkpoint=checkpoint,
        resume=args.resume,
        progress=_progress(args, "train"),
        init=init,
    )
    meta = _meta(args, result, sources, init)
    out = save_weights(args.output, weights_document(result.model, config, meta))
    atomic_write_text(f"{out}.json", to_json_text(meta))
    _report(args, result, meta, out, checkpoint)
    return 0


def _write_dataset(args: argparse.Namespace) -> int:
    """``--write-dataset DIR``: render the synthetic samples as a dataset folder, no torch."""
    from rcmcal.unet.data import write_dataset

    if args.synthetic <= 0:
        raise RcmcalError("--write-dataset needs --synthetic N")
    root = write_dataset(
        args.write_dataset, args.synthetic, seed=args.seed, progress=_progress(args, "render")
    )
    doc = {"dataset": str(root), "samples": args.synthetic, "seed": args.seed}
    if args.json:
        doc["provenance"] = _provenance(args)
        print_json(doc)
    else:
        print(f"wrote {args.synthetic} images and labels to {root}")
    return 0


def _init_weights(init: str | None) -> Path | str | None:
    """The ``--init`` weights, read once here (tensors only) so a bad file stops at once."""
    if not init:
        return None
    from rcmcal.unet.inference import shipped_weights
    from rcmcal.unet.weights import load_weights

    path = shipped_weights() if init == "shipped" else init
    load_weights(path)
    return path


def _samples(args: argparse.Namespace) -> tuple[list, list, list[str]]:
    """(training samples, held-out samples, where they come from) of the dataset and the
    synthetic frames."""
    from rcmcal.unet.train_config import HELD_OUT_SEED_OFFSET
    from rcmcal.unet.training_data import folder_set, split

    train_set: list = []
    val_set: list = []
    sources = []
    if args.dataset:
        lab = folder_set(args.dataset)
        tr, val_set = split(lab, args.val_fraction, args.seed)
        train_set += tr
        sources.append(f"{args.dataset} ({len(lab)} images, {len(val_set)} held out)")
    if args.synthetic:
        train_set += _synthetic(args.synthetic, args.seed, _progress(args, "render"))
        sources.append(f"synthetic {args.synthetic} (seed {args.seed})")
        if not args.dataset:
            n_val = args.held_out if args.held_out is not None else max(50, args.synthetic // 10)
            val_seed = args.seed + HELD_OUT_SEED_OFFSET
            val_set = _synthetic(n_val, val_seed, _progress(args, "held-out"))
            sources.append(f"held out: synthetic {n_val} (seed {val_seed})")
    return train_set, val_set, sources


def _meta(
    args: argparse.Namespace, result: TrainResult, sources: list[str], init: Path | str | None
) -> dict:
    """What the weights' JSON sidecar records: command, data, scores, timing."""
    from rcmcal.unet.training import describe

    return {
        "command": _command_line(args),
        "seed": args.seed,
        "data": sources,
        "init": str(init) if init else None,
        "train_samples": result.train_samples,
        "held_out_samples": result.val_samples,
        "held_out_iou": {k: round(v, 4) for k, v in result.iou.items()},
        "epochs": args.epochs,
        "train_seconds": round(result.seconds, 1),
        "device": args.device,
        "torch": str(__import__("torch").__version__),
        **describe(result.model),
        "final_loss": round(result.history[-1]["loss"], 4) if result.history else None,
    }


def _provenance(args: argparse.Namespace) -> dict:
    """Synthetic data is a simulation; frames from a folder are what a real camera gave, as
    far as rcmcal can know (``offline_provenance``'s rule)."""
    from rcmcal.cli.commands.history_args import offline_provenance

    mode = "simulation" if getattr(args, "synthetic", 0) else "hardware"
    return offline_provenance(args, [], [], {"seed": getattr(args, "seed", None)}, mode=mode)


def _report(
    args: argparse.Namespace, result: TrainResult, meta: dict, out: Path, checkpoint: str
) -> None:
    doc = {"output": str(out), "checkpoint": checkpoint, **meta}
    if args.json:
        doc["provenance"] = _provenance(args)
        print_json(doc)
    else:
        print(f"wrote {out} ({meta['parameters']} parameters, {result.seconds:.0f} s)")
        print(
            "held-out IoU  "
            + ", ".join(f"{k} {v:.3f}" for k, v in result.iou.items())
            + f"  ({result.val_samples} images)"
        )
    low = [k for k, v in result.iou.items() if v < IOU_WARNING]
    if low:
        print(
            f"warning: held-out IoU below {IOU_WARNING} for {', '.join(low)}: train longer "
            "or on more data",
            file=sys.stderr,
        )


def _synthetic(n: int, seed: int, tick: Tick) -> list:
    from rcmcal.unet.data import prepare, synthetic_samples
    from rcmcal.unet.training_data import Sample

    out = []
    for i, (image, labels) in enumerate(synthetic_samples(n, seed)):
        small, lab, _ = prepare(image, labels)
        out.append(Sample(small.astype("float16"), lab, f"synthetic-{seed}-{i}"))
        tick(i + 1, n)
    return out
