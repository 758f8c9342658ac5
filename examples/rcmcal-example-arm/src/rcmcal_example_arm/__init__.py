"""rcmcal robot plugin ``example-arm``: a compact 6-DoF arm with a needle (third-party example).

This package is what a lab writes for its own robot: one module with an ``rcmcal_robots`` hook,
the URDF as package data, an entry point in ``pyproject.toml``, and tests that use
:mod:`rcmcal.testing`. The geometry is invented for the example (see ``urdf/example_arm.urdf``).

Aliases (each one URDF quantity, SI inside, shown to users in mm):

====== ================= ======== ================================================
alias  parameter         nominal  meaning
====== ================= ======== ================================================
l1     ``waist.z``       200 mm   base to the waist joint
l2     ``shoulder.x``     50 mm   shoulder offset, forward
l3     ``elbow.z``       280 mm   upper arm
l4     ``wrist_pitch.z`` 160 mm   forearm roll to wrist pitch
l5     ``wrist_roll.z``   60 mm   wrist pitch to flange
t1     ``holder.z``       40 mm   needle holder, along the flange axis (instrument)
t2     ``holder.y``       15 mm   needle holder, sideways (instrument)
t3     ``holder.x``        0 mm   needle holder, the other side direction (instrument)
n      ``needle.z``       35 mm   needle, hub to tip
====== ================= ======== ================================================

Instrument parameters (what mounting another needle holder changes): t1, t2, t3.
"""

from __future__ import annotations

import math
from importlib import resources

from rcmcal.plugin import PlaneSpec, RobotSpec, hookimpl

__version__ = "0.1.0"

ROBOT_NAME = "example-arm"

ALIASES = {
    "l1": "waist.z",
    "l2": "shoulder.x",
    "l3": "elbow.z",
    "l4": "wrist_pitch.z",
    "l5": "wrist_roll.z",
    "t1": "holder.z",
    "t2": "holder.y",
    "t3": "holder.x",
    "n": "needle.z",
}

#: Home pose in degrees: the pitch joints add up to 180, so the needle points down (world -z).
HOME_DEG = {
    "waist": 0.0,
    "shoulder": 30.0,
    "elbow": 90.0,
    "forearm_roll": 0.0,
    "wrist_pitch": 60.0,
    "wrist_roll": 0.0,
}


def urdf_path() -> str:
    """The packaged URDF (importlib.resources: works in a wheel and an editable install)."""
    return str(resources.files(__name__) / "urdf" / "example_arm.urdf")


@hookimpl
def rcmcal_robots() -> list[RobotSpec]:
    return [
        RobotSpec(
            name=ROBOT_NAME,
            description="example third-party 6-DoF arm with a 35 mm needle (rcmcal example)",
            urdf=urdf_path(),
            tip_frame="needle_tip",
            needle_axis=(0.0, 0.0, 1.0),
            home={joint: math.radians(value) for joint, value in HOME_DEG.items()},
            aliases=ALIASES,
            instrument_parameters=("t1", "t2", "t3"),
            # the needle points along world -z at home: a side view (xz) and a front view (yz)
            planes=(PlaneSpec("xz", (0.0, 1.0, 0.0)), PlaneSpec("yz", (1.0, 0.0, 0.0))),
            needle_length_m=0.035,
            rcm_distance_m=0.020,
        )
    ]
