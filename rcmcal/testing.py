"""What plugin authors import in their tests (their plugins import :mod:`rcmcal.plugin`).

::

    import myarm_plugin
    from rcmcal.testing import check_plugin, check_robot_spec, registry_with

    def test_robot_contract():
        registry = registry_with(myarm_plugin)  # only this plugin: no entry points
        check_robot_spec(registry.robot("myarm"))  # raises RobotContractError listing problems

    def test_everything_the_plugin_registers():
        check_plugin(myarm_plugin)  # robots, drivers of every kind, segmenters

:func:`check_robot_spec` is the contract every robot must meet before ``rcmcal protocol`` and
``rcmcal calibrate`` can use it: the URDF loads; the spec fits it
(:func:`rcmcal.robot.spec.spec_problems`, the same validation the YAML loader and
``resolve_robot`` apply: at least 5 movable joints, the tip frame exists, the needle axis is a
direction, the home pose names existing joints and lies within the joint limits, aliases and
instrument parameters name real parameters, the planes are consistent, the RCM distance lies
within the needle); the planes (given or derived) contain the needle; and the pivot maneuver
is reachable within the joint limits in both planes.

:func:`check_plugin` checks everything a plugin registers: each robot (as above), each robot,
camera and tracker driver built from its options' defaults (or ``options={"camera driver NAME":
{...}}``) and
run through one start/stop cycle, each segmenter given a synthetic frame
(:mod:`rcmcal.plugin.checks` says what each cycle checks). Drivers are built for the plugin's
first usable robot, else rcmcal's ``eye5dof``; those that watch a robot get the simulated one.

A robot driver's tests take a robot's setup (:func:`robot_setup`) and one of its maneuvers,
parse options as rcmcal does (:func:`driver_options`), and run the driver through rcmcal's rig
path with simulated cameras (:func:`sim_rig`)::

    import mydriver_plugin
    from rcmcal.testing import robot_setup, sim_rig

    def test_a_plane_is_measured():
        setup = robot_setup("eye5dof")  # what the factory receives as ``setup``
        controller = setup.controller()
        plane = setup.planes(controller)[0]
        maneuver = controller.maneuver(plane.name, plane.normal)
        with sim_rig(setup, mydriver_plugin, "mydriver", {"host": "127.0.0.1"}) as rig:
            reading = rig.measure(plane.name, maneuver)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import ModuleType
from typing import TYPE_CHECKING, Any

from rcmcal.errors import PluginError, RcmcalError
from rcmcal.plugin.manager import PluginRegistry, build_registry
from rcmcal.plugin.specs import CameraDriverSpec, RobotDriverSpec
from rcmcal.robot.rcm import DEFAULT_AMPLITUDE_RAD
from rcmcal.robot.spec import RobotSpec

if TYPE_CHECKING:
    from rcmcal.drivers.rig_session import RigMeasurement
    from rcmcal.robot.setup import RobotSetup

__all__ = [
    "ContractError",
    "ContractReport",
    "RobotContractError",
    "check_plugin",
    "check_robot_spec",
    "driver_options",
    "registry_with",
    "robot_setup",
    "sim_rig",
    "sim_robot",
    "synthetic_frame",
]


class ContractError(RcmcalError, AssertionError):
    """A plugin's robot, driver or segmenter breaks its contract; the message lists every
    problem found. It is an :class:`AssertionError` too, so pytest shows it as a plain test
    failure."""


class RobotContractError(ContractError):
    """A robot spec breaks the contract (every problem found is a robot's)."""


@dataclass
class ContractReport:
    """What :func:`check_robot_spec` found.

    Attributes:
        robot: the name of what was checked (a robot's, or a driver's or segmenter's).
        passed: the checks that passed, in order (one line each).
        problems: what breaks the contract (empty when the robot is usable).
        warnings: what works but is probably not what the author meant.
        kind: ``"robot"``, ``"robot driver"``, ``"camera driver"``, ``"tracker driver"`` or
            ``"segmenter"``.
    """

    robot: str
    passed: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    kind: str = "robot"

    @property
    def ok(self) -> bool:
        return not self.problems

    def summary(self) -> str:
        lines = [f"{self.kind} {self.robot}: {'ok' if self.ok else 'contract broken'}"]
        lines += [f"  problem: {p}" for p in self.problems]
        lines += [f"  warning: {w}" for w in self.warnings]
        lines += [f"  ok: {p}" for p in self.passed]
        return "\n".join(lines)


def registry_with(*plugins: Any, distribution: str = "local") -> PluginRegistry:
    """A fresh plugin registry holding only ``plugins`` (modules or objects with
    ``@hookimpl`` functions): no entry points, so installed plugins cannot interfere.

    Raises :class:`~rcmcal.errors.PluginError` when a hook returns the wrong type or two
    plugins register the same name.
    """
    entries, used = [], set()
    for index, plugin in enumerate(plugins):
        if any(plugin is other for other, *_ in entries):
            raise PluginError(f"plugin {plugin!r} is given twice")
        name = getattr(plugin, "__name__", None) or type(plugin).__name__
        if name in used:  # two objects of one name: pluggy needs distinct plugin names
            name = f"{name}-{index}"
        used.add(name)
        entries.append((plugin, name, distribution, "0"))
    return build_registry(entries, entry_points=False)


def robot_setup(robot: str, *plugins: Any) -> RobotSetup:
    """The :class:`~rcmcal.robot.setup.RobotSetup` of a registered robot: what a robot driver's
    factory receives as ``setup`` (``model.joint_names``, ``home`` in rad or m, the planes, and
    ``controller().maneuver(plane, normal)`` for trajectories to execute).

    The robot comes from ``plugins`` alone (as in :func:`registry_with`) when any are given,
    else from the installed plugins (rcmcal's own robots ``eye5dof`` and ``vs060`` included).
    """
    from rcmcal.plugin.manager import default_registry
    from rcmcal.robot.resolve import resolve_robot

    registry = registry_with(*plugins) if plugins else default_registry()
    return resolve_robot(robot, registry.robots)


def driver_options(
    spec: RobotDriverSpec | CameraDriverSpec, given: Mapping[str, Any]
) -> dict[str, Any]:
    """The options rcmcal passes to ``spec``'s factory for ``given`` (text, as from
    ``--robot-option K=V``, or the values of a rig file): every declared default, overridden
    by ``given``, typed and checked.

    Raises:
        rcmcal.plugin.DriverOptionError: an unknown option (naming the closest one) or a bad
            value, the one line the user sees.
    """
    from rcmcal.drivers.options import parse_options

    return parse_options(spec.options, given, spec.name)


#: The robot drivers are built for when the plugin registers none (:func:`check_plugin`).
DRIVER_ROBOT = "eye5dof"
#: The camera driver of :func:`sim_rig`: rcmcal's simulated camera.
SIM_CAMERA = "sim"
#: The segmenter :func:`sim_rig` measures the rendered frames with (rcmcal's builtin).
SIM_SEGMENTER = "opencv"


def sim_rig(
    setup: RobotSetup, plugin: Any, robot_driver: str, options: Mapping[str, Any] | None = None
) -> RigMeasurement:
    """The rig ``rcmcal calibrate`` measures with, for ``plugin``'s robot driver ``robot_driver``
    built from ``options`` as rcmcal builds it (:func:`driver_options`), watched by rcmcal's
    simulated camera on every plane of ``setup``: the whole rig path without hardware.

    The simulated cameras render the driver's ``physical`` robot at its ``reached`` states
    (:class:`~rcmcal.plugin.RobotDriver`: what ``execute`` returned last); a test subclass can
    add them to a real driver (``physical = setup.model``, as the example-tcp tests do). The
    rig is not yet opened: ``with sim_rig(...) as rig: reading =
    rig.measure(plane, maneuver)`` executes the maneuver and measures the RCM from the frames
    (``reading.rcm_to_tip_mm``, ``reading.deviation_deg``, ``reading.details``).
    """
    from rcmcal.drivers.rig import CameraChoice, RobotChoice
    from rcmcal.plugin.manager import default_registry
    from rcmcal.plugin.resolve import build_rig_measurement, make_segmenter

    registry = registry_with(plugin)
    if SIM_CAMERA not in registry.camera_drivers:
        registry.camera_drivers[SIM_CAMERA] = default_registry().camera_driver(SIM_CAMERA)
    cameras = {plane.name: CameraChoice(SIM_CAMERA) for plane in setup.plane_specs}
    robot = RobotChoice(robot_driver, dict(options or {}))
    segmenter = make_segmenter(SIM_SEGMENTER, default_registry())
    return build_rig_measurement(setup, registry, robot, cameras, segmenter)


def check_robot_spec(
    spec: RobotSpec,
    amplitude_deg: float = math.degrees(DEFAULT_AMPLITUDE_RAD),
    raise_on_failure: bool = True,
) -> ContractReport:
    """Check that a robot spec meets rcmcal's contract (see the module docstring).

    Args:
        spec: the robot, e.g. ``registry_with(plugin).robot("myarm")`` or
            :func:`rcmcal.robot.spec.load_robot_spec`.
        amplitude_deg: pivot amplitude the maneuvers are checked with (the default
            maneuver's, 6 degrees).
        raise_on_failure: raise :class:`RobotContractError` when a problem is found;
            otherwise return the report.
    """
    report = ContractReport(robot=getattr(spec, "name", repr(spec)))
    _run_checks(spec, math.radians(amplitude_deg), report)
    if report.problems and raise_on_failure:
        raise RobotContractError(report.summary())
    return report


def check_plugin(
    plugin: Any | ModuleType,
    raise_on_failure: bool = True,
    options: Mapping[str, Mapping[str, Any]] | None = None,
    robot: str | None = None,
) -> dict[str, ContractReport]:
    """Check everything ``plugin`` registers (see the module docstring).

    Args:
        plugin: a module or object with ``@hookimpl`` functions.
        raise_on_failure: raise :class:`ContractError` (:class:`RobotContractError` when only
            robots broke it) listing every problem; otherwise return the reports.
        options: a driver's options under its report's key (``"camera driver sim"``; text,
            as ``--camera-option K=V`` gives them); the declared defaults otherwise.
        robot: the registered robot the drivers are built for (default: the plugin's first
            usable robot, else ``eye5dof``).

    Returns:
        A report per entry: a robot's under its name, the others under ``"KIND NAME"``
        (``"tracker driver mytracker"``).
    """
    from rcmcal.plugin import checks

    registry = registry_with(plugin)
    name = getattr(plugin, "__name__", repr(plugin))
    tables = (registry.robot_drivers, registry.camera_drivers, registry.tracker_drivers)
    if not registry.robots and not registry.segmenters and not any(tables):
        raise ContractError(f"plugin {name} registers nothing (no rcmcal_* hook?)")
    reports = {
        robot_name: check_robot_spec(spec, raise_on_failure=False)
        for robot_name, spec in sorted(registry.robots.items())
    }
    options = options or {}
    drivers = [
        ("robot driver", registry.robot_drivers, checks.check_robot_driver),
        ("camera driver", registry.camera_drivers, checks.check_camera_driver),
        ("tracker driver", registry.tracker_drivers, checks.check_tracker_driver),
    ]
    setup = _driver_setup(registry, reports, robot) if any(tables) else None
    for kind, table, check in drivers:
        for driver, spec in sorted(table.items()):
            found = check(spec, setup, options.get(f"{kind} {driver}"))
            reports[f"{kind} {driver}"] = _report(kind, driver, found)
    for segmenter, spec in sorted(registry.segmenters.items()):
        reports[f"segmenter {segmenter}"] = _report(
            "segmenter", segmenter, checks.check_segmenter(spec)
        )
    broken = [r for r in reports.values() if r.problems]
    if broken and raise_on_failure:
        error = RobotContractError if all(r.kind == "robot" for r in broken) else ContractError
        raise error("\n".join(r.summary() for r in broken))
    return reports


def _driver_setup(
    registry: PluginRegistry, reports: Mapping[str, ContractReport], robot: str | None
) -> RobotSetup:
    """The robot the drivers are built for: ``robot``, else the plugin's first usable one,
    else rcmcal's eye5dof."""
    from rcmcal.robot.resolve import resolve_robot

    if robot is None:
        usable = [n for n, r in reports.items() if r.ok]
        if usable:
            return resolve_robot(usable[0], registry.robots)
        robot = DRIVER_ROBOT
    if robot in registry.robots:
        return resolve_robot(robot, registry.robots)
    return robot_setup(robot)


def _report(kind: str, name: str, found: Any) -> ContractReport:
    return ContractReport(name, found.passed, found.problems, found.warnings, kind)


def synthetic_frame(colour: bool = False) -> Any:
    """The frame :func:`check_plugin` segments: a dark needle below a hub on a light ground,
    uint8 ``(240, 320)`` grey or ``(240, 320, 3)`` BGR."""
    from rcmcal.plugin.checks import synthetic_frame as frame

    return frame(colour)


def sim_robot(setup: RobotSetup) -> Any:
    """rcmcal's simulated robot driver for ``setup``: what a camera or tracker driver that
    watches a robot (``context=("robot",)``) receives in tests."""
    from rcmcal.plugin.checks import sim_robot as robot

    return robot(setup)


def _run_checks(spec: Any, amplitude_rad: float, report: ContractReport) -> None:
    from rcmcal.robot.model import RobotModel
    from rcmcal.robot.spec import spec_problems

    if not isinstance(spec, RobotSpec):
        report.problems.append(f"expected a RobotSpec, got {type(spec).__name__}")
        return
    if not spec.description:
        report.warnings.append("no description (shown by `rcmcal robots`)")
    try:
        model = RobotModel.load(spec.urdf)
    except (RcmcalError, OSError, TypeError) as exc:
        report.problems.append(f"URDF does not load: {exc}")
        return
    report.passed.append(f"URDF loads: {spec.urdf}")
    problems = spec_problems(spec, model)  # the one robot-spec validation (rcmcal.robot.spec)
    if problems:
        report.problems.extend(problem.message for problem in problems)
        return
    report.passed += [
        f"{model.dof} movable joints: {', '.join(model.joint_names)}",
        f"tip frame {spec.tip_frame!r} exists",
        "home pose within the joint limits",
    ]
    if spec.instrument_parameters:
        report.passed.append(f"instrument parameters: {', '.join(spec.instrument_parameters)}")
    else:
        report.warnings.append(
            "no instrument parameters: `rcmcal calibrate` will have nothing to adjust"
        )
    _check_maneuvers(spec, amplitude_rad, report)


def _check_maneuvers(spec: RobotSpec, amplitude_rad: float, report: ContractReport) -> None:
    """The needle at home, and the pivot maneuver reachable in both planes."""
    import numpy as np

    from rcmcal.robot.setup import setup_robot

    try:
        setup = setup_robot(spec)
        controller = setup.controller()
    except RcmcalError as exc:
        report.problems.append(str(exc))
        return
    state = setup.needle.state(setup.home)
    report.passed.append(
        "needle at home: tip "
        + ", ".join(f"{v * 1e3:.1f}" for v in state.tip)
        + " mm, direction "
        + ", ".join(f"{v:+.3f}" for v in state.direction)
    )
    for plane in setup.plane_specs:
        try:
            controller.maneuver(plane.name, np.array(plane.normal), amplitude_rad=amplitude_rad)
        except RcmcalError as exc:
            report.problems.append(f"maneuver in plane {plane.name}: {exc}")
        else:
            report.passed.append(
                f"maneuver of +-{math.degrees(amplitude_rad):g} deg reachable in plane {plane.name}"
            )
