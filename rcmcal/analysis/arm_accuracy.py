"""The arm's accuracy class against the tolerance: which arm parameters, within the class the
robot spec declares (:class:`rcmcal.robot.spec.ArmAccuracy`), move the RCM by more than a
stated share of the tolerance.

The instrument's parameters are calibrated; the arm's are not. The arm's parameters are its
movable joints' (the tool's fixed joints belong to the instrument). A parameter's effect per
unit is its column of the analysis's sensitivity matrix (d RCM position, mm, and d deviation,
degrees, per mm or degree of the parameter, by central differences); within the class it is
that times the class (degrees for a revolute joint's offset, mm for a prismatic joint's offset
and for a link's length: a movable joint origin's x, y, z), the largest over the planes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rcmcal.analysis.analyzer import Analysis, Tolerance
from rcmcal.robot.spec import ArmAccuracy

#: Warn when an arm parameter's effect within its class exceeds this share of the tolerance.
ARM_SHARE_OF_TOLERANCE = 0.25
#: The origin components that are a link's length.
LENGTH_COMPONENTS = ("x", "y", "z")
#: Parameters named in the one warning line (the largest first; the rest counted).
NAMED_MOST = 4


@dataclass(frozen=True)
class ArmEffect:
    """One arm parameter's largest effect over the planes within its class."""

    name: str  #: canonical parameter name
    display: str
    size: float  #: the class, mm or deg
    unit: str
    position_mm: float
    deviation_deg: float
    share: float  #: the larger of position / tolerance and deviation / tolerance


def class_size(analysis: Analysis, name: str, accuracy: ArmAccuracy) -> tuple[float, str] | None:
    """The class of arm parameter ``name`` in its user unit (``(0.05, "deg")``), or None when
    the class does not cover it (an instrument parameter, an origin's rotation)."""
    setup = analysis.setup
    parameter = setup.model.parameter(name)
    if name in set(setup.instrument_parameters) or parameter.joint not in setup.model.joint_names:
        return None
    if parameter.component == "offset":
        if parameter.is_angular:
            return accuracy.joint_offset_deg, "deg"
        return accuracy.link_length_mm, "mm"
    if parameter.component in LENGTH_COMPONENTS:
        return accuracy.link_length_mm, "mm"
    return None


def arm_effects(analysis: Analysis, tolerance: Tolerance, accuracy: ArmAccuracy) -> list[ArmEffect]:
    """Every arm parameter the class covers, with its effect within the class (largest over
    the planes) and its share of ``tolerance``, largest share first."""
    setup, rows = analysis.setup, analysis.sensitivity_rows
    matrix = np.abs(np.asarray(analysis.sensitivity, dtype=float))
    position_rows = [i for i, (_, quantity) in enumerate(rows) if quantity == "position_mm"]
    deviation_rows = [i for i, (_, quantity) in enumerate(rows) if quantity == "deviation_deg"]
    effects = []
    for column, name in enumerate(analysis.parameters):
        sized = class_size(analysis, name, accuracy)
        if sized is None or sized[0] == 0:
            continue
        size, unit = sized
        position = float(matrix[position_rows, column].max()) * size
        deviation = float(matrix[deviation_rows, column].max()) * size
        share = max(position / tolerance.position_mm, deviation / tolerance.deviation_deg)
        effects.append(ArmEffect(name, setup.display(name), size, unit, position, deviation, share))
    return sorted(effects, key=lambda e: -e.share)


def arm_accuracy_warnings(
    analysis: Analysis,
    tolerance: Tolerance,
    accuracy: ArmAccuracy,
    share: float = ARM_SHARE_OF_TOLERANCE,
) -> list[str]:
    """One warning line when an arm parameter's effect within ``accuracy`` exceeds ``share``
    of ``tolerance`` (none otherwise)."""
    over = [e for e in arm_effects(analysis, tolerance, accuracy) if e.share > share]
    if not over:
        return []
    named = ", ".join(
        f"{e.display} ({e.size:g} {e.unit}) moves the RCM {e.position_mm:.2f} mm and tilts it "
        f"{e.deviation_deg:.2f} deg, {100 * e.share:.0f} %"
        for e in over[:NAMED_MOST]
    )
    more = f" and {len(over) - NAMED_MOST} more" if len(over) > NAMED_MOST else ""
    return [
        f"arm accuracy class ({accuracy.describe()}): within it {named} of the tolerance "
        f"({tolerance.position_mm:g} mm, {tolerance.deviation_deg:g} deg){more}, over "
        f"{100 * share:.0f} %: the instrument parameters cannot absorb such arm errors; "
        "calibrate the arm, widen the tolerance, or declare the arm's class (arm_accuracy in "
        "the robot spec)"
    ]
