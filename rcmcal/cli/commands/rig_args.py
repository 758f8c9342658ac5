"""The rig flags of ``rcmcal calibrate``: robot driver, a camera per plane, their options.

``--rig FILE`` gives all of it at once (:mod:`rcmcal.drivers.rig`); the flags override the file.
Without any of them the simulator runs: the ``sim`` robot (``--perturb``, ``--assembly-seed``)
watched by ``sim`` cameras (``--noise-seed``, ``--width``, ``--height``, ``--pixel-size-mm``);
those flags are options of the sim drivers and nothing else (one line, exit 2, when no sim
driver runs to take them). ``--driver NAME`` is the short form of ``--robot-driver NAME``.
``--dry-run`` swaps the robot for the PyBullet physics dry run and the cameras for simulated
ones, keeping everything else (protocol, planes, tolerance, method, joint limits), so a rig's
calibration is rehearsed before it moves: on an imperfect instrument assembly (its seed
``--assembly-seed``, 0 unless given) unless ``--perfect``; ``--package-path`` finds the
description's meshes. ``--joint-limits FILE`` (a MoveIt-style ``joint_limits.yaml``,
:mod:`rcmcal.robot.limits`) adds acceleration limits to the URDF's velocity limits, for every
robot driver, the dry run included. ``--tracker-driver NAME`` (with ``--tracker-option K=V``
and ``--tool tool.yaml``, or the rig file's ``tracker:``) measures with an optical tracker
instead of the cameras.
"""

from __future__ import annotations

import argparse
import difflib
import os
from dataclasses import replace

from rcmcal.cli.commands.argtypes import integer, plugin_name, positive
from rcmcal.cli.commands.robot_args import add_package_path_argument
from rcmcal.cli.commands.seeds import add_seed_arguments
from rcmcal.drivers.options import split_plane_option
from rcmcal.drivers.rig import CameraChoice, Rig, RobotChoice, TrackerChoice
from rcmcal.errors import RcmcalError

SIM = "sim"
DRY_RUN_ROBOT = "pybullet"


def add_rig_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("rig (robot driver and cameras; default: the simulator)")
    group.add_argument("--rig", metavar="RIG.yaml", help="robot driver, cameras and settings")
    group.add_argument(
        "--robot-driver",
        "--driver",
        metavar="NAME",
        type=plugin_name,
        help="robot driver (`rcmcal plugins`; default: the rig's, or sim)",
    )
    group.add_argument(
        "--robot-option", action="append", default=[], metavar="K=V", help="robot driver option"
    )
    group.add_argument(
        "--joint-limits",
        metavar="FILE",
        help="MoveIt-style joint_limits.yaml: acceleration limits (rad/s^2, m/s^2), tighter "
        "velocity limits; maneuvers are slowed to fit, anything beyond them refused",
    )
    group.add_argument(
        "--camera-driver", metavar="NAME", type=plugin_name, help="camera driver for every plane"
    )
    group.add_argument(
        "--camera-option",
        action="append",
        default=[],
        metavar="[PLANE:]K=V",
        help="camera driver option, for one plane or (without PLANE:) for all",
    )
    group.add_argument(
        "--camera",
        action="append",
        default=[],
        metavar="PLANE=CAMERA.yaml",
        help="camera file of a plane (camera-calibrate's output)",
    )
    group.add_argument(
        "--dry-run",
        action="store_true",
        help="rehearse: the PyBullet robot and simulated cameras instead of the rig's drivers; "
        "the rehearsed robot has a random instrument assembly (--assembly-seed, 0 unless given)",
    )
    group.add_argument(
        "--perfect",
        action="store_true",
        help="dry run: rehearse the nominal robot (no assembly errors, so no update is tried)",
    )
    add_package_path_argument(
        group,
        "folder holding ROS packages: the description's meshes (package://) for the dry "
        "run, $(find PKG) of a xacro ROBOT (repeatable; a mesh found nowhere is left out)",
    )
    _add_tracker_arguments(parser)
    _add_sim_arguments(parser)


def _add_tracker_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("an optical tracker instead of the cameras")
    group.add_argument(
        "--tracker-driver",
        metavar="NAME",
        type=plugin_name,
        help="tracker driver (`rcmcal plugins`: sim, ndi, ...)",
    )
    group.add_argument(
        "--tracker-option", action="append", default=[], metavar="K=V", help="tracker option"
    )
    group.add_argument(
        "--tool", metavar="TOOL.yaml", help="the needle in the marker frame (`rcmcal pivot -o`)"
    )


