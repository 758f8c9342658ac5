"""``rcmcal protocol``'s ``prediction``: each plane's uncertainty predicted before moving, and
the frames and sweep that reach ``--target-uncertainty-mm`` within the robot's limits.

The measurement is a camera's (``--pixel-size-mm``, ``--line-noise-px``) unless a tracker is
named: ``--tracker-noise-mm`` (with ``--tracker-noise-deg``, ``--tracker-poses-per-frame``),
or a rig file's ``tracker:`` (its options ``noise_mm``, ``noise_deg``, ``oversample``,
``drop_fraction``; a tracker whose noise it does not state gets the sim tracker's figures and
a note). The tool file (``--tool``, or the rig's) gives the marker's lever to the RCM and,
when ``rcmcal pivot -o`` wrote it, the tip's sigma; without one the marker is taken where the
sim tracker mounts it. The joint limits are the URDF's, tightened by ``--joint-limits`` (or
the rig's ``robot.joint_limits``). Each candidate sweep is the maneuver the robot would run
(:meth:`~rcmcal.robot.rcm.RcmController.maneuver`): refused when a sample leaves the joint
limits, when a joint would need to run slower than the protocol's period per pivot allows
(its velocity or acceleration limit), or when :func:`~rcmcal.robot.rcm.check_trajectory`
refuses it (jumps between samples). Units: mm and degrees.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from rcmcal.cli.commands.argtypes import count, positive


def add_prediction_arguments(parser: argparse.ArgumentParser) -> None:
    from rcmcal.uncertainty.face_size import DEFAULT_BLUR_PX
    from rcmcal.uncertainty.predict import DEFAULT_LINE_NOISE_PX

    group = parser.add_argument_group("the predicted uncertainty (before moving)")
    group.add_argument(
        "--pixel-size-mm",
        type=positive,
        default=0.016,
        help="the rig's mm per pixel at the needle, for the predicted uncertainty (0.016)",
    )
    group.add_argument(
        "--line-noise-px",
        type=positive,
        default=DEFAULT_LINE_NOISE_PX,
        help="the rig's per-frame scatter of the needle's centre line, px (an evaluate's "
        f"line_residual_rms_mm over the pixel size; default {DEFAULT_LINE_NOISE_PX:g})",
    )
    group.add_argument(
        "--hub-face-diameter-mm",
        type=positive,
        help="the hub's flat front face across, mm: a face too small at this pixel size for "
        "rows clear of the blur widens the shoulder's term as the measurement will (a 23G "
        "needle; unset: a face large enough)",
    )
    group.add_argument(
        "--blur-px",
        type=positive,
        default=DEFAULT_BLUR_PX,
        help=f"the rig's edge blur (Gaussian sigma, px; {DEFAULT_BLUR_PX:g}), with "
        "--hub-face-diameter-mm",
    )
    group.add_argument(
        "--target-uncertainty-mm",
        type=positive,
        help="the wanted u of the RCM distance: the frames and sweep amplitude per plane that "
        "reach it within the joint and velocity limits, or why none can",
    )
    group.add_argument(
        "--tracker-noise-mm",
        type=positive,
        help="predict a tracker instead of a camera: its 3-D RMS position noise, mm",
    )
    group.add_argument(
        "--tracker-noise-deg",
        type=float,
        help="the tracker's 3-D RMS orientation noise, deg (0 unless the rig states it)",
    )
    group.add_argument(
        "--tracker-poses-per-frame", type=count, help="tracked poses per maneuver sample (1)"
    )
    group.add_argument("--tool", metavar="TOOL.yaml", help="the tool file (rcmcal pivot -o)")
    group.add_argument(
        "--rig", metavar="RIG.yaml", help="the rig file: its tracker, tool and joint limits"
    )
    group.add_argument(
        "--joint-limits",
        metavar="FILE",
        help="MoveIt-style joint_limits.yaml: tighter velocity and acceleration limits",
    )


def prediction(args: argparse.Namespace, protocol: Any, setup: Any) -> dict[str, Any]:
    """The ``prediction`` document (see the module docstring and docs/calibration.md)."""
    from rcmcal.geometry.pivot import pivot_angles

    m = protocol.maneuver
    frames = m.samples_per_cycle * m.repetitions + 1
    shoulder_to_rcm = setup.needle_length_m * 1e3 - protocol.rcm_distance_mm
    angles = pivot_angles(math.radians(m.amplitude_deg), m.repetitions, m.samples_per_cycle)[1]
    sweep_rms = math.sqrt(float((angles**2).mean())) / math.radians(m.amplitude_deg)
    rig = _rig(args)
    predict, source = _predictor(args, rig, protocol, shoulder_to_rcm, sweep_rms)
    budget = predict(frames, m.amplitude_deg)
    doc: dict[str, Any] = {
        "source": source.pop("source"),
        "frames": frames,
        "repetitions": m.repetitions,
        "samples_per_cycle": m.samples_per_cycle,
        "amplitude_deg": m.amplitude_deg,
        "sweep_rms": sweep_rms,
        **source,
        "uncertainty": budget.as_dict(),
    }
    if args.target_uncertainty_mm is not None:
        doc["target"] = _target(args, rig, protocol, setup, predict)
    return doc


def _face_size(args: argparse.Namespace) -> Any:
    """The needle and hub face the camera will see (``--hub-face-diameter-mm``), or None."""
    if args.hub_face_diameter_mm is None:
        return None
    from rcmcal.uncertainty.face_size import FaceSize
    from rcmcal.units import NEEDLE_DIAMETER_MM

    if args.hub_face_diameter_mm <= NEEDLE_DIAMETER_MM:
        from rcmcal.errors import RcmcalError

        raise RcmcalError(
            f"--hub-face-diameter-mm {args.hub_face_diameter_mm:g}: the hub's face must be "
            f"wider than the needle ({NEEDLE_DIAMETER_MM:g} mm)"
        )
    return FaceSize(NEEDLE_DIAMETER_MM, args.hub_face_diameter_mm, args.blur_px)


def _rig(args: argparse.Namespace) -> Any:
    if not args.rig:
        return None
    from rcmcal.drivers.rig import load_rig

    return load_rig(args.rig)


def _predictor(
    args: argparse.Namespace, rig: Any, protocol: Any, shoulder_to_rcm: float, sweep_rms: float
) -> tuple[Any, dict[str, Any]]:
    """``predict(frames, amplitude_deg)`` and what the document says of the source."""
    from rcmcal.uncertainty.predict import predict_camera, predict_tracker

    tracker = rig.tracker if rig is not None else None
    if args.tracker_noise_mm is None and tracker is None:
        given = [
            flag
            for flag, value in (
                ("--tool", args.tool),
                ("--tracker-noise-deg", args.tracker_noise_deg),
                ("--tracker-poses-per-frame", args.tracker_poses_per_frame),
            )
            if value is not None
        ]
        if given:
            from rcmcal.errors import RcmcalError

            raise RcmcalError(
                f"{', '.join(given)}: a tracker's; give --tracker-noise-mm (or a rig with a "
                "tracker) to predict a tracker"
            )

        face = _face_size(args)

        def camera(frames: int, amplitude: float) -> Any:
            return predict_camera(
                args.pixel_size_mm,
                frames,
                amplitude,
                shoulder_to_rcm,
                args.line_noise_px,
                sweep_rms=sweep_rms,
                face=face,
            )

        faces = {} if face is None else {"hub_face_diameter_mm": face.face_diameter_mm,
                                         "blur_px": face.blur_px}  # fmt: skip
        return camera, {
            "source": "camera",
            "pixel_size_mm": args.pixel_size_mm,
            "line_noise_px": args.line_noise_px,
            **faces,
        }
    t = _tracker_settings(args, tracker, protocol.rcm_distance_mm)

    def tracked(frames: int, amplitude: float) -> Any:
        poses = max(2, int(frames * t["poses_per_frame"] * (1.0 - t["drop_fraction"])))
        return predict_tracker(
            t["noise_mm"],
            t["noise_deg"],
            t["lever_mm"],
            poses,
            amplitude,
            shoulder_to_rcm,
            t["tip_sigma_mm"],
            sweep_rms,
        )

    return tracked, {"source": "tracker", "tracker": t}


def _tracker_settings(args: argparse.Namespace, tracker: Any, rcm_distance_mm: float) -> dict:
    """The tracker's noise, poses per sample, lever and tip sigma, each from the flags, else
    the rig, else the stated defaults (with a note)."""
    from rcmcal.sim.tracker import DEFAULT_NOISE_DEG, DEFAULT_NOISE_MM, MARKER_BACK_MM

    options = dict(tracker.options) if tracker is not None else {}
    notes = []
    noise_mm = args.tracker_noise_mm
    if noise_mm is None:
        noise_mm = _option(options, "noise_mm")
    if noise_mm is None:
        noise_mm = DEFAULT_NOISE_MM
        notes.append(
            f"the rig's tracker states no noise_mm: {DEFAULT_NOISE_MM:g} mm assumed (the sim "
            "tracker's); give --tracker-noise-mm"
        )
    noise_deg = args.tracker_noise_deg
    if noise_deg is None:
        noise_deg = _option(options, "noise_deg")
    if noise_deg is None:
        noise_deg = DEFAULT_NOISE_DEG if tracker is not None else 0.0
    if not (math.isfinite(noise_deg) and noise_deg >= 0):
        from rcmcal.errors import ArgumentError

        raise ArgumentError("--tracker-noise-deg", f"{noise_deg} is not a number >= 0")
    per_frame = args.tracker_poses_per_frame or _option(options, "oversample") or 1
    drop = _option(options, "drop_fraction") or 0.0
    tool_file = args.tool or (tracker.tool_file if tracker is not None else None)
    lever, tip_sigma = float(MARKER_BACK_MM) - rcm_distance_mm, None
    if tool_file:
        lever, tip_sigma = _tool_lever(tool_file, rcm_distance_mm)
    else:
        notes.append(
            f"no tool file: the marker taken {MARKER_BACK_MM:g} mm behind the tip (the sim "
            "tracker's mount)"
        )
    return {
        "noise_mm": float(noise_mm),
        "noise_deg": float(noise_deg),
        "poses_per_frame": int(per_frame),
        "drop_fraction": float(drop),
        "lever_mm": abs(lever),
        "tip_sigma_mm": tip_sigma,
        "tool": tool_file,
        "notes": notes,
    }


def _option(options: dict, name: str) -> float | None:
    value = options.get(name)
    if value is None:
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        from rcmcal.errors import RcmcalError

        raise RcmcalError(f"the rig's tracker option {name}: {value!r} is not a number") from None
    if not (math.isfinite(number) and number >= 0):
        from rcmcal.errors import RcmcalError

        raise RcmcalError(f"the rig's tracker option {name}: {value!r} is not a number >= 0")
    return number


def _tool_lever(path: str, rcm_distance_mm: float) -> tuple[float, float | None]:
    """The marker's distance (mm) from the RCM along the needle, and the tip's sigma along the
    needle from the file's ``pivot.tip_std_mm`` (None when the file has none)."""
    import numpy as np

    from rcmcal.tracking.tool import load_tool, tip_sigma_along_mm

    tool = load_tool(path)
    axis = np.asarray(tool.axis, float)
    lever = float(np.asarray(tool.tip_mm, float) @ axis) - rcm_distance_mm
    sigma = tip_sigma_along_mm(path, tool)
    return lever, sigma


