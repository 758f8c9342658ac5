"""The Pinocchio model of a URDF chain, built from the kinematic part of the file only.

Pinocchio reads a copy of the chain without meshes or mimic tags (the robot maps mimic joints
itself), with continuous joints as bounded revolute ones, so that every movable joint has
exactly one configuration coordinate. Units: SI (m, rad).
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence

import pinocchio as pin

from rcmcal.errors import RobotModelError
from rcmcal.robot.urdf_joints import JointInfo
from rcmcal.robot.urdf_xml import kinematic_copy

#: Range given to continuous joints in the Pinocchio model (they become bounded revolute joints
#: so that every movable joint has exactly one configuration coordinate), radians.
CONTINUOUS_RANGE_RAD = 4 * math.pi


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """File descriptor 2 to the null device while the block runs (urdfdom, inside Pinocchio,
    prints its own messages there; rcmcal reports one line), then restored. Python's own
    ``sys.stderr`` is flushed first, so nothing of ours is lost."""
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no such descriptor (a daemon): nothing to silence
        yield
        return
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def build_chain_model(
    root: ET.Element, joints: Sequence[JointInfo], root_link: str, source: str
) -> pin.Model:
    """The Pinocchio model of ``joints`` (from ``root_link``) of the URDF ``root``. Raises
    :class:`RobotModelError` naming ``source`` when Pinocchio cannot build it."""
    try:
        with _quiet_stderr():
            model = pin.buildModelFromXML(kinematic_xml(root, joints, root_link))
    except (RuntimeError, ValueError) as exc:
        raise RobotModelError(f"Pinocchio cannot build {source}: {exc}") from None
    if model.nq != model.nv:
        raise RobotModelError(f"{source}: unsupported joint types (nq != nv)")
    return model


def kinematic_xml(root: ET.Element, joints: Sequence[JointInfo], root_link: str) -> str:
    """The chain as Pinocchio needs it: no meshes, no mimic, continuous joints bounded."""
    robot = kinematic_copy(root)
    on_chain = {j.name for j in joints}
    links = {root_link} | {j.child for j in joints}
    for link in robot.findall("link"):
        if link.get("name") not in links:
            robot.remove(link)
    for joint in robot.findall("joint"):
        if joint.get("name") not in on_chain:
            robot.remove(joint)
            continue
        mimic = joint.find("mimic")
        if mimic is not None:
            joint.remove(mimic)
        if joint.get("type") == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ET.SubElement(joint, "limit", effort="1", velocity="1")
            limit.set("lower", repr(-CONTINUOUS_RANGE_RAD))
            limit.set("upper", repr(CONTINUOUS_RANGE_RAD))
    return ET.tostring(robot, encoding="unicode")
