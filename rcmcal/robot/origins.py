"""A URDF's kinematic parameters: the joint origins, read from the file, composed into the
Pinocchio model's placements, and written back.

Kinematic parameters are every chain joint origin's ``x y z roll pitch yaw`` and a zero
``offset`` of every movable joint, named ``<joint>.<component>``. Pinocchio merges fixed joints
into frames, so :class:`Placements` re-composes the joint and frame placements from the origins
itself: a perturbed copy needs no re-parsing, and fixed-joint parameters work. Units: SI (m,
rad), as in URDF.
"""

from __future__ import annotations

import copy
import io
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rcmcal.robot.urdf_joints import JointInfo
from rcmcal.robot.urdf_xml import floats

ORIGIN_COMPONENTS = ("x", "y", "z", "roll", "pitch", "yaw")
COMPONENTS = ORIGIN_COMPONENTS + ("offset",)


@dataclass(frozen=True)
class Parameter:
    """One kinematic parameter of a URDF.

    ``unit`` is ``"m"`` for translations and prismatic offsets, ``"rad"`` otherwise.
    """

    name: str
    joint: str
    component: str
    unit: str
    nominal: float

    @property
    def is_angular(self) -> bool:
        return self.unit == "rad"


def read_parameters(
    root: ET.Element, joints: Sequence[JointInfo], source: str
) -> Iterator[Parameter]:
    """The parameters of ``joints`` (the modelled chain) at their values in the URDF ``root``."""
    elements = {e.get("name"): e for e in root.findall("joint")}
    for joint in joints:
        origin = elements[joint.name].find("origin")
        where = f"joint {joint.name!r} origin"
        xyz = floats(None if origin is None else origin.get("xyz"), 3, where, source)
        rpy = floats(None if origin is None else origin.get("rpy"), 3, where, source)
        for component, value in zip(ORIGIN_COMPONENTS, xyz + rpy):
            unit = "m" if component in ("x", "y", "z") else "rad"
            yield Parameter(f"{joint.name}.{component}", joint.name, component, unit, value)
        if joint.movable:
            unit = "m" if joint.type == "prismatic" else "rad"
            yield Parameter(f"{joint.name}.offset", joint.name, "offset", unit, 0.0)


def origin_transform(
    x: float, y: float, z: float, roll: float, pitch: float, yaw: float
) -> pin.SE3:
    """The URDF origin transform (translation, then fixed-axis roll-pitch-yaw)."""
    return pin.SE3(pin.rpy.rpyToMatrix(roll, pitch, yaw), np.array([x, y, z]))


def joint_origin(values: Mapping[str, float], joint: str) -> pin.SE3:
    """The origin of ``joint`` at the parameter ``values``."""
    return origin_transform(*(values[f"{joint}.{c}"] for c in ORIGIN_COMPONENTS))


def offset_motion(values: Mapping[str, float], joint: JointInfo) -> pin.SE3:
    """The motion of ``joint``'s zero offset (identity for a zero offset)."""
    offset = values[f"{joint.name}.offset"]
    if offset == 0.0:
        return pin.SE3.Identity()
    if joint.type == "prismatic":
        return pin.SE3(np.eye(3), joint.axis * offset)
    return pin.SE3(pin.exp3(joint.axis * offset), np.zeros(3))


#: One joint of a chain with its Pinocchio joint id (movable) or the frames it places (fixed).
_Step = tuple[JointInfo, int, tuple[int, ...]]


