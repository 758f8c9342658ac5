"""The provenance of a rig run (``calibrate``, ``verify``): its mode, drivers, files, seeds.

The mode: ``rehearsal`` for a dry run, ``simulation`` when the robot driver simulates a hidden
robot (its ``truth()``), else ``hardware``. The devices: the robot driver, each plane's camera
(or the tracker), with a serial where the driver knows one (the contracts' optional ``serial``
of a camera or tracker driver, once open) or a flag gives it (``--robot-serial``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rcmcal.cli.commands.history_args import command_argv
from rcmcal.history.provenance import checksums, device, provenance

if TYPE_CHECKING:
    from rcmcal.calibration.plan import CalibrationPlan
    from rcmcal.calibration.tracked import TrackerMeasurement
    from rcmcal.cli.commands.rehearsal import Rehearsal
    from rcmcal.drivers.rig_session import RigMeasurement


def run_mode(source: RigMeasurement | TrackerMeasurement, rehearsal: Rehearsal | None) -> str:
    """``rehearsal``, ``simulation`` or ``hardware`` (see the module docstring)."""
    if rehearsal is not None:
        return "rehearsal"
    return "simulation" if source.truth() is not None else "hardware"


def rig_devices(
    source: RigMeasurement | TrackerMeasurement, robot_serial: str | None = None
) -> list[dict[str, Any]]:
    """The robot, each plane's camera, the tracker (see the module docstring)."""
    from rcmcal.calibration.tracked import TrackerMeasurement

    robot = source.robot_driver
    found = [device("robot", _driver_name(robot), source.robot_label, robot_serial)]
    if isinstance(source, TrackerMeasurement):
        tracker = source.tracker
        serial = _serial(tracker, "tracker driver")
        found.append(device("tracker", _driver_name(tracker), source.tracker_label, serial))
        return found
    for plane, camera in source.plane_cameras.items():
        serial = _serial(camera.driver, "camera driver")
        found.append(device(f"camera:{plane}", _driver_name(camera.driver), camera.label, serial))
    return found


def _driver_name(driver: Any) -> str | None:
    return None if driver is None else type(driver).__name__


def _serial(driver: Any, kind: str) -> str | None:
    """The driver's ``serial`` (an optional member of the contracts), as text; None if none."""
    from rcmcal.contracts import complete

    if driver is None:
        return None
    serial = complete(driver, kind).serial
    return str(serial) if isinstance(serial, str | int) and not isinstance(serial, bool) else None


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
    from rcmcal.drivers.rig_session import RigMeasurement

    cameras = {}
    if isinstance(source, RigMeasurement):
        cameras = {plane: camera.camera_file for plane, camera in source.plane_cameras.items()}
    files = checksums(
        description or _description(args, plan),
        args.protocol,
        cameras,
        args.tool or _rig_tool(args),
    )
    devices = rig_devices(source, args.robot_serial)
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
