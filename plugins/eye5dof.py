"""The paper's 5-DoF ophthalmic SRCM robot (PKC-RCM, IEEE Access 2023, Eq. 7 and Table 1).

Joints: prismatic ``x``, ``y``, ``z`` and the virtual revolute joints ``theta2`` (pivots the
needle in the XZ plane) and ``theta4`` (XY plane). At home the needle points along world -x.

Aliases (each is one fixed joint of ``eye5dof.urdf``, translating along its own axis):

====== ========== ========= =====================================================
alias  parameter  nominal   meaning
====== ========== ========= =====================================================
d1     ``d1.z``   101.0 mm  height of the pivot joints above the z stage
d3     ``d3.y``    63.1 mm  lateral offset of the pivot joints
d5     ``d5.x``    65.9 mm  length along the needle (instrument)
o1     ``o1.x``     4.5 mm  offset1, along the needle before theta4
o2     ``o2.z``    17.7 mm  offset2, perpendicular to the needle (instrument)
l1     ``l1.z``    29.5 mm  link1, perpendicular to the needle, opposite to o2
l2     ``l2.y``    49.0 mm  link2, sideways in the XY plane (instrument)
====== ========== ========= =====================================================

Instrument parameters (what a new cannula changes): d5, o2, l2.
"""

from __future__ import annotations

from rcmcal.plugin import ArmAccuracy, PlaneSpec, RobotSpec, hookimpl, shipped_urdf

ALIASES = {
    "d1": "d1.z",
    "d3": "d3.y",
    "d5": "d5.x",
    "o1": "o1.x",
    "o2": "o2.z",
    "l1": "l1.z",
    "l2": "l2.y",
}


@hookimpl
def rcmcal_robots() -> list[RobotSpec]:
    return [
        RobotSpec(
            name="eye5dof",
            description="5-DoF ophthalmic SRCM robot of the PKC-RCM paper (x, y, z, theta2, theta4)",
            urdf=shipped_urdf("eye5dof.urdf"),
            tip_frame="needle_tip",
            needle_axis=(0.0, 0.0, 1.0),
            home={},
            aliases=ALIASES,
            instrument_parameters=("d5", "o2", "l2"),
            planes=(PlaneSpec("xz", (0.0, 1.0, 0.0)), PlaneSpec("xy", (0.0, 0.0, 1.0))),
            needle_length_m=0.035,
            rcm_distance_m=0.020,
            # no published accuracy: the vendor-arm default, a conservative assumption (ArmAccuracy)
            arm_accuracy=ArmAccuracy(joint_offset_deg=0.05, link_length_mm=0.1),
        )
    ]