def tracker_choice(args: argparse.Namespace, rig: Rig | None) -> TrackerChoice | None:
    """The tracker from the rig file and the flags (None: the cameras measure)."""
    from rcmcal.drivers.options import split_option

    base = rig.tracker if rig else None
    if args.tracker_driver is not None and (base is None or args.tracker_driver != base.driver):
        base = TrackerChoice(args.tracker_driver, {}, base.tool_file if base else None)
    if base is None:
        if args.tracker_option or args.tool:
            raise RcmcalError("--tracker-option and --tool need a tracker: give --tracker-driver")
        return None
    options = dict(base.options)
    options.update(split_option(text, "--tracker-option") for text in args.tracker_option)
    return replace(base, options=options, tool_file=args.tool or base.tool_file)


def _add_sim_arguments(parser: argparse.ArgumentParser) -> None:
    from rcmcal.sim.maneuver_frames import MAX_IMAGE_SIZE, MIN_IMAGE_SIZE
    from rcmcal.sim.scene import CAMERA_HEIGHT, CAMERA_PIXEL_SIZE_MM, CAMERA_WIDTH

    size = integer(MIN_IMAGE_SIZE, MAX_IMAGE_SIZE)
    sim = parser.add_argument_group("the simulator (options of the sim robot and sim cameras)")
    sim.add_argument("--perturb", help="sim robot: physical errors NAME=VALUE,... (mm or deg)")
    add_seed_arguments(
        sim,
        "sim robot and dry run: the physical robot's random instrument assembly (0)",
        "sim cameras: image noise and lighting (0)",
    )
    sim.add_argument("--width", type=size, help=f"sim cameras: image width ({CAMERA_WIDTH})")
    sim.add_argument("--height", type=size, help=f"sim cameras: image height ({CAMERA_HEIGHT})")
    sim.add_argument(
        "--pixel-size-mm",
        type=positive,
        help=f"sim cameras: mm per pixel ({CAMERA_PIXEL_SIZE_MM:g})",
    )


def rig_choices(
    args: argparse.Namespace, rig: Rig | None, planes: list[str]
) -> tuple[RobotChoice, dict[str, CameraChoice]]:
    """The robot driver and the camera of every plane, from the rig file and the flags.

    The simulator shorthands (``--perturb``, ``--assembly-seed``, ``--noise-seed``,
    ``--width``, ``--height``, ``--pixel-size-mm``) become options of the ``sim`` drivers
    (``--assembly-seed``, ``--perfect`` and ``--package-path`` of the dry run); one that no
    driver of the rig takes is refused. The joint limits (``--joint-limits``, else
    the rig's) stay with the robot whichever driver runs it.
    """
    from rcmcal.drivers.options import split_option

    robot = rig.robot if rig and rig.robot else RobotChoice(SIM)
    limits = args.joint_limits or robot.joint_limits
    if args.dry_run:
        robot = RobotChoice(DRY_RUN_ROBOT)
    elif args.robot_driver is not None and args.robot_driver != robot.driver:
        robot = RobotChoice(args.robot_driver)
    robot = replace(robot, joint_limits=limits)
    robot_options = dict(robot.options)
    robot_options.update(_sim_robot_options(args, robot.driver))
    robot_options.update(split_option(text, "--robot-option") for text in args.robot_option)
    robot = replace(robot, options=robot_options)

    cameras = _camera_choices(args, rig, planes)
    _check_sim_flags(args, robot.driver, {c.driver for c in cameras.values()})
    return robot, cameras


def _check_sim_flags(args: argparse.Namespace, robot: str, cameras: set[str]) -> None:
    """Refuse a simulator flag that no driver of the rig takes (it would be ignored)."""
    takers = {
        "--perturb": (args.perturb, robot == SIM),
        "--assembly-seed": (args.assembly_seed, robot in (SIM, DRY_RUN_ROBOT)),
        "--noise-seed": (args.noise_seed, SIM in cameras),
        "--perfect": (args.perfect or None, robot == DRY_RUN_ROBOT),
        "--width": (args.width, SIM in cameras),
        "--height": (args.height, SIM in cameras),
        "--pixel-size-mm": (args.pixel_size_mm, SIM in cameras),
    }
    for flag, (value, taken) in takers.items():
        if value is not None and not taken:
            raise RcmcalError(
                f"{flag} is an option of the simulator, and no sim driver runs (robot driver "
                f"{robot}, cameras {', '.join(sorted(cameras))}); use --robot-option or "
                "--camera-option for these drivers"
            )


