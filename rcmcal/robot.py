"""A robot loaded from URDF, with named kinematic parameters and Pinocchio kinematics.

yourdfpy parses and checks the file's structure; Pinocchio computes the kinematics. Units are SI
(m, rad) as in URDF.

Kinematic parameters are every joint origin's ``x y z roll pitch yaw`` and a zero ``offset`` of
every movable joint, named ``<joint>.<component>``. Pinocchio merges fixed joints into frames,
so a perturbed copy re-composes the joint and frame placements from the URDF origins itself
(:meth:`RobotModel.with_values`): no re-parsing, and fixed-joint parameters work.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import io
import logging
import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from rcmcal.errors import RobotModelError

ORIGIN_COMPONENTS = ("x", "y", "z", "roll", "pitch", "yaw")
COMPONENTS = ORIGIN_COMPONENTS + ("offset",)
MOVABLE_TYPES = ("revolute", "continuous", "prismatic")
#: Range given to continuous joints in the Pinocchio model (they become bounded revolute joints
#: so that every movable joint has exactly one configuration coordinate), radians.
CONTINUOUS_RANGE_RAD = 4 * math.pi


def shipped_urdf(filename: str) -> str:
    """Path of a URDF shipped in ``robots/urdf/`` (works in editable installs and wheels)."""
    path = resources.files("rcmcal_robots") / "urdf" / filename
    if not path.is_file():
        raise RobotModelError(f"shipped URDF {filename!r} is missing from the installation")
    return str(path)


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


@dataclass(frozen=True)
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    axis: np.ndarray
    lower: float
    upper: float


def _floats(text: str | None, count: int, what: str) -> list[float]:
    if text is None:
        return [0.0] * count
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        raise RobotModelError(f"{what}: not numbers: {text!r}") from None
    if len(values) != count:
        raise RobotModelError(f"{what}: expected {count} numbers, got {text!r}")
    return values


def _fmt(value: float) -> str:
    return repr(float(value))


def origin_transform(
    x: float, y: float, z: float, roll: float, pitch: float, yaw: float
) -> pin.SE3:
    """The URDF origin transform (translation, then fixed-axis roll-pitch-yaw)."""
    return pin.SE3(pin.rpy.rpyToMatrix(roll, pitch, yaw), np.array([x, y, z]))


class RobotModel:
    """A URDF robot: parameters, Pinocchio model, joint limits; cheap perturbed copies.

    Build it with :meth:`load` (file) or :meth:`from_xml` (string).
    """

    def __init__(self, tree: ET.ElementTree, source: str) -> None:
        self._tree = tree
        self.source = source
        root = tree.getroot()
        if root.tag != "robot":
            raise RobotModelError(
                f"{source}: not a URDF (root element <{root.tag}>, expected <robot>)"
            )
        self.name = root.get("name", "robot")
        self._joints, self._root_link = self._read_structure(root)
        self.parameters: tuple[Parameter, ...] = tuple(self._read_parameters(root))
        self._by_name = {p.name: p for p in self.parameters}
        self.values: dict[str, float] = {p.name: p.nominal for p in self.parameters}
        self.model = self._build_pinocchio(root)
        self.data = self.model.createData()
        self.joint_names: tuple[str, ...] = tuple(self.model.names[1:])
        movable = {j.name: j for j in self._joints if j.type in MOVABLE_TYPES}
        self.lower = np.array([movable[n].lower for n in self.joint_names])
        self.upper = np.array([movable[n].upper for n in self.joint_names])
        self._link_parent_joint = {j.child: j for j in self._joints}
        self.checksum = hashlib.sha256(self._structure_text().encode()).hexdigest()

    # -- loading -------------------------------------------------------------------------

    @classmethod
    def load(cls, path: str | Path) -> RobotModel:
        """Load a URDF file. Raises :class:`RobotModelError` with a one-line reason."""
        path = Path(path)
        if not path.exists():
            raise RobotModelError(f"URDF file not found: {path}")
        if not path.is_file():
            raise RobotModelError(f"not a file: {path}")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise RobotModelError(f"cannot read URDF {path}: {exc}") from None
        return cls.from_xml(text, source=str(path))

    @classmethod
    def from_xml(cls, text: str, source: str = "<string>") -> RobotModel:
        try:
            parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
            tree = ET.ElementTree(ET.fromstring(text, parser=parser))
        except ET.ParseError as exc:
            raise RobotModelError(f"malformed URDF {source}: {exc}") from None
        if tree.getroot().tag != "robot":
            raise RobotModelError(
                f"{source}: not a URDF (root element <{tree.getroot().tag}>, expected <robot>)"
            )
        _check_with_yourdfpy(text, source)
        return cls(tree, source)

    def _read_structure(self, root: ET.Element) -> tuple[list[_Joint], str]:
        links = [link.get("name") for link in root.findall("link")]
        joints: list[_Joint] = []
        for element in root.findall("joint"):
            name, kind = element.get("name"), element.get("type")
            parent, child = element.find("parent"), element.find("child")
            if not name or parent is None or child is None:
                raise RobotModelError(f"{self.source}: a joint lacks its name, parent or child")
            if kind in ("floating", "planar"):
                raise RobotModelError(
                    f"{self.source}: joint {name!r} is {kind}; only revolute, continuous, "
                    "prismatic and fixed joints are supported"
                )
            if kind not in MOVABLE_TYPES + ("fixed",):
                raise RobotModelError(f"{self.source}: joint {name!r} has unknown type {kind!r}")
            axis_el = element.find("axis")
            axis = np.array(
                _floats(None if axis_el is None else axis_el.get("xyz"), 3, name)
                if axis_el is not None
                else [1.0, 0.0, 0.0]
            )
            if kind in MOVABLE_TYPES:
                norm = np.linalg.norm(axis)
                if norm < 1e-12:
                    raise RobotModelError(f"{self.source}: joint {name!r} has a zero axis")
                axis = axis / norm
            lower, upper = -math.inf, math.inf
            limit = element.find("limit")
            if kind in ("revolute", "prismatic") and limit is None:
                raise RobotModelError(
                    f"{self.source}: {kind} joint {name!r} has no <limit> element"
                )
            if parent.get("link") not in links or child.get("link") not in links:
                raise RobotModelError(
                    f"{self.source}: joint {name!r} refers to a link that is not defined "
                    f"({parent.get('link')!r} -> {child.get('link')!r})"
                )
            if kind in ("revolute", "prismatic") and limit is not None:
                lower = float(limit.get("lower", "0"))
                upper = float(limit.get("upper", "0"))
            if kind == "continuous":
                lower, upper = -CONTINUOUS_RANGE_RAD, CONTINUOUS_RANGE_RAD
            if element.find("mimic") is not None:
                kind = "fixed"  # mimic joints (gripper fingers) are frozen at their zero
                lower, upper = -math.inf, math.inf
            joints.append(
                _Joint(name, kind, parent.get("link"), child.get("link"), axis, lower, upper)
            )
        children = {j.child for j in joints}
        roots = [link for link in links if link not in children]
        if len(roots) != 1:
            raise RobotModelError(f"{self.source}: expected one root link, found {roots or 'none'}")
        if not any(j.type in MOVABLE_TYPES for j in joints):
            raise RobotModelError(f"{self.source}: the URDF has no movable joints")
        return joints, roots[0]

    def _read_parameters(self, root: ET.Element) -> Iterable[Parameter]:
        kinds = {j.name: j.type for j in self._joints}
        for element in root.findall("joint"):
            name = element.get("name")
            origin = element.find("origin")
            xyz = _floats(
                None if origin is None else origin.get("xyz"), 3, f"joint {name} origin xyz"
            )
            rpy = _floats(
                None if origin is None else origin.get("rpy"), 3, f"joint {name} origin rpy"
            )
            for component, value in zip(ORIGIN_COMPONENTS, xyz + rpy):
                unit = "m" if component in ("x", "y", "z") else "rad"
                yield Parameter(f"{name}.{component}", name, component, unit, value)
            if kinds[name] in MOVABLE_TYPES:
                unit = "m" if kinds[name] == "prismatic" else "rad"
                yield Parameter(f"{name}.offset", name, "offset", unit, 0.0)

    def _kinematic_xml(self, root: ET.Element) -> str:
        """The URDF reduced to what Pinocchio needs: no meshes, continuous joints bounded."""
        robot = copy.deepcopy(root)
        for link in robot.findall("link"):
            for tag in ("visual", "collision"):
                for element in link.findall(tag):
                    link.remove(element)
        for joint in robot.findall("joint"):
            mimic = joint.find("mimic")
            if mimic is not None:
                joint.remove(mimic)
                joint.set("type", "fixed")
            if joint.get("type") == "continuous":
                joint.set("type", "revolute")
                limit = joint.find("limit")
                if limit is None:
                    limit = ET.SubElement(joint, "limit", effort="1", velocity="1")
                limit.set("lower", _fmt(-CONTINUOUS_RANGE_RAD))
                limit.set("upper", _fmt(CONTINUOUS_RANGE_RAD))
        return ET.tostring(robot, encoding="unicode")

    def _build_pinocchio(self, root: ET.Element) -> pin.Model:
        try:
            with _quiet_native_stderr():  # urdfdom prints its own messages; we report one line
                model = pin.buildModelFromXML(self._kinematic_xml(root))
        except (RuntimeError, ValueError) as exc:
            raise RobotModelError(f"Pinocchio cannot build {self.source}: {exc}") from None
        if model.nq != model.nv:
            raise RobotModelError(f"{self.source}: unsupported joint types (nq != nv)")
        return model

    def _structure_text(self) -> str:
        rows = [
            f"{j.name}|{j.type}|{j.parent}|{j.child}|{j.axis.round(12).tolist()}"
            for j in self._joints
        ]
        return "\n".join(rows)

    # -- parameters ----------------------------------------------------------------------

    def parameter(self, name: str) -> Parameter:
        try:
            return self._by_name[name]
        except KeyError:
            raise RobotModelError(
                f"unknown parameter {name!r} (use <joint>.<component>, component one of "
                f"{', '.join(COMPONENTS)}, or a robot alias)"
            ) from None

    def movable_joint(self, name: str) -> _Joint:
        for joint in self._joints:
            if joint.name == name and joint.type in MOVABLE_TYPES:
                return joint
        raise RobotModelError(f"unknown movable joint {name!r}")

    def with_values(self, changes: Mapping[str, float]) -> RobotModel:
        """A copy with parameters set to absolute values (SI). Costs a model copy, no parsing."""
        clone = copy.copy(self)
        clone.values = dict(self.values)
        for name, value in changes.items():
            self.parameter(name)
            clone.values[name] = float(value)
        clone.model = pin.Model(self.model)
        clone._apply_placements()
        clone.data = clone.model.createData()
        return clone

    def with_deltas(self, deltas: Mapping[str, float]) -> RobotModel:
        """A copy with parameters changed by ``deltas`` (SI)."""
        return self.with_values(
            {n: self.values[n] + d for n, d in deltas.items() if self.parameter(n)}
        )

    def _origin(self, joint: str) -> pin.SE3:
        v = self.values
        return origin_transform(*(v[f"{joint}.{c}"] for c in ORIGIN_COMPONENTS))

    def _offset_motion(self, joint: _Joint) -> pin.SE3:
        offset = self.values[f"{joint.name}.offset"]
        if offset == 0.0:
            return pin.SE3.Identity()
        if joint.type == "prismatic":
            return pin.SE3(np.eye(3), joint.axis * offset)
        return pin.SE3(pin.exp3(joint.axis * offset), np.zeros(3))

    def _apply_placements(self) -> None:
        """Re-compose every joint and frame placement from the URDF origins (fixed joints too)."""
        model = self.model
        # link -> (Pinocchio joint id it moves with, its placement in that joint's frame)
        poses: dict[str, tuple[int, pin.SE3]] = {self._root_link: (0, pin.SE3.Identity())}
        pending = list(self._joints)
        while pending:
            progressed = False
            for joint in list(pending):
                if joint.parent not in poses:
                    continue
                pending.remove(joint)
                progressed = True
                parent_id, parent_pose = poses[joint.parent]
                placement = parent_pose * self._origin(joint.name)
                if joint.type in MOVABLE_TYPES:
                    jid = model.getJointId(joint.name)
                    model.jointPlacements[jid] = placement * self._offset_motion(joint)
                    poses[joint.child] = (jid, pin.SE3.Identity())
                else:
                    poses[joint.child] = (parent_id, placement)
                    for frame_name, kind in (
                        (joint.name, pin.FrameType.FIXED_JOINT),
                        (joint.child, pin.FrameType.BODY),
                    ):
                        if model.existFrame(frame_name, kind):
                            fid = model.getFrameId(frame_name, kind)
                            frame = model.frames[fid]
                            frame.placement = placement
                            model.frames[fid] = frame
            if not progressed:
                raise RobotModelError(f"{self.source}: joints do not form a tree")

    # -- kinematics ----------------------------------------------------------------------

    @property
    def dof(self) -> int:
        return self.model.nq

    def frame_id(self, name: str) -> int:
        """Id of the frame ``name``: a link's body frame first, else a joint's frame."""
        for kind in (
            pin.FrameType.BODY,
            pin.FrameType.FIXED_JOINT,
            pin.FrameType.JOINT,
            pin.FrameType.OP_FRAME,
        ):
            if self.model.existFrame(name, kind):
                return self.model.getFrameId(name, kind)
        raise RobotModelError(
            f"frame {name!r} does not exist in {self.source} (last links: "
            f"{', '.join(self.link_names()[-5:])}); give an existing link with --tip-frame"
        )

    def link_names(self) -> list[str]:
        return [self._root_link] + [j.child for j in self._joints]

    def longest_chain_end(self) -> str:
        """The link at the end of the longest chain from the root (ties: the later link)."""
        depth = {self._root_link: 0}
        for joint in self._ordered_joints():
            depth[joint.child] = depth[joint.parent] + 1
        best = max(depth.values())
        return [link for link, d in depth.items() if d == best][-1]

    def _ordered_joints(self) -> list[_Joint]:
        ordered, known, pending = [], {self._root_link}, list(self._joints)
        while pending:
            for joint in list(pending):
                if joint.parent in known:
                    ordered.append(joint)
                    known.add(joint.child)
                    pending.remove(joint)
        return ordered

    def tool_joints(self, frame_name: str) -> list[str]:
        """The fixed joints between the last movable joint and ``frame_name`` (a link or a
        fixed joint), root side first: the rigid tool that carries the needle."""
        parent_joint = {j.child: j for j in self._joints}
        by_name = {j.name: j for j in self._joints}
        chain = []
        joint = by_name.get(frame_name) or parent_joint.get(frame_name)
        while joint is not None and joint.type not in MOVABLE_TYPES:
            chain.append(joint.name)
            joint = parent_joint.get(joint.parent)
        return chain[::-1]

    def parent_joint(self, frame_name: str) -> str | None:
        """The joint named ``frame_name``, or the joint whose child link it is (None: root)."""
        if any(j.name == frame_name for j in self._joints):
            return frame_name
        return next((j.name for j in self._joints if j.child == frame_name), None)

    def configuration(self, joint_values: Mapping[str, float] | None = None) -> np.ndarray:
        """Pinocchio configuration from ``{joint name: value}`` (missing joints: 0)."""
        q = np.zeros(self.model.nq)
        for name, value in (joint_values or {}).items():
            if name not in self.joint_names:
                raise RobotModelError(
                    f"unknown joint {name!r} in the pose (movable joints: {', '.join(self.joint_names)})"
                )
            q[self.joint_names.index(name)] = value
        return q

    def frame_pose(self, q: np.ndarray, frame_id: int) -> pin.SE3:
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, frame_id)

    def limit_violations(self, q: np.ndarray, tolerance: float = 1e-9) -> list[str]:
        """Human-readable descriptions of the joints of ``q`` outside their limits."""
        problems = []
        for i, name in enumerate(self.joint_names):
            if not (self.lower[i] - tolerance <= q[i] <= self.upper[i] + tolerance):
                joint = self.movable_joint(name)
                scale, unit = (1e3, "mm") if joint.type == "prismatic" else (180 / math.pi, "deg")
                problems.append(
                    f"joint {name!r} at {q[i] * scale:.2f} {unit} is outside its limits "
                    f"[{self.lower[i] * scale:.2f}, {self.upper[i] * scale:.2f}] {unit}"
                )
        return problems

    # -- writing -------------------------------------------------------------------------

    def to_xml(self) -> str:
        """The URDF text with the current parameter values (joint offsets folded into origins).

        A joint's zero offset has no URDF field; ``origin * J(offset) = origin'`` holds exactly
        for revolute and prismatic joints, so it is written into the origin and reads back as
        offset 0 with the same kinematics.
        """
        tree = copy.deepcopy(self._tree)
        joints = {j.name: j for j in self._joints}
        for element in tree.getroot().findall("joint"):
            name = element.get("name")
            joint = joints[name]
            placement = self._origin(name)
            if joint.type in MOVABLE_TYPES and self.values[f"{name}.offset"] != 0.0:
                placement = placement * self._offset_motion(joint)
                xyz, rpy = placement.translation, pin.rpy.matrixToRpy(placement.rotation)
            else:
                xyz = [self.values[f"{name}.{c}"] for c in ("x", "y", "z")]
                rpy = [self.values[f"{name}.{c}"] for c in ("roll", "pitch", "yaw")]
            origin = element.find("origin")
            if origin is None:
                origin = ET.Element("origin")
                element.insert(0, origin)
            origin.set("xyz", " ".join(_fmt(v) for v in xyz))
            origin.set("rpy", " ".join(_fmt(v) for v in rpy))
        buffer = io.StringIO()
        tree.write(buffer, encoding="unicode", xml_declaration=True)
        return buffer.getvalue() + "\n"


@contextlib.contextmanager
def _quiet_native_stderr():
    """Silence what C++ libraries write to file descriptor 2 (restored afterwards)."""
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _check_with_yourdfpy(text: str, source: str) -> None:
    """Parse with yourdfpy (without meshes) so structural errors are reported early."""
    import yourdfpy

    yourdfpy_log = logging.getLogger("yourdfpy")
    level = yourdfpy_log.level
    yourdfpy_log.setLevel(logging.CRITICAL)  # it logs parse details; we report one line
    try:
        urdf = yourdfpy.URDF.load(
            io.BytesIO(text.encode("utf-8")),
            build_scene_graph=False,
            build_collision_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy raises lxml and value errors of many kinds
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotModelError(f"malformed URDF {source}: {first}") from None
    finally:
        yourdfpy_log.setLevel(level)
    if urdf.robot is None:
        raise RobotModelError(f"malformed URDF {source}: no <robot> element")