@dataclass(frozen=True)
class Placements:
    """Where each link of a Pinocchio model sits: link -> (the Pinocchio joint id it moves
    with, its placement in that joint's frame), from the parameter values; and the plan that
    composes them (the joints, root side first)."""

    plan: tuple[_Step, ...]
    poses: Mapping[str, tuple[int, pin.SE3]]

    @classmethod
    def compose(
        cls,
        model: pin.Model,
        ordered: Sequence[JointInfo],
        root_link: str,
        values: Mapping[str, float],
    ) -> Placements:
        """Set every joint and frame placement of ``model`` from ``values`` (``ordered``: the
        joints, each after the joint of its parent link)."""
        start = cls(_placement_plan(model, ordered), {root_link: (0, pin.SE3.Identity())})
        return start._apply(model, values, None)

    def update(
        self, model: pin.Model, values: Mapping[str, float], changed: set[str]
    ) -> Placements:
        """Re-compose the placements of ``model`` (a copy of the one composed) that the
        ``changed`` joints move (a movable joint's placement is relative to the previous
        movable joint, so a change stops there)."""
        return self._apply(model, values, changed)

    def _apply(
        self, model: pin.Model, values: Mapping[str, float], changed: set[str] | None
    ) -> Placements:
        poses, dirty = dict(self.poses), set()
        for joint, jid, frame_ids in self.plan:
            if changed is not None and joint.name not in changed and joint.parent not in dirty:
                continue
            parent_id, parent_pose = poses[joint.parent]
            placement = parent_pose * joint_origin(values, joint.name)
            if joint.movable:
                model.jointPlacements[jid] = placement * offset_motion(values, joint)
                poses[joint.child] = (jid, pin.SE3.Identity())
                continue
            poses[joint.child] = (parent_id, placement)
            dirty.add(joint.child)
            for fid in frame_ids:
                frame = model.frames[fid]
                frame.placement = placement
                model.frames[fid] = frame
        return Placements(self.plan, poses)


def _placement_plan(model: pin.Model, ordered: Sequence[JointInfo]) -> tuple[_Step, ...]:
    """Each joint, root side first, with its Pinocchio joint id (movable) or the ids of the
    frames it places (fixed: its own frame and its child link's)."""
    plan = []
    for joint in ordered:
        if joint.movable:
            plan.append((joint, model.getJointId(joint.name), ()))
            continue
        frames = tuple(
            model.getFrameId(name, kind)
            for name, kind in (
                (joint.name, pin.FrameType.FIXED_JOINT),
                (joint.child, pin.FrameType.BODY),
            )
            if model.existFrame(name, kind)
        )
        plan.append((joint, 0, frames))
    return tuple(plan)


def _fmt(value: float) -> str:
    return repr(float(value))


def write_urdf(
    tree: ET.ElementTree, joints: Sequence[JointInfo], values: Mapping[str, float]
) -> str:
    """The URDF text of ``tree`` with the origins of ``joints`` (the modelled chain) at the
    parameter ``values``, joint offsets folded into the origins; other joints unchanged.

    A joint's zero offset has no URDF field; ``origin * J(offset) = origin'`` holds exactly
    for revolute and prismatic joints, so it is written into the origin and reads back as
    offset 0 with the same kinematics.
    """
    tree = copy.deepcopy(tree)
    by_name = {j.name: j for j in joints}
    for element in tree.getroot().findall("joint"):
        name = element.get("name")
        joint = by_name.get(name)
        if joint is None:  # off the chain: not modelled, written unchanged
            continue
        placement = joint_origin(values, name)
        if joint.movable and values[f"{name}.offset"] != 0.0:
            placement = placement * offset_motion(values, joint)
            xyz, rpy = placement.translation, pin.rpy.matrixToRpy(placement.rotation)
        else:
            xyz = [values[f"{name}.{c}"] for c in ("x", "y", "z")]
            rpy = [values[f"{name}.{c}"] for c in ("roll", "pitch", "yaw")]
        origin = element.find("origin")
        if origin is None:
            origin = ET.Element("origin")
            element.insert(0, origin)
        origin.set("xyz", " ".join(_fmt(v) for v in xyz))
        origin.set("rpy", " ".join(_fmt(v) for v in rpy))
    buffer = io.StringIO()
    tree.write(buffer, encoding="unicode", xml_declaration=True)
    return buffer.getvalue() + "\n"