def _camera_choices(
    args: argparse.Namespace, rig: Rig | None, planes: list[str]
) -> dict[str, CameraChoice]:
    """The camera of every plane. Exact: a camera for a plane the robot lacks is refused, and
    when the rig or ``--camera-driver`` names a real camera every plane must have one (only the
    dry run, which asks for simulation, fills planes with simulated cameras)."""
    given = dict(rig.cameras) if rig else {}
    source = rig.source if rig else ""
    for plane in given:
        _check_plane(plane, planes, f"{source}: cameras.{plane}")
    real = [p for p, c in given.items() if c.driver != SIM]
    if args.camera_driver and args.camera_driver != SIM:
        real = planes
    missing = [p for p in planes if p not in given]
    if real and missing and not args.camera_driver and not args.dry_run:
        raise RcmcalError(
            f"{source}: plane {missing[0]} has no camera, while plane {real[0]} is measured by "
            f"a {given[real[0]].driver} camera; give every plane a camera "
            f"(planes: {', '.join(planes)}), none would be simulated"
        )
    cameras = {}
    for plane in planes:
        base = given.get(plane) or CameraChoice(SIM)
        if args.dry_run:
            base = CameraChoice(SIM)
        elif args.camera_driver and args.camera_driver != base.driver:
            base = CameraChoice(args.camera_driver, {}, base.camera_file)
        cameras[plane] = replace(
            base, options={**base.options, **_sim_camera_options(args, base.driver)}
        )
    for text in args.camera_option:
        plane, key, value = split_plane_option(text, "--camera-option")
        for name in [plane] if plane else planes:
            _check_plane(name, planes, f"--camera-option {text!r}")
            cameras[name] = replace(cameras[name], options={**cameras[name].options, key: value})
    for text in args.camera:
        plane, sep, path = text.partition("=")
        if not sep:
            raise RcmcalError(
                f"--camera {text!r}: give PLANE=CAMERA.yaml with PLANE one of {', '.join(planes)}"
            )
        _check_plane(plane, planes, f"--camera {text!r}")
        cameras[plane] = replace(cameras[plane], camera_file=path)
    return cameras


def _check_plane(plane: str, planes: list[str], where: str) -> None:
    """Refuse a plane the robot does not have, with a did-you-mean."""
    if plane in planes:
        return
    swapped = [p for p in planes if sorted(p) == sorted(plane)]  # zx for xz
    close = swapped or difflib.get_close_matches(plane, planes, n=1)
    hint = f"; did you mean {close[0]}?" if close else ""
    raise RcmcalError(
        f"{where}: the robot has no plane {plane!r} (planes: {', '.join(planes)}){hint}"
    )


def _sim_robot_options(args: argparse.Namespace, driver: str) -> dict[str, str | int]:
    """The simulator and dry-run flags that are options of the robot ``driver``."""
    if args.perfect and args.assembly_seed is not None:
        raise RcmcalError("give --perfect (the nominal robot) or --assembly-seed N, not both")
    options: dict[str, str | int] = {}
    if driver in (SIM, DRY_RUN_ROBOT) and args.assembly_seed is not None:
        options["seed"] = args.assembly_seed
    if driver == SIM and args.perturb:
        options["perturb"] = args.perturb
    if driver == DRY_RUN_ROBOT and args.perfect:
        options["perfect"] = "true"
    if driver == DRY_RUN_ROBOT and args.package_path:
        options["package_path"] = os.pathsep.join(args.package_path)
    return options


def _sim_camera_options(args: argparse.Namespace, driver: str) -> dict[str, int | float]:
    if driver != SIM:
        return {}
    given = {
        "width": args.width,
        "height": args.height,
        "pixel_size_mm": args.pixel_size_mm,
        "look_seed": args.noise_seed,
    }
    return {option: value for option, value in given.items() if value is not None}
