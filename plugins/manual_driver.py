"""Builtin robot driver ``manual``: for a robot without an rcmcal plugin, an operator runs it.

For each maneuver the driver writes the commanded trajectory into ``folder``, numbered per
maneuver and never overwriting an earlier one (``maneuver_001.csv``, ``maneuver_001.yaml``,
``maneuver_002...``; numbering continues after the files already there):

- a CSV: ``time_s`` (from the first sample) and one column per joint in degrees (revolute) or mm (prismatic), the unit
  in the column name (``shoulder_deg``, ``slide_mm``), for spreadsheets and vendor tools;
- a ROS 2 ``trajectory_msgs/msg/JointTrajectory`` YAML: ``joint_names`` and ``points`` with
  ``positions`` in SI (rad, m) and ``time_from_start: {sec, nanosec}``, e.g. for
  ``ros2 topic pub --once TOPIC trajectory_msgs/msg/JointTrajectory "$(cat maneuver_001.yaml)"``.

A trajectory outside the joint limits, or beyond the velocity limits or the rig's
``joint_limits`` (accelerations), is refused before anything is written: what the operator
runs has been checked as a driver that moves the robot itself checks it, and carries the
loop's time stamps, slowed to fit those limits.

Both files are written atomically, both or neither. The driver then tells the operator on
stderr which files to run and what happens next, and waits:

- ``wait=enter``: until the operator presses Enter (one line on stdin), at most ``timeout_s``
  when given. No terminal (stdin at its end) is an error: one line, nothing measured.
- ``wait=frames``: not at all. The camera driver's ``stop()`` then decides when the maneuver is
  over: use it only with a camera driver whose ``stop()`` waits for the maneuver's frames (one
  triggered by the robot controller, say). rcmcal's builtin ``basler`` and ``opencv`` cameras
  stop at once: with them, use ``enter``.

A folder that cannot be written is refused when the driver is made, before anything moves. A
maneuver whose wait fails (no Enter: stdin ended, or the timeout passed) leaves no files, nor
the folder the driver made for them; after Ctrl-C they stay (the operator may be running them).

``execute`` returns ``None``: the joint states the robot reached are not known to rcmcal.

Units: CSV in degrees / mm, YAML in rad / m, ``timeout_s`` in s.
"""

from __future__ import annotations

import re
import select
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import yaml

from rcmcal.plugin import DriverOption, RcmcalError, RobotDriverSpec, check_trajectory, hookimpl

if TYPE_CHECKING:
    from rcmcal.plugin import JointLimits, RobotSetup

DEFAULT_FOLDER = "rcmcal-maneuvers"
#: Decimals of the CSV's joint values (degrees or mm) and times (s).
CSV_DECIMALS = 6
_NAME = re.compile(r"^maneuver_(\d+)\.(csv|yaml)$")

OPTIONS = (
    DriverOption(
        "folder",
        "str",
        DEFAULT_FOLDER,
        help="where the maneuvers' trajectories are written (relative to the current directory)",
    ),
    DriverOption(
        "wait",
        "str",
        "enter",
        help="enter: wait for Enter after each maneuver; frames: the camera's stop() waits",
        choices=("enter", "frames"),
    ),
    DriverOption(
        "timeout_s",
        "float",
        0.0,
        "s",
        "longest wait for Enter (0: no limit)",
        minimum=0.0,
    ),
)


