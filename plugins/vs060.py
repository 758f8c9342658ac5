"""The DENSO VS060 6-DoF arm with a needle holder (PKC-RCM paper, Table 2).

Kinematics from the manufacturer's public joint geometry; the needle holder carries the
paper's d6 = 50 mm and d7 = 10 mm and a 35 mm needle. At the home pose
(0, 20, 100, 0, -30, 0) degrees the flange axis points along world +x, the needle along world
-z; every joint is at least 50 degrees inside its limits and joint 5 is 30 degrees away from
the wrist singularity.

Aliases onto ``vs060.urdf`` (joint origins were moved along their own rotation axes where
that leaves the kinematics unchanged, so that each of the paper's lengths is one quantity):

====== ================ ========= ===========================================================
alias  parameter        nominal   meaning
====== ================ ========= ===========================================================
d1     ``joint_1.z``    345 mm    base to shoulder (public: J1 z 181.5 + J2 z 163.5 mm)
d2     ``joint_3.z``    305 mm    upper arm
d3     ``joint_5.z``    300 mm    forearm (public: J4 z 164.5 + J5 z 135.5 mm)
d4     ``joint_6.z``     70 mm    wrist to flange, along the flange axis (instrument)
d5     ``joint_4.x``    -10 mm    forearm offset (public J4 x; the paper's 10 mm, sign of URDF)
d6     ``holder_d6.x``   50 mm    needle holder, along the needle (instrument)
d7     ``holder_d7.y``   10 mm    needle holder, sideways (instrument)
====== ================ ========= ===========================================================
"""

from __future__ import annotations

import math

from rcmcal.plugin import ArmAccuracy, PlaneSpec, RobotSpec, hookimpl, shipped_urdf

ALIASES = {
    "d1": "joint_1.z",
    "d2": "joint_3.z",
    "d3": "joint_5.z",
    "d4": "joint_6.z",
    "d5": "joint_4.x",
    "d6": "holder_d6.x",
    "d7": "holder_d7.y",
}

HOME_DEG = {
    "joint_1": 0.0,
    "joint_2": 20.0,
    "joint_3": 100.0,
    "joint_4": 0.0,
    "joint_5": -30.0,
    "joint_6": 0.0,
}


@hookimpl
def rcmcal_robots() -> list[RobotSpec]:
    return [
        RobotSpec(
            name="vs060",
            description="DENSO VS060 6-DoF arm with a needle holder (d6 50 mm, d7 10 mm)",
            urdf=shipped_urdf("vs060.urdf"),
            tip_frame="needle_tip",
            needle_axis=(0.0, 0.0, 1.0),
            home={name: math.radians(value) for name, value in HOME_DEG.items()},
            aliases=ALIASES,
            instrument_parameters=("d4", "d6", "d7"),
            planes=(PlaneSpec("xz", (0.0, 1.0, 0.0)), PlaneSpec("yz", (1.0, 0.0, 0.0))),
            needle_length_m=0.035,
            rcm_distance_m=0.020,
            # the vendor states a repeatability, not a kinematic accuracy: the vendor-arm
            # default, a conservative assumption (see ArmAccuracy)
            arm_accuracy=ArmAccuracy(joint_offset_deg=0.05, link_length_mm=0.1),
        )
    ]
