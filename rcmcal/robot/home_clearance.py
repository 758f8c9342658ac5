"""The needle's clearance at a pose: from the robot's base plane and from its own links.

The links' geometry comes from the URDF: each link's ``<collision>`` primitives (or, without
any, its ``<visual>`` ones) become capsules (:func:`primitive_capsule`). A link described only
by meshes (rcmcal reads no mesh) or by nothing gets a capsule of :data:`LINK_RADIUS_M` along
the link's skeleton: from its frame's origin to the origin of each child joint. The needle is
the segment from its hub (the needle length back from the tip) to its tip.

Links rigid with the needle (moved by the same joint: the flange, the holder) and the links of
the body just before it (moved by the joint before: its flange is where the holder sits) are
not checked, as a collision checker skips adjacent bodies. Units: metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rcmcal.robot.model import RobotModel
from rcmcal.robot.rcm import Needle, NeedleState

#: Radius (m) of the capsule around a link's skeleton when the URDF gives it no primitive
#: shape: about a 5 to 10 kg collaborative arm's link (a UR5e's forearm is ~75 mm across).
LINK_RADIUS_M = 0.04


@dataclass(frozen=True)
class Capsule:
    """A capsule on one link: a segment ``a``-``b`` in the link's frame (m), a radius (m),
    and where it comes from (``"collision"``, ``"visual"`` or ``"skeleton"``)."""

    link: str
    frame_id: int
    a: np.ndarray
    b: np.ndarray
    radius_m: float
    source: str


@dataclass(frozen=True)
class Clearance:
    """The needle's clearance (m; negative: it reaches in): the smaller of the base plane's
    and the links', what it is to (``"the base plane"`` or ``"link NAME"``)."""

    clearance_m: float
    to: str
    base_plane_m: float
    links_m: float
    nearest_link: str | None

    def as_dict(self) -> dict[str, object]:
        return {
            "clearance_mm": self.clearance_m * 1e3,
            "to": self.to,
            "base_plane_mm": self.base_plane_m * 1e3,
            "links_mm": None if math.isinf(self.links_m) else self.links_m * 1e3,
            "nearest_link": self.nearest_link,
        }


def _origin(element) -> pin.SE3 | None:
    """An element's ``<origin>`` (identity when it has none; None when it is malformed)."""
    origin = element.find("origin") if element is not None else None
    if origin is None:
        return pin.SE3.Identity()
    try:
        xyz = np.array([float(v) for v in (origin.get("xyz") or "0 0 0").split()])
        rpy = [float(v) for v in (origin.get("rpy") or "0 0 0").split()]
        if xyz.shape != (3,) or len(rpy) != 3 or not np.isfinite([*xyz, *rpy]).all():
            return None
        return pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz)
    except ValueError:
        return None


def primitive_capsule(shape, placement: pin.SE3) -> tuple[np.ndarray, np.ndarray, float] | None:
    """A capsule holding a URDF ``<box>``, ``<cylinder>``, ``<sphere>`` or ``<capsule>`` at
    ``placement`` (in the link's frame): the cylinder's axis (its z) with its radius, the box's
    longest edge through its centre with half the diagonal of the other two, the sphere's
    centre with its radius. None for a mesh or an unknown shape."""
    tag = shape.tag
    try:
        if tag in ("cylinder", "capsule"):
            radius, length = float(shape.get("radius")), float(shape.get("length"))
            axis, extent = 2, [0.0, 0.0, 0.5 * length]
        elif tag == "sphere":
            radius, axis, extent = float(shape.get("radius")), 2, [0.0, 0.0, 0.0]
        elif tag == "box":
            size = np.array([float(v) for v in shape.get("size").split()])
            axis = int(np.argmax(size))
            others = np.delete(size, axis)
            radius = 0.5 * float(np.hypot(*others))
            extent = [0.0, 0.0, 0.0]
            extent[axis] = 0.5 * float(size[axis])
        else:
            return None
    except (TypeError, ValueError, AttributeError):
        return None
    if not (math.isfinite(radius) and radius >= 0):
        return None
    half = placement.rotation @ np.array(extent)
    return placement.translation - half, placement.translation + half, radius


