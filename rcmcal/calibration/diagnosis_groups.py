"""The diagnosis's candidates: which parameters are one and the same error, and how large an
error each may plausibly have.

- **One error.** A revolute joint's zero offset turns its child about the joint axis; so does
  a rotation of the joint's origin about that axis (e.g. the ``yaw`` of an origin whose joint
  turns about its z axis, or the ``pitch`` of an origin rolled by 90 degrees). To first order
  the two are the same error, with the same sensitivity column, so the measurements can never
  tell them apart: the diagnosis reports them as one candidate, the offset named first.
- **Plausible size.** With two planes and three instrument parameters, four readings leave one
  direction the instrument cannot explain, and every parameter with a component along it
  explains it exactly (a tie). What can still tell tied candidates apart is how large an error
  each needs, against what is plausible for it: the arm's accuracy class
  (:class:`rcmcal.robot.spec.ArmAccuracy`: joint offsets and origin rotations of the arm's
  movable joints in degrees, their origins' translations in mm) and, for the tool's fixed
  joints (the instrument's assembly, not calibrated), :data:`ASSEMBLY_MM` /
  :data:`ASSEMBLY_DEG`.

Units: the model's SI values inside; sizes in mm or degrees (the user units).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from rcmcal.robot.model import RobotModel
from rcmcal.robot.spec import ArmAccuracy

#: The plausible error of a fixed (tool) joint's parameter that is not calibrated: the
#: instrument's assembly, as wide as the simulator's random assembly (mm, degrees).
ASSEMBLY_MM = 3.0
ASSEMBLY_DEG = 3.0
#: An origin rotation turns about the joint axis when its rotation vector is this close to
#: parallel to the axis (the sine of the angle between them: 0.06 degrees, so that a URDF's
#: rounded 1.5708 for a right angle still counts).
PARALLEL = 1e-3
_ROTATIONS = ("roll", "pitch", "yaw")
_STEP = 1e-6  #: rad, the finite difference of an origin rotation


def equivalents(model: RobotModel, names: Sequence[str]) -> dict[str, tuple[str, ...]]:
    """``{joint offset: (origin rotations that are the same error)}`` among ``names`` (URDF
    parameter names), for every revolute (or continuous) joint whose offset is in ``names``
    and has such a rotation; joints without one are left out."""
    present = set(names)
    groups: dict[str, tuple[str, ...]] = {}
    for joint in model.chain:
        offset = f"{joint.name}.offset"
        if joint.type not in ("revolute", "continuous") or offset not in present:
            continue
        same = tuple(
            f"{joint.name}.{c}"
            for c in _ROTATIONS
            if f"{joint.name}.{c}" in present and _turns_about(model, joint.name, c, joint.axis)
        )
        if same:
            groups[offset] = same
    return groups


def _turns_about(model: RobotModel, joint: str, component: str, axis: np.ndarray) -> bool:
    """Whether changing ``joint``'s origin ``component`` turns the child about ``axis`` (in
    the joint's frame), to first order."""
    rpy = np.array([model.values[f"{joint}.{c}"] for c in _ROTATIONS])
    moved = rpy.copy()
    moved[_ROTATIONS.index(component)] += _STEP
    turn = pin.log3(pin.rpy.rpyToMatrix(*rpy).T @ pin.rpy.rpyToMatrix(*moved)) / _STEP
    norm = float(np.linalg.norm(turn))
    unit = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return norm > 0.5 and float(np.linalg.norm(np.cross(turn / norm, unit))) < PARALLEL


def plausible_size(model: RobotModel, name: str, accuracy: ArmAccuracy) -> float:
    """How large an error parameter ``name`` may plausibly have (mm or degrees): the arm's
    class for a movable joint's parameters (offset or origin rotation: ``joint_offset_deg``;
    origin translation or prismatic offset: ``link_length_mm``), the instrument's assembly
    (:data:`ASSEMBLY_MM`, :data:`ASSEMBLY_DEG`) for a fixed joint's."""
    parameter = model.parameter(name)
    if parameter.joint in model.joint_names:
        return accuracy.joint_offset_deg if parameter.is_angular else accuracy.link_length_mm
    return ASSEMBLY_DEG if parameter.is_angular else ASSEMBLY_MM