def _target(args: argparse.Namespace, rig: Any, protocol: Any, setup: Any, predict: Any) -> dict:
    from rcmcal.analysis.protocol_fields import MAX_AMPLITUDE_DEG, MAX_REPETITIONS
    from rcmcal.uncertainty.target import ORDER, choose_sweep

    m = protocol.maneuver
    limits, limits_file = _joint_limits(args, rig, setup)
    planes = {}
    for plane in protocol.planes:
        check = _limit_check(setup, plane.name, m.samples_per_cycle, limits)
        choice = choose_sweep(
            args.target_uncertainty_mm,
            predict,
            lambda r: m.samples_per_cycle * r + 1,
            m.amplitude_deg,
            check,
            MAX_AMPLITUDE_DEG,
            MAX_REPETITIONS,
        )
        planes[plane.name] = choice.as_dict()
    return {
        "u_mm": args.target_uncertainty_mm,
        "reachable": all(p["reachable"] for p in planes.values()),
        "order": ORDER,
        "joint_limits": limits_file,
        "planes": planes,
    }


def _joint_limits(args: argparse.Namespace, rig: Any, setup: Any) -> tuple[Any, str | None]:
    path = args.joint_limits or (rig.robot.joint_limits if rig and rig.robot else None)
    if not path:
        return None, None
    from rcmcal.robot.limits import load_joint_limits

    return load_joint_limits(path).check(setup.model), str(path)


