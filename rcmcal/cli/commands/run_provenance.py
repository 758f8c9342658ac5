"""The provenance of a rig run (``calibrate``, ``verify``): its mode, drivers, files, seeds.

The mode: ``rehearsal`` for a dry run, ``simulation`` when the robot driver simulates a hidden
robot (its ``truth()``), else ``hardware``. The devices: the robot driver, each plane's camera
(or the tracker), with a serial where the driver knows one (a ``serial`` attribute once open,
else a ``serial`` option) or a flag gives it (``--robot-serial``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rcmcal.cli.commands.history_args import command_argv
from rcmcal.history.provenance import checksums, device, provenance

if TYPE_CHECKING:
    from rcmcal.calibration.plan import CalibrationPlan
    from rcmcal.cli.commands.rehearsal import Rehearsal


def run_mode(source: Any, rehearsal: Rehearsal | None) -> str:
    """``rehearsal``, ``simulation`` or ``hardware`` (see the module docstring)."""
    if rehearsal is not None:
        return "rehearsal"
    truth = getattr(source, "truth", None)
    return "simulation" if callable(truth) and truth() is not None else "hardware"


def rig_devices(source: Any, robot_serial: str | None = None) -> list[dict[str, Any]]:
    """The robot, each plane's camera, the tracker (see the module docstring)."""
    robot = getattr(source, "robot_driver", None)
    found = [
        device(
            "robot",
            _driver_name(robot),
            getattr(source, "robot_label", ""),
            robot_serial or _serial(robot),
        )
    ]
    tracker = getattr(source, "tracker", None)
    if tracker is not None:
        label = getattr(source, "tracker_label", "")
        found.append(device("tracker", _driver_name(tracker), label, _serial(tracker)))
        return found
    for plane, camera in getattr(source, "plane_cameras", {}).items():
        found.append(
            device(
                f"camera:{plane}",
                _driver_name(camera.driver),
                camera.label,
                _serial(camera.driver),
            )
        )
    return found


def _driver_name(driver: Any) -> str | None:
    return None if driver is None else type(driver).__name__


def _serial(driver: Any) -> str | None:
    serial = getattr(driver, "serial", None)
    return serial if isinstance(serial, str | int) and not isinstance(serial, bool) else None


def rig_seeds(args: argparse.Namespace, mode: str) -> dict[str, Any]:
    """The seeds of a simulated or rehearsed run (the sim drivers' default 0 when unset)."""
    if mode == "hardware":
        return {}
    assembly = args.assembly_seed
    if assembly is None and not args.perturb and not args.perfect:
        assembly = 0
    noise = args.noise_seed if args.noise_seed is not None else 0
    seeds: dict[str, Any] = {"assembly_seed": assembly, "noise_seed": noise}
    if args.perturb:
        seeds["perturb"] = args.perturb
    return seeds


def rig_provenance(
    args: argparse.Namespace,
    plan: CalibrationPlan,
    rehearsal: Rehearsal | None,
    utc: str,
    description: str | None = None,
) -> dict[str, Any]:
    """The provenance document of a ``calibrate`` or ``verify`` run on ``plan``'s rig."""
    source = plan.source
    mode = run_mode(source, rehearsal)
    cameras = {
        plane: camera.camera_file
        for plane, camera in getattr(source, "plane_cameras", {}).items()
        if getattr(source, "tracker", None) is None
    }
    files = checksums(
        description or _description(args, plan),
        args.protocol,
        cameras,
        args.tool or _rig_tool(args),
    )
    devices = rig_devices(source, getattr(args, "robot_serial", None))
    return provenance(command_argv(args), mode, files, devices, rig_seeds(args, mode), utc)


def _description(args: argparse.Namespace, plan: CalibrationPlan) -> str | None:
    """The robot description a run used: ``--urdf``, else ROBOT's file, else the shipped
    URDF of a registered robot."""
    if args.urdf:
        return args.urdf
    if args.robot and Path(args.robot).is_file():
        return args.robot
    return plan.setup.spec.urdf


def _rig_tool(args: argparse.Namespace) -> str | None:
    if not args.rig:
        return None
    from rcmcal.drivers.rig import load_rig

    rig = load_rig(args.rig)
    return rig.tracker.tool_file if rig.tracker else None