class ManualRobot:
    """A robot an operator runs from written trajectories (see the module docstring)."""

    def __init__(
        self,
        setup: RobotSetup,
        folder: str = DEFAULT_FOLDER,
        wait: str = "enter",
        timeout_s: float = 0.0,
        joint_limits: JointLimits | None = None,
    ) -> None:
        if wait not in ("enter", "frames"):
            raise RcmcalError(
                f"driver 'manual' option 'wait': {wait!r} is not one of enter, frames"
            )
        self.setup = setup
        self.folder = Path(folder)
        self.wait = wait
        self.timeout_s = float(timeout_s)
        self.limits = joint_limits  #: the rig's joint limits (accelerations), or None
        self._told_to_stop = False
        self.written: list[tuple[Path, Path]] = []  #: (csv, yaml) of every maneuver so far
        self._made_folder = not self.folder.exists()  # removed again if it stays empty
        self._check_folder()

    def _check_folder(self) -> None:
        """Refuse, before anything moves, a folder the trajectories could not be written in."""
        from rcmcal.files import unwritable_reason

        reason = unwritable_reason(self.folder)
        if reason:
            raise RcmcalError(
                f"manual driver: cannot write the trajectories into {self.folder}: {reason}; "
                "choose another folder (option folder)"
            )

    # -- files ------------------------------------------------------------------------------

    def _next_number(self) -> int:
        numbers = [0]
        if self.folder.is_dir():
            for path in self.folder.iterdir():
                match = _NAME.match(path.name)
                if match:
                    numbers.append(int(match.group(1)))
        return max(numbers) + 1

    def write(
        self, joint_names: Sequence[str], times_s: np.ndarray, q: np.ndarray
    ) -> tuple[Path, Path]:
        """Write the next maneuver's CSV and YAML (both or neither); their paths."""
        from rcmcal.files import OutputTransaction

        times_s = np.asarray(times_s, dtype=float)
        q = np.asarray(q, dtype=float).reshape(len(times_s), len(joint_names))
        if not (np.isfinite(q).all() and np.isfinite(times_s).all()):
            raise RcmcalError(
                "manual driver: the trajectory holds a non-finite value; nothing written"
            )
        times_s = times_s - (times_s[0] if len(times_s) else 0.0)  # from the first sample
        types = [self.setup.model.movable_joint(name).type for name in joint_names]
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            number = self._next_number()
            stem = self.folder / f"maneuver_{number:03d}"
            with OutputTransaction() as outputs:
                csv_path = outputs.write_text(
                    stem.with_suffix(".csv"), trajectory_csv(joint_names, types, times_s, q)
                )
                yaml_path = outputs.write_text(
                    stem.with_suffix(".yaml"), trajectory_yaml(joint_names, types, times_s, q)
                )
        except (OSError, RcmcalError) as exc:
            self._remove_folder_if_empty()
            raise RcmcalError(
                f"manual driver: cannot write the trajectory into {self.folder}: "
                f"{getattr(exc, 'strerror', None) or exc}; choose another folder (option folder)"
            ) from None
        self.written.append((csv_path, yaml_path))
        return csv_path, yaml_path

    # -- the driver -------------------------------------------------------------------------

    def execute(self, joint_names: Sequence[str], times_s: np.ndarray, q: np.ndarray) -> None:
        """Check and write the trajectory, tell the operator, wait (Enter, or not at all);
        ``None``."""
        times_s = np.asarray(times_s, dtype=float)
        check_trajectory(self.setup.model, joint_names, np.asarray(q), times_s, self.limits)
        self._told_to_stop = False
        csv_path, yaml_path = self.write(joint_names, times_s, q)
        number = len(self.written)
        duration = float(times_s[-1] - times_s[0]) if len(times_s) else 0.0
        if self.wait == "enter":
            after = "Press Enter here when the robot has finished the motion"
            if self.timeout_s > 0:
                after += f" (within {self.timeout_s:g} s)"
            after += "; rcmcal then measures the frames and writes the next maneuver, if any."
        else:
            after = (
                "rcmcal goes on by itself once the cameras have delivered the maneuver's frames, "
                "then writes the next maneuver, if any."
            )
        print(
            f"\nrcmcal manual driver, maneuver {number}: wrote {csv_path} (time_s and joints in "
            f"degrees / mm) and {yaml_path} (ROS 2 trajectory_msgs/msg/JointTrajectory, rad / m), "
            f"{len(times_s)} samples over {duration:.1f} s for joints {', '.join(joint_names)}. "
            "Move the robot to the first sample's pose, then run the trajectory on its controller "
            f'(ROS 2: ros2 topic pub --once TOPIC trajectory_msgs/msg/JointTrajectory "$(cat {yaml_path})"); '
            f"the cameras are recording. {after}",
            file=sys.stderr,
            flush=True,
        )
        if self.wait == "enter":
            try:
                self._wait_for_enter()
            except KeyboardInterrupt:  # Ctrl-C (or SIGTERM) while the robot may be moving
                self.stop()  # the files stay: the operator may be running them
                raise
            except RcmcalError:  # no Enter: nothing was measured, the files go
                self._remove_last()
                raise
        return None

    def _remove_last(self) -> None:
        """Remove the last maneuver's files (and the folder, when this driver made it and it
        is empty again)."""
        for path in self.written.pop():
            path.unlink(missing_ok=True)
        self._remove_folder_if_empty()

    def _remove_folder_if_empty(self) -> None:
        if self._made_folder and self.folder.is_dir() and not any(self.folder.iterdir()):
            self.folder.rmdir()

    def _wait_for_enter(self) -> None:
        if self.timeout_s > 0:
            try:
                ready, _, _ = select.select([sys.stdin], [], [], self.timeout_s)
            except (OSError, ValueError, TypeError):  # no real descriptor (a test's StringIO)
                ready = [sys.stdin]
            if not ready:
                raise RcmcalError(
                    f"manual driver: no Enter within {self.timeout_s:g} s; stop the robot, "
                    "then run again (or raise timeout_s)"
                )
        try:
            input()
        except EOFError:
            raise RcmcalError(
                "manual driver: stdin ended before Enter was pressed; run rcmcal in a terminal "
                "(or use the robot option wait=frames with a camera that waits for the frames)"
            ) from None

    def stop(self) -> None:
        """rcmcal cannot stop this robot: tell the operator to (once per maneuver)."""
        if self._told_to_stop:
            return
        self._told_to_stop = True
        print(
            "rcmcal manual driver: the calibration stopped; stop the robot on its controller now.",
            file=sys.stderr,
            flush=True,
        )


