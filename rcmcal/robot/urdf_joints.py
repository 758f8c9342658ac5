"""A URDF's joints and links as a checked tree, and the chain from its root to a frame.

:func:`read_structure` checks what Pinocchio (whose C++ parser can crash or loop on a bad tree)
must never see: one root, one parent per link, no cycle, every link reachable, finite numbers,
limits ordered, mimic joints well-formed. Units: SI (m, rad), as in URDF.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from rcmcal.errors import RobotModelError
from rcmcal.robot.urdf_xml import check_numbers, floats, number

MOVABLE_TYPES = ("revolute", "continuous", "prismatic")
JOINT_TYPES = MOVABLE_TYPES + ("fixed",)


@dataclass(frozen=True)
class Mimic:
    """``value = multiplier * value(joint) + offset`` (URDF ``<mimic>``)."""

    joint: str
    multiplier: float
    offset: float


@dataclass(frozen=True)
class JointInfo:
    """One URDF joint as read and checked (axis normalised for movable joints, SI units).

    ``lower``/``upper`` are infinite where the URDF gives no position limit (fixed, continuous);
    ``velocity`` is the URDF velocity limit (m/s or rad/s), infinite when absent or zero.
    """

    name: str
    type: str
    parent: str
    child: str
    axis: np.ndarray
    lower: float
    upper: float
    velocity: float = math.inf
    mimic: Mimic | None = None

    @property
    def movable(self) -> bool:
        return self.type in MOVABLE_TYPES


def _named(root: ET.Element, tag: str, source: str) -> list[ET.Element]:
    elements, seen = root.findall(tag), set()
    for element in elements:
        name = element.get("name")
        if not name:
            raise RobotModelError(f"{source}: a <{tag}> has no name")
        if name in seen:
            raise RobotModelError(f"{source}: two <{tag}> elements are named {name!r}")
        seen.add(name)
    return elements


def _read_joint(element: ET.Element, links: set[str], source: str) -> JointInfo:
    name, kind = element.get("name"), element.get("type")
    where = f"joint {name!r}"
    if kind in ("floating", "planar"):
        raise RobotModelError(
            f"{source}: {where} is {kind}; only revolute, continuous, prismatic and fixed "
            "joints are supported"
        )
    if kind not in JOINT_TYPES:
        raise RobotModelError(f"{source}: {where} has unknown type {kind!r}")
    ends = []
    for tag in ("parent", "child"):
        end = element.find(tag)
        link = None if end is None else end.get("link")
        if not link:
            raise RobotModelError(f"{source}: {where} has no <{tag} link=...>")
        if link not in links:
            raise RobotModelError(f"{source}: {where}: {tag} link {link!r} is not defined")
        ends.append(link)
    if ends[0] == ends[1]:
        raise RobotModelError(f"{source}: {where} joins link {ends[0]!r} to itself")
    axis_el = element.find("axis")
    axis = np.array(
        floats(None if axis_el is None else axis_el.get("xyz"), 3, f"{where} axis", source)
        if axis_el is not None and axis_el.get("xyz") is not None
        else [1.0, 0.0, 0.0]
    )
    lower, upper, velocity = _limits(element, kind, where, source)
    if kind in MOVABLE_TYPES:
        norm = float(np.linalg.norm(axis))
        if norm < 1e-12:
            raise RobotModelError(f"{source}: {where} has a zero axis")
        axis = axis / norm
    # a fixed joint's <mimic> (PAL's TALOS gripper) is ignored, as Pinocchio and ROS do
    mimic = _mimic(element) if kind in MOVABLE_TYPES else None
    return JointInfo(name, kind, ends[0], ends[1], axis, lower, upper, velocity, mimic)


def _limits(element: ET.Element, kind: str, where: str, source: str) -> tuple[float, float, float]:
    limit = element.find("limit")
    if kind in ("revolute", "prismatic") and limit is None:
        raise RobotModelError(f"{source}: {kind} {where} has no <limit> element")
    if limit is None:
        return -math.inf, math.inf, math.inf
    velocity = number(limit, "velocity", f"{where} <limit>", source, 0.0)
    if velocity < 0:
        raise RobotModelError(f"{source}: {where} <limit velocity> is negative: {velocity:g}")
    velocity = velocity if velocity > 0 else math.inf
    if kind not in ("revolute", "prismatic"):
        return -math.inf, math.inf, velocity
    lower = number(limit, "lower", f"{where} <limit>", source, 0.0)
    upper = number(limit, "upper", f"{where} <limit>", source, 0.0)
    if lower > upper:
        raise RobotModelError(
            f"{source}: {where} <limit>: lower {lower:g} is above upper {upper:g}"
        )
    return lower, upper, velocity


def _mimic(element: ET.Element) -> Mimic | None:
    mimic = element.find("mimic")
    if mimic is None:
        return None
    where = f"joint {element.get('name')!r} <mimic>"
    return Mimic(
        mimic.get("joint") or "",
        number(mimic, "multiplier", where, "", 1.0),
        number(mimic, "offset", where, "", 0.0),
    )


def read_structure(root: ET.Element, source: str) -> tuple[list[JointInfo], str]:
    """The checked joints (in file order) and the root link of a URDF tree.

    Raises :class:`RobotModelError` naming the file, the element and the value.
    """
    check_numbers(root, source)
    links = [link.get("name") for link in _named(root, "link", source)]
    if not links:
        raise RobotModelError(f"{source}: the URDF defines no <link>")
    link_set = set(links)
    joints = [_read_joint(e, link_set, source) for e in _named(root, "joint", source)]
    parent_of: dict[str, JointInfo] = {}
    for joint in joints:
        if joint.child in parent_of:
            raise RobotModelError(
                f"{source}: link {joint.child!r} has two parents (joints "
                f"{parent_of[joint.child].name!r} and {joint.name!r}); a URDF is a tree"
            )
        parent_of[joint.child] = joint
    roots = [link for link in links if link not in parent_of]
    if not roots:
        raise RobotModelError(
            f"{source}: no root link: every link is a joint's child "
            f"({_cycle_text(parent_of, set())})"
        )
    reachable = _reachable(roots[0], joints)
    if len(roots) > 1:
        raise RobotModelError(
            f"{source}: {len(roots)} root links ({listed(roots)}); every link but one must be "
            "a joint's child"
        )
    if len(reachable) < len(links):
        raise RobotModelError(
            f"{source}: links not connected to the root {roots[0]!r}: "
            f"{_cycle_text(parent_of, reachable)}"
        )
    _check_mimics(joints, source)
    return joints, roots[0]


def _reachable(root: str, joints: Iterable[JointInfo]) -> set[str]:
    children: dict[str, list[str]] = {}
    for joint in joints:
        children.setdefault(joint.parent, []).append(joint.child)
    seen, stack = {root}, [root]
    while stack:
        for child in children.get(stack.pop(), ()):
            if child not in seen:
                seen.add(child)
                stack.append(child)
    return seen


def _cycle_text(parent_of: dict[str, JointInfo], reachable: set[str]) -> str:
    """A cycle of links, walking up from a link the root does not reach (each link has at most
    one parent, so the walk must close a cycle)."""
    start = next(link for link in parent_of if link not in reachable)
    path, seen, link = [], set(), start
    while link not in seen:
        path.append(link)
        seen.add(link)
        link = parent_of[link].parent
    cycle = path[path.index(link) :][::-1]
    shown = cycle if len(cycle) <= 6 else [*cycle[:3], "...", *cycle[-2:]]
    text = " -> ".join(n if n == "..." else repr(n) for n in [*shown, cycle[0]])
    return f"a cycle of {len(cycle)} links {text}"


def listed(names: list[str], most: int = 5) -> str:
    """The first ``most`` of ``names``, quoted and comma-separated, then the count of all."""
    shown = ", ".join(repr(n) for n in names[:most])
    return shown + (f", ... ({len(names)} in all)" if len(names) > most else "")


def _check_mimics(joints: list[JointInfo], source: str) -> None:
    by_name = {j.name: j for j in joints}
    for joint in joints:
        if joint.mimic is None:
            continue
        leader = by_name.get(joint.mimic.joint)
        if leader is None or not leader.movable:
            raise RobotModelError(
                f"{source}: joint {joint.name!r} mimics {joint.mimic.joint!r}, which is not a "
                "movable joint of the file"
            )
        if leader.mimic is not None:
            raise RobotModelError(
                f"{source}: joint {joint.name!r} mimics {leader.name!r}, itself a mimic joint; "
                "rcmcal models one level of mimicking"
            )


# -- the chain to the tip ----------------------------------------------------------------------


def chain_to(frame: str, joints: list[JointInfo], source: str) -> list[JointInfo]:
    """The joints from the root to ``frame`` (a link, else a joint: up to its child), root first.

    Raises :class:`RobotModelError` when no link or joint has that name.
    """
    by_name = {j.name: j for j in joints}
    parent_of = {j.child: j for j in joints}
    links = {j.parent for j in joints} | set(parent_of)
    if frame in links:  # a link first, as Pinocchio's frames: a joint may share its name
        link = frame
    elif frame in by_name:
        link = by_name[frame].child
    else:
        last = [j.child for j in joints][-5:]
        raise RobotModelError(
            f"frame {frame!r} does not exist in {source} (last links: {', '.join(last)}); "
            "give an existing link or joint as the tip frame"
        )
    chain = []
    while link in parent_of:
        chain.append(parent_of[link])
        link = parent_of[link].parent
    return chain[::-1]
