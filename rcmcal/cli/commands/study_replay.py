"""``rcmcal study --replay SEED``: one sample of a study run again as ``rcmcal calibrate``
(rendered frames), with its report, from the study's own settings or the command line's."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from rcmcal.cli.commands.robot_args import RegisteredRobots
from rcmcal.errors import RcmcalError

if TYPE_CHECKING:
    from rcmcal.study.store import ResultStore
    from rcmcal.study.tolerances import ParameterTolerance


def run_replay(args: argparse.Namespace) -> int:
    """``--replay SEED``: the sample as a normal ``rcmcal calibrate`` run, with its report."""
    from rcmcal.cli.main import main
    from rcmcal.study.store import ResultStore
    from rcmcal.study.tolerances import draw_assembly

    store = ResultStore(args.output)
    out = Path(args.output)
    protocol_file = out / "protocol.yaml"
    if store.exists() and protocol_file.is_file():
        tolerances, loop = _replay_settings_of_study(args, store, protocol_file)
        protocol = ["--protocol", str(protocol_file)]
    else:
        tolerances, loop = _replay_settings_of_args(args)
        protocol = ["--protocol", args.protocol] if args.protocol else []
    assembly = draw_assembly(tolerances, args.replay)
    seed = args.replay
    argv = [
        "calibrate",
        args.robot,
        *protocol,
        "--perturb",
        assembly.perturb_text(),
        "--noise-seed",
        str(seed),
        *loop,
        "-o",
        str(out / f"replay_{seed}.urdf"),
        "--report",
        str(out / f"replay_{seed}.html"),
    ] + (["--json"] if args.json else [])
    if not args.json:
        print(f"replaying sample {seed}: rcmcal {' '.join(argv)}", file=sys.stderr)
    return main(argv)


def _replay_settings_of_study(
    args: argparse.Namespace, store: ResultStore, protocol_file: Path
) -> tuple[list[ParameterTolerance], list[str]]:
    """The tolerances and ``calibrate`` loop flags of the study in ``store``."""
    from rcmcal.study.runner import build_protocol
    from rcmcal.study.tolerances import parse_tolerances

    meta = store.read_meta()
    settings = meta["settings"]
    _, setup = build_protocol(args.robot, str(protocol_file), 0.5, 1.0, RegisteredRobots())
    if setup.model.checksum != meta["urdf_checksum"]:
        raise RcmcalError(f"--replay: {args.output} is a study of robot {meta['robot']}")
    tolerances = parse_tolerances(setup, settings["tolerances"], str(store.meta_path))
    camera, tol = settings["camera"], settings["tolerance"]
    loop = [
        "--method", settings["method"],
        "--tolerance-mm", str(tol["position_mm"]),
        "--tolerance-deg", str(tol["deviation_deg"]),
        "--max-iterations", str(settings["max_iterations"]),
        "--max-step-mm", str(settings["max_step"]["mm"]),
        "--max-step-deg", str(settings["max_step"]["deg"]),
        "--width", str(camera["width"]),
        "--height", str(camera["height"]),
        "--pixel-size-mm", str(camera["pixel_size_mm"]),
        "--segmenter", camera["segmenter"],
    ]  # fmt: skip
    return tolerances, loop


def _replay_settings_of_args(
    args: argparse.Namespace,
) -> tuple[list[ParameterTolerance], list[str]]:
    """The tolerances and ``calibrate`` loop flags of the command line (no study yet)."""
    from rcmcal.study.runner import build_protocol
    from rcmcal.study.tolerances import default_tolerances, load_tolerances

    _, setup = build_protocol(
        args.robot, args.protocol, args.tolerance_mm, args.tolerance_deg, RegisteredRobots()
    )
    tolerances = (
        load_tolerances(setup, args.tolerances) if args.tolerances else default_tolerances(setup)
    )
    loop = [
        "--method", args.method,
        "--tolerance-mm", str(args.tolerance_mm),
        "--tolerance-deg", str(args.tolerance_deg),
        "--max-iterations", str(args.max_iterations),
        "--max-step-mm", str(args.max_step_mm),
        "--max-step-deg", str(args.max_step_deg),
        "--width", str(args.width),
        "--height", str(args.height),
        "--pixel-size-mm", str(args.pixel_size_mm),
        "--segmenter", args.segmenter,
    ]  # fmt: skip
    return tolerances, loop