def _link_primitives(link) -> tuple[list[tuple[np.ndarray, np.ndarray, float]], str]:
    """A link element's primitive capsules: its collision shapes, else its visual ones."""
    for kind in ("collision", "visual"):
        found = []
        for element in link.findall(kind):
            geometry = element.find("geometry")
            if geometry is None or not len(geometry):
                continue
            placement = _origin(element)
            capsule = None if placement is None else primitive_capsule(geometry[0], placement)
            if capsule is not None:
                found.append(capsule)
        if found:
            return found, kind
    return [], "skeleton"


def link_capsules(model: RobotModel, needle: Needle) -> list[Capsule]:
    """The capsules of the modelled links the needle is checked against (module docstring)."""
    pin_model = model.model
    tip_joint = pin_model.frames[needle.frame_id].parentJoint
    skipped = {tip_joint, pin_model.parents[tip_joint]} if tip_joint > 0 else {tip_joint}
    links = {link.get("name"): link for link in model.root.findall("link")}
    children: dict[str, list] = {}
    for joint in model.root.findall("joint"):
        parent = joint.find("parent")
        if parent is not None:
            children.setdefault(parent.get("link"), []).append(joint)
    capsules = []
    for fid, frame in enumerate(pin_model.frames):
        if frame.type != pin.FrameType.BODY or frame.parentJoint in skipped:
            continue
        link = links.get(frame.name)
        shapes, source = _link_primitives(link) if link is not None else ([], "skeleton")
        if not shapes:
            for joint in children.get(frame.name, []):
                child = joint.find("child")
                placement = _origin(joint)
                if (
                    child is None
                    or placement is None
                    or not pin_model.existFrame(child.get("link"))
                ):
                    continue
                shapes.append((np.zeros(3), placement.translation.copy(), LINK_RADIUS_M))
        capsules += [Capsule(frame.name, fid, a, b, r, source) for a, b, r in shapes]
    return capsules


def segment_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> float:
    """The shortest distance (m) between segments ``p0``-``p1`` and ``q0``-``q1``."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = float(d1 @ d1), float(d2 @ d2), float(d2 @ r)
    if a < 1e-18 and e < 1e-18:
        return float(np.linalg.norm(r))
    if a < 1e-18:
        s, t = 0.0, min(max(f / e, 0.0), 1.0)
    else:
        c = float(d1 @ r)
        if e < 1e-18:
            s, t = min(max(-c / a, 0.0), 1.0), 0.0
        else:
            b = float(d1 @ d2)
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > 1e-18 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                s, t = min(max(-c / a, 0.0), 1.0), 0.0
            elif t > 1.0:
                s, t = min(max((b - c) / a, 0.0), 1.0), 1.0
    return float(np.linalg.norm(p0 + s * d1 - (q0 + t * d2)))


def base_side(model: RobotModel) -> float:
    """+1 when the robot stands on the base's xy plane (its first joint above it), else -1."""
    return 1.0 if model.model.jointPlacements[1].translation[2] >= 0 else -1.0


def needle_clearance(
    model: RobotModel,
    needle: Needle,
    q: np.ndarray,
    needle_length_m: float,
    capsules: list[Capsule] | None = None,
) -> Clearance:
    """The clearance of the needle (hub to tip) at ``q`` from the base's xy plane (on the
    robot's side) and from ``capsules`` (default: :func:`link_capsules`)."""
    capsules = link_capsules(model, needle) if capsules is None else capsules
    state: NeedleState = needle.state(q)  # also places every joint (forward kinematics)
    hub = state.point_at(needle_length_m)
    side = base_side(model)
    base = float(min(side * state.tip[2], side * hub[2]))
    links, nearest = math.inf, None
    data, frames = model.data, model.model.frames
    for capsule in capsules:
        frame = frames[capsule.frame_id]
        placement = data.oMi[frame.parentJoint] * frame.placement
        a = placement.rotation @ capsule.a + placement.translation
        b = placement.rotation @ capsule.b + placement.translation
        gap = segment_distance(hub, state.tip, a, b) - capsule.radius_m
        if gap < links:
            links, nearest = gap, capsule.link
    if base <= links:
        return Clearance(base, "the base plane", base, links, nearest)
    return Clearance(links, f"link {nearest}", base, links, nearest)