def _limit_check(setup: Any, plane: str, samples_per_cycle: int, limits: Any) -> Any:
    """``problem(amplitude_deg)`` of one plane's maneuver (cached per amplitude)."""
    from rcmcal.errors import ManeuverError
    from rcmcal.geometry.pivot import DEFAULT_PERIOD_S
    from rcmcal.robot.rcm import check_trajectory

    controller = setup.controller()
    normal = setup.plane_spec(plane).normal
    seen: dict[float, str | None] = {}

    def problem(amplitude_deg: float) -> str | None:
        key = round(amplitude_deg, 9)
        if key in seen:
            return seen[key]
        try:
            maneuver = controller.maneuver(
                plane,
                normal,
                amplitude_rad=math.radians(amplitude_deg),
                repetitions=1,  # a repetition revisits the same joint states at the same speeds
                samples_per_cycle=samples_per_cycle,
                joint_limits=limits,
            )
            if maneuver.velocity_stretch > 1.0:
                seen[key] = (
                    f"joint {maneuver.limiting_joint} would exceed its {maneuver.limited_by} "
                    f"limit at the protocol's {DEFAULT_PERIOD_S:g} s per pivot"
                )
            else:
                check_trajectory(
                    setup.model, maneuver.joint_names, maneuver.q, maneuver.times_s, limits
                )
                seen[key] = None
        except ManeuverError as exc:
            seen[key] = str(exc)
        return seen[key]

    return problem


def print_prediction(prediction: dict[str, Any]) -> None:
    """The text lines of the prediction and of the target."""
    u = prediction["uncertainty"]
    print(
        f"\npredicted per plane ({prediction['source']}): u = {u['u_mm']:.4f} mm, "
        f"U = {u['U_mm']:.4f} mm, u = {u['u_deg']:.4f} deg (k = 2) from "
        f"{prediction['frames']} frames at +-{prediction['amplitude_deg']:g} deg"
    )
    for note in (prediction.get("tracker") or {}).get("notes", []):
        print(f"  note: {note}")
    target = prediction.get("target")
    if not target:
        return
    print(f"target u {target['u_mm']:g} mm:")
    for plane, t in target["planes"].items():
        if t["reachable"]:
            print(
                f"  {plane}: +-{t['amplitude_deg']:g} deg x {t['repetitions']} "
                f"({t['frames']} frames): u = {t['u_mm']:.4g} mm, U = {t['U_mm']:.4g} mm"
            )
        else:
            print(f"  {plane}: cannot: {t['reason']}")