def column_names(joint_names: Sequence[str], types: Sequence[str]) -> list[str]:
    """``time_s`` and ``<joint>_deg`` / ``<joint>_mm``."""
    from rcmcal.units import joint_unit

    return ["time_s", *(f"{name}_{joint_unit(kind)}" for name, kind in zip(joint_names, types))]


def trajectory_csv(
    joint_names: Sequence[str], types: Sequence[str], times_s: np.ndarray, q: np.ndarray
) -> str:
    """The trajectory as CSV: time in s, joints in degrees or mm (``CSV_DECIMALS`` decimals)."""
    import csv
    import io

    from rcmcal.units import joint_scale

    scales = np.array([joint_scale(kind) for kind in types])
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(column_names(joint_names, types))
    values = np.round(np.asarray(q) / scales, CSV_DECIMALS) + 0.0  # + 0.0: no "-0.000000"
    for t, row in zip(times_s, values):
        writer.writerow([f"{t:.{CSV_DECIMALS}f}", *(f"{v:.{CSV_DECIMALS}f}" for v in row)])
    return buffer.getvalue()


def duration_msg(t: float) -> dict[str, int]:
    """A time in s as ROS ``builtin_interfaces/Duration``: ``{sec, nanosec}``."""
    sec, nanosec = divmod(round(float(t) * 1e9), 10**9)
    return {"sec": int(sec), "nanosec": int(nanosec)}


def trajectory_yaml(
    joint_names: Sequence[str], types: Sequence[str], times_s: np.ndarray, q: np.ndarray
) -> str:
    """The trajectory as a ROS ``trajectory_msgs/JointTrajectory`` YAML (rad, m)."""
    times = np.asarray(times_s, dtype=float)
    start = float(times[0]) if len(times) else 0.0  # time_from_start: from the first sample
    document = {
        "joint_names": [str(name) for name in joint_names],
        "points": [
            {
                "positions": [float(v) for v in row],
                "time_from_start": duration_msg(t - start),
            }
            for t, row in zip(times, np.asarray(q, dtype=float))
        ],
    }
    units = ", ".join(
        f"{name} {'m' if kind == 'prismatic' else 'rad'}" for name, kind in zip(joint_names, types)
    )
    header = (
        "# trajectory_msgs/JointTrajectory written by rcmcal's manual driver\n"
        f"# positions in SI: {units}\n"
    )
    return header + yaml.safe_dump(document, sort_keys=False, default_flow_style=None, width=1000)


@hookimpl
def rcmcal_robot_drivers() -> list[RobotDriverSpec]:
    return [
        RobotDriverSpec(
            name="manual",
            description="an operator runs each written trajectory (CSV, ROS YAML) on the robot",
            factory=ManualRobot,
            options=OPTIONS,
            context=("joint_limits",),
        )
    ]
