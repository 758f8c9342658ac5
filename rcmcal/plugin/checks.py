"""The contract checks of built plugin objects: what :func:`rcmcal.testing.check_plugin` runs on
every robot driver, camera driver, tracker driver and segmenter a plugin registers.

Each check builds the object as rcmcal does (:func:`rcmcal.plugin.build.build`, from the
options' defaults or those given, with the context the spec asks for), so the protocol's
required methods are checked there; then it runs one cycle:

- robot driver: ``execute`` of a trajectory that holds the home pose (3 samples over
  :data:`HOLD_S` s: nothing moves), the joint states it returns shaped as ``q``, then ``stop``
  and ``close`` where it has them;
- camera driver: ``open``, ``start``, the robot holds, ``stop``, every frame of ``frames()`` a
  :class:`~rcmcal.contracts.Frame` of a 2-D or 3-channel uint8/uint16 image, ``close``;
- tracker driver: ``open``, ``start``, the robot holds, ``stop``, ``poses()`` a
  :class:`~rcmcal.contracts.PoseSeries` of (N, 4, 4) rigid poses (mm), ``close``;
- segmenter: ``image_need`` and ``thread_safe`` of the right type, ``segment`` of
  :func:`synthetic_frame` a :class:`~rcmcal.contracts.Segmentation` of 2-D boolean masks.

Drivers that take a ``robot`` get rcmcal's simulated one (``sim``), which the hold moves.
Every failure is one line in the report's ``problems``; nothing here raises.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from rcmcal.contracts import IMAGE_NEEDS, Frame, PoseSeries, Segmentation
from rcmcal.errors import Interrupted
from rcmcal.plugin.build import build, kind_of

if TYPE_CHECKING:
    from rcmcal.plugin.specs import (
        CameraDriverSpec,
        RobotDriverSpec,
        SegmenterSpec,
        TrackerDriverSpec,
    )
    from rcmcal.robot.setup import RobotSetup

#: Duration of the hold trajectory (s) and its samples.
HOLD_S = 0.1
HOLD_SAMPLES = 3
#: Most frames read from a camera's one capture (a camera that never ends is a problem).
MAX_FRAMES = 1000
#: Size of the synthetic frame (width, height px).
SYNTHETIC_SIZE = (320, 240)


def synthetic_frame(colour: bool = False) -> np.ndarray:
    """A light uint8 frame (:data:`SYNTHETIC_SIZE`) with a dark vertical needle (6 px wide)
    below a wider hub: ``(H, W)`` grey, or ``(H, W, 3)`` BGR with ``colour``."""
    width, height = SYNTHETIC_SIZE
    image = np.full((height, width), 200, np.uint8)
    centre = width // 2
    image[40:70, centre - 14 : centre + 14] = 60  # the hub (shoulder)
    image[70:200, centre - 3 : centre + 3] = 30  # the needle, tip at row 200
    return np.repeat(image[:, :, None], 3, axis=2) if colour else image


def hold_trajectory(setup: RobotSetup) -> tuple[list[str], np.ndarray, np.ndarray]:
    """(joint names, times s, q rad or m) holding the home pose: a cycle that moves nothing."""
    names = list(setup.model.joint_names)
    times = np.linspace(0.0, HOLD_S, HOLD_SAMPLES)
    q = np.tile(np.asarray(setup.home, float), (HOLD_SAMPLES, 1))
    return names, times, q


class Findings:
    """What a check found: ``passed`` and ``problems`` (one line each), ``warnings``."""

    def __init__(self) -> None:
        self.passed: list[str] = []
        self.problems: list[str] = []
        self.warnings: list[str] = []

    def step(self, what: str, action: Callable[[], Any]) -> tuple[bool, Any]:
        """Run ``action``; a failure (any exception but a real interrupt) is one problem."""
        try:
            value = action()
        except (Interrupted, KeyboardInterrupt):
            raise
        except BaseException as exc:  # noqa: BLE001 - a plugin's failure, reported
            lines = str(exc).strip().splitlines()
            reason = f"{type(exc).__name__}: {lines[0][:200]}" if lines else type(exc).__name__
            self.problems.append(f"{what}: {reason}")
            return False, None
        return True, value


def _options(spec: Any, given: Mapping[str, Any] | None) -> dict[str, Any]:
    from rcmcal.drivers.options import parse_options

    return parse_options(spec.options, dict(given or {}), spec.name)


def build_driver(
    spec: RobotDriverSpec | CameraDriverSpec | TrackerDriverSpec,
    setup: RobotSetup,
    options: Mapping[str, Any] | None = None,
    robot: Any = None,
    plane: str | None = None,
) -> Any:
    """The driver of ``spec`` built as rcmcal builds it: options parsed (defaults, then
    ``options``), the context it declares (``setup``, ``plane``: the first plane by default,
    ``robot``, ``joint_limits``: None), then :func:`~rcmcal.plugin.build.build`."""
    context = {
        "setup": setup,
        "plane": plane or setup.plane_specs[0].name,
        "robot": robot,
        "joint_limits": None,
    }
    arguments = {**_options(spec, options), **{k: context[k] for k in spec.context}}
    if kind_of(spec) == "robot driver":
        arguments["setup"] = setup
    return build(spec, arguments)


def check_robot_driver(
    spec: RobotDriverSpec, setup: RobotSetup, options: Mapping[str, Any] | None = None
) -> Findings:
    """Build the robot driver, execute the hold, ``stop`` and ``close`` it."""
    found = Findings()
    ok, driver = found.step("build", lambda: build_driver(spec, setup, options))
    if not ok:
        return found
    found.passed.append(f"built {type(driver).__name__}: execute() present")
    names, times, q = hold_trajectory(setup)
    ok, reached = found.step("execute (holding home)", lambda: driver.execute(names, times, q))
    if ok and reached is not None:
        shape = np.shape(reached)
        if shape != q.shape or not np.all(np.isfinite(np.asarray(reached, float))):
            found.problems.append(f"execute returned {shape}, not finite {q.shape} joint states")
        else:
            found.passed.append(f"execute returned the joint states reached, {shape}")
    elif ok:
        found.passed.append("execute returned None (the robot reports no joint states)")
    for name, member in (("stop", driver.stop), ("close", driver.close)):  # None: absent
        if member is not None and found.step(name, member)[0]:
            found.passed.append(f"{name}() ran")
    return found


def sim_robot(setup: RobotSetup) -> Any:
    """rcmcal's simulated robot driver (``sim``) of ``setup``: what a camera or tracker that
    watches a robot gets."""
    from rcmcal.plugin.manager import default_registry

    return build_driver(default_registry().robot_driver("sim"), setup)


def _capture(found: Findings, device: Any, robot: Any, setup: RobotSetup) -> bool:
    """``open``, ``start``, the robot holds, ``stop``; False once a step failed."""
    names, times, q = hold_trajectory(setup)
    for what, action in (
        ("open", device.open),
        ("start", device.start),
        ("the robot's hold", lambda: robot.execute(names, times, q)),
        ("stop", device.stop),
    ):
        if not found.step(what, action)[0]:
            found.step("close", device.close)
            return False
    return True


def check_camera_driver(
    spec: CameraDriverSpec, setup: RobotSetup, options: Mapping[str, Any] | None = None
) -> Findings:
    """Build the camera, capture one hold, read its frames, close it."""
    found = Findings()
    robot = sim_robot(setup)
    ok, camera = found.step("build", lambda: build_driver(spec, setup, options, robot))
    if not ok or not _capture(found, camera, robot, setup):
        return found
    found.passed.append("open(), start(), stop() ran")

    def read() -> int:
        """The frames delivered, each checked as it arrives (the first bad one raises)."""
        count = 0
        for frame in camera.frames():
            image = frame.image if isinstance(frame, Frame) else None
            if not isinstance(image, np.ndarray):
                raise TypeError(f"frame {count} is a {type(frame).__name__}, not a Frame")
            if image.ndim not in (2, 3) or image.dtype not in (np.uint8, np.uint16):
                raise TypeError(f"frame {count}: image {image.shape} {image.dtype}")
            count += 1
            if count >= MAX_FRAMES:
                raise RuntimeError(f"frames() did not end after {MAX_FRAMES} frames and stop()")
        return count

    ok, count = found.step("frames()", read)
    if ok:
        found.passed.append(f"frames() delivered {count} frames, then ended")
    if found.step("close", camera.close)[0]:
        found.passed.append("close() ran")
    return found


def check_tracker_driver(
    spec: TrackerDriverSpec, setup: RobotSetup, options: Mapping[str, Any] | None = None
) -> Findings:
    """Build the tracker, track one hold, check its poses, close it."""
    from rcmcal.tracking.poses import check_all_rigid

    found = Findings()
    robot = sim_robot(setup)
    ok, tracker = found.step("build", lambda: build_driver(spec, setup, options, robot))
    if not ok or not _capture(found, tracker, robot, setup):
        return found
    found.passed.append("open(), start(), stop() ran")
    ok, poses = found.step("poses()", tracker.poses)
    if ok:
        matrices = getattr(poses, "matrices", None)
        if not isinstance(poses, PoseSeries) or not isinstance(matrices, np.ndarray):
            found.problems.append(f"poses() returned {type(poses).__name__}, not a PoseSeries")
        elif matrices.ndim != 3 or matrices.shape[1:] != (4, 4):
            found.problems.append(f"poses() holds matrices {matrices.shape}, not (N, 4, 4)")
        elif found.step("the poses", lambda: check_all_rigid(matrices, poses.labels))[0]:
            found.passed.append(f"poses() returned {len(matrices)} rigid (4, 4) poses")
    if found.step("close", tracker.close)[0]:
        found.passed.append("close() ran")
    return found


def check_segmenter(spec: SegmenterSpec) -> Findings:
    """Build the segmenter, check its optional members, segment a synthetic frame."""
    found = Findings()
    ok, segmenter = found.step("build", lambda: build(spec, {}))
    if not ok:
        return found
    found.passed.append(f"built {type(segmenter).__name__}: segment() present")
    if segmenter.image_need not in IMAGE_NEEDS:
        found.problems.append(f"image_need {segmenter.image_need!r}: one of {IMAGE_NEEDS}")
        return found
    if not isinstance(segmenter.thread_safe, bool):
        found.problems.append(f"thread_safe {segmenter.thread_safe!r}: True or False")
    frame = synthetic_frame(colour=segmenter.image_need == "colour")
    ok, result = found.step("segment(synthetic frame)", lambda: segmenter.segment(frame))
    if not ok:
        return found
    if not isinstance(result, Segmentation):
        found.problems.append(f"segment() returned {type(result).__name__}, not a Segmentation")
        return found
    masks = (result.needle_mask, result.shoulder_mask)
    if any(not isinstance(m, np.ndarray) or m.ndim != 2 or m.dtype != bool for m in masks):
        found.problems.append("segment()'s needle_mask and shoulder_mask: 2-D boolean arrays")
        return found
    found.passed.append(f"segment() returned masks {result.needle_mask.shape}")
    if result.reason or not result.needle_mask.any():
        found.warnings.append(
            f"no needle found in the synthetic frame ({result.reason or 'empty needle mask'})"
        )
    return found
