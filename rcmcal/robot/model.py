"""A robot loaded from URDF, with named kinematic parameters and Pinocchio kinematics.

:mod:`rcmcal.robot.description` reads the file and :mod:`rcmcal.robot.urdf_joints` checks its
structure; Pinocchio computes the kinematics. Units are SI (m, rad) as in URDF.

The robot is the chain from the root to the tip frame: when a tip is given, joints off that
chain (other arms, legs, fingers) are left out of the model: they cannot move the tip, so they
are neither degrees of freedom nor analysed parameters (their URDF values are written back
unchanged). Mimic joints on the chain follow their leader, ``value = multiplier * q + offset``;
the robot's coordinates are the independent joints only.

Kinematic parameters are every chain joint origin's ``x y z roll pitch yaw`` and a zero
``offset`` of every movable joint, named ``<joint>.<component>`` (:mod:`rcmcal.robot.origins`:
read, composed into Pinocchio's placements, written back). A perturbed copy
(:meth:`RobotModel.with_values`) re-composes only the placements it changes: no re-parsing, and
fixed-joint parameters work. :mod:`rcmcal.robot.chain_model` builds the Pinocchio model.
"""

from __future__ import annotations

import copy
import hashlib
import re
import threading
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from rcmcal.errors import RobotModelError
from rcmcal.robot.chain_model import CONTINUOUS_RANGE_RAD, build_chain_model
from rcmcal.robot.description import DescriptionOptions, read_description
from rcmcal.robot.origins import COMPONENTS, Parameter, Placements, read_parameters, write_urdf
from rcmcal.robot.urdf_joints import JointInfo, chain_to, read_structure
from rcmcal.robot.urdf_xml import parse_xml
from rcmcal.units import joint_scale, joint_unit

_Joint = JointInfo


def shipped_urdf(filename: str) -> str:
    """Path of a URDF shipped in ``robots/urdf/`` (works in editable installs and wheels)."""
    path = resources.files("rcmcal_robots") / "urdf" / filename
    if not path.is_file():
        raise RobotModelError(f"shipped URDF {filename!r} is missing from the installation")
    return str(path)


def header_comments(text: str | bytes) -> tuple[str, ...]:
    """The comments before the ``<robot>`` element of URDF ``text`` (its header)."""
    if isinstance(text, bytes):
        text = text.decode("utf-8", "replace")
    head = text.split("<robot", 1)[0] if "<robot" in text else ""
    return tuple(re.findall(r"<!--(.*?)-->", head, re.S))


def with_header(text: str, comments: tuple[str, ...]) -> str:
    """URDF ``text`` with header ``comments`` after its XML declaration."""
    if not comments:
        return text
    head, sep, rest = text.partition("?>\n")
    lines = "".join(f"<!--{c}-->\n" for c in comments)
    return head + sep + lines + rest if sep else lines + text


def structure_mismatch(source: str, expected: str, actual: str) -> str:
    """Why ``source`` (a protocol, ...) made for the URDF structure checksum ``expected`` does not
    fit a robot whose checksum is ``actual`` (:attr:`RobotModel.checksum`)."""
    return (
        f"{source} was generated for a different robot (URDF structure checksum "
        f"{expected[:12]}..., this robot's is {actual[:12]}...); "
        "run `rcmcal protocol` for this robot"
    )


class RobotModel:
    """A URDF robot: parameters, Pinocchio model, joint limits; cheap perturbed copies.

    Build it with :meth:`load` (file) or :meth:`from_xml` (string). With ``tip_frame`` the
    model is the chain from the root to that frame; without, the whole file.
    """

    def __init__(self, tree: ET.ElementTree, source: str, tip_frame: str | None = None) -> None:
        self._tree = tree
        self.source = source
        #: How the file was read (xacro arguments, package paths), for reloading it.
        self.description = DescriptionOptions()
        root = tree.getroot()
        self.name = root.get("name", "robot")
        self.all_joints, self._root_link = read_structure(root, source)
        self.tip_frame = tip_frame
        #: The comments before ``<robot>`` (a file's header), written back by :meth:`to_xml`.
        self.header_comments: tuple[str, ...] = ()
        self._joints = (
            chain_to(tip_frame, self.all_joints, source) if tip_frame else list(self.all_joints)
        )
        if not any(j.movable for j in self._joints):
            where = f"the chain to {tip_frame!r}" if tip_frame else "the URDF"
            raise RobotModelError(f"{source}: {where} has no movable joints")
        self.parameters: tuple[Parameter, ...] = tuple(read_parameters(root, self._joints, source))
        self._by_name = {p.name: p for p in self.parameters}
        self.values: dict[str, float] = {p.name: p.nominal for p in self.parameters}
        self.model = build_chain_model(root, self._joints, self._root_link, source)
        self._data = _ThreadData(self.model)
        self._set_coordinates()
        self._placements = Placements.compose(
            self.model, self._ordered, self._root_link, self.values
        )
        self.checksum = hashlib.sha256(self._structure_text().encode()).hexdigest()

    @property
    def chain(self) -> tuple[_Joint, ...]:
        """The modelled joints: root to tip (or the whole file), movable and fixed."""
        return tuple(self._joints)

    @property
    def data(self) -> pin.Data:
        """Pinocchio's workspace for this thread, shared by the copies of this model.

        Every computation fills it from scratch, and the copies (:meth:`with_values`) differ
        only in placements, so one per thread serves them all: creating one costs about as
        much as an analysis step on a 100-joint chain.
        """
        return self._data.get()

    def _set_coordinates(self) -> None:
        """The robot's coordinates (independent joints) and the map to Pinocchio's."""
        by_name = {j.name: j for j in self.all_joints}
        pin_names = tuple(self.model.names[1:])
        active: list[str] = []
        for name in pin_names:
            mimic = by_name[name].mimic
            leader = name if mimic is None else mimic.joint
            if leader not in active:
                active.append(leader)
        self.joint_names: tuple[str, ...] = tuple(active)
        self._pin_names = pin_names
        self.mimic_joints = tuple(n for n in pin_names if by_name[n].mimic is not None)
        mapping = np.zeros((len(pin_names), len(active)))
        shift = np.zeros(len(pin_names))
        for i, name in enumerate(pin_names):
            mimic = by_name[name].mimic
            if mimic is None:
                mapping[i, active.index(name)] = 1.0
            else:
                mapping[i, active.index(mimic.joint)] = mimic.multiplier
                shift[i] = mimic.offset
        identity = mapping.shape[0] == mapping.shape[1] and np.array_equal(
            mapping, np.eye(len(active))
        )
        self._mimic_map = None if identity else (mapping, shift)
        self._bounds = {n: _bounds(by_name[n]) for n in (*active, *pin_names)}
        self.lower = np.array([self._bounds[n][0] for n in active])
        self.upper = np.array([self._bounds[n][1] for n in active])
        self.velocity_limits = np.array([by_name[n].velocity for n in active])
        # the limits in Pinocchio's coordinates (mimic joints included), for the fast check
        self._pin_lower = np.array([self._bounds[n][0] for n in pin_names])
        self._pin_upper = np.array([self._bounds[n][1] for n in pin_names])

    # -- loading -------------------------------------------------------------------------

    @classmethod
    def load(
        cls,
        path: str | Path,
        tip_frame: str | None = None,
        description: DescriptionOptions | None = None,
    ) -> RobotModel:
        """Load a URDF (or xacro) file. Raises :class:`RobotModelError` with a one-line reason."""
        description = description or DescriptionOptions()
        model = cls.from_xml(read_description(path, description), str(path), tip_frame)
        model.description = description
        return model

    @classmethod
    def from_xml(
        cls, text: str | bytes, source: str = "<string>", tip_frame: str | None = None
    ) -> RobotModel:
        """Build from URDF text; the structure is checked before Pinocchio sees it."""
        model = cls(parse_xml(text, source), source, tip_frame)
        model.header_comments = header_comments(text)
        return model

    def on_chain(self, tip_frame: str) -> RobotModel:
        """The same file (nominal values) modelled as the chain to ``tip_frame``."""
        model = RobotModel(self._tree, self.source, tip_frame)
        model.description = self.description
        model.header_comments = self.header_comments
        return model

    def _structure_text(self) -> str:
        rows = [  # the whole file, whatever the tip: copies on other chains compare equal
            f"{j.name}|{j.type}|{j.parent}|{j.child}|{j.axis.round(12).tolist()}"
            for j in self.all_joints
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
        for joint in self.all_joints:
            if joint.name == name and joint.movable:
                return joint
        raise RobotModelError(f"unknown movable joint {name!r}")

    def with_values(self, changes: Mapping[str, float]) -> RobotModel:
        """A copy with parameters set to absolute values (SI). Costs a model copy, no parsing;
        only the placements the changed joints move are re-composed."""
        clone = copy.copy(self)
        clone.values = dict(self.values)
        for name, value in changes.items():
            clone.values[self.parameter(name).name] = float(value)
        clone.model = pin.Model(self.model)
        changed = {self._by_name[n].joint for n in changes}
        clone._placements = self._placements.update(clone.model, clone.values, changed)
        return clone

    def with_deltas(self, deltas: Mapping[str, float]) -> RobotModel:
        """A copy with parameters changed by ``deltas`` (SI)."""
        return self.with_values(
            {n: self.values[n] + d for n, d in deltas.items() if self.parameter(n)}
        )

    # -- kinematics ----------------------------------------------------------------------

    @property
    def dof(self) -> int:
        """Independent joints of the chain (mimic joints follow their leader)."""
        return len(self.joint_names)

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
            f"{', '.join(self.link_names()[-5:])}); give an existing link as the tip frame"
        )

    @property
    def root(self) -> ET.Element:
        """The file's ``<robot>`` element as read (visuals included); read, never change."""
        return self._tree.getroot()

    def link_names(self) -> list[str]:
        return [self._root_link] + [j.child for j in self._joints]

    def longest_chain_end(self) -> str:
        """The link at the end of the longest chain from the root (ties: the later link)."""
        depth = {self._root_link: 0}
        for joint in self._ordered:
            depth[joint.child] = depth[joint.parent] + 1
        best = max(depth.values())
        return [link for link, d in depth.items() if d == best][-1]

    @property
    def _ordered(self) -> list[_Joint]:
        """The modelled joints, each after the joint of its parent link."""
        if self.tip_frame:
            return self._joints
        children: dict[str, list[_Joint]] = {}
        for joint in self._joints:
            children.setdefault(joint.parent, []).append(joint)
        ordered, stack = [], [self._root_link]
        while stack:
            for joint in reversed(children.get(stack.pop(), [])):
                ordered.append(joint)
                stack.append(joint.child)
        return ordered

    def tool_joints(self, frame_name: str) -> list[str]:
        """The fixed joints between the last movable joint and ``frame_name`` (a link or a
        fixed joint), root side first: the rigid tool that carries the needle."""
        parent_joint = {j.child: j for j in self._joints}
        by_name = {j.name: j for j in self._joints}
        chain = []
        joint = by_name.get(frame_name) or parent_joint.get(frame_name)
        while joint is not None and not joint.movable:
            chain.append(joint.name)
            joint = parent_joint.get(joint.parent)
        return chain[::-1]

    def parent_joint(self, frame_name: str) -> str | None:
        """The joint named ``frame_name``, or the joint whose child link it is (None: root)."""
        if any(j.name == frame_name for j in self._joints):
            return frame_name
        return next((j.name for j in self._joints if j.child == frame_name), None)

    def configuration(self, joint_values: Mapping[str, float] | None = None) -> np.ndarray:
        """Configuration from ``{joint name: value}`` (missing joints: 0).

        Joints off the chain are refused; a mimic joint is set through its leader.
        """
        q = np.zeros(self.dof)
        for name, value in (joint_values or {}).items():
            if name not in self.joint_names:
                raise RobotModelError(
                    f"unknown joint {name!r} in the pose (the chain's joints: "
                    f"{', '.join(self.joint_names)})"
                )
            q[self.joint_names.index(name)] = value
        return q

    def pinocchio_q(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's configuration (mimic joints included) from the robot's coordinates."""
        if self._mimic_map is None:
            return q
        mapping, shift = self._mimic_map
        return mapping @ np.asarray(q, dtype=float) + shift

    def frame_pose(self, q: np.ndarray, frame_id: int) -> pin.SE3:
        pin.forwardKinematics(self.model, self.data, self.pinocchio_q(q))
        return pin.updateFramePlacement(self.model, self.data, frame_id)

    def frame_jacobian(self, q: np.ndarray, frame_id: int) -> np.ndarray:
        """(6, dof) Jacobian of a frame, world-aligned, in the robot's coordinates."""
        jac = pin.computeFrameJacobian(
            self.model, self.data, self.pinocchio_q(q), frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        return jac if self._mimic_map is None else jac @ self._mimic_map[0]

    def within_limits(self, q: np.ndarray, tolerance: float = 1e-9) -> bool:
        """Whether every joint of ``q`` (one configuration, or rows of them) is within its
        limits, mimic joints included (a NaN is not)."""
        values = np.asarray(q, dtype=float)
        if self._mimic_map is not None:
            mapping, shift = self._mimic_map
            values = values @ mapping.T + shift
        return bool(
            (values >= self._pin_lower - tolerance).all()
            and (values <= self._pin_upper + tolerance).all()
        )

    def limit_violations(self, q: np.ndarray, tolerance: float = 1e-9) -> list[str]:
        """Human-readable descriptions of the joints of ``q`` outside their limits
        (mimic joints included, at the value their leader gives them)."""
        if self.within_limits(q, tolerance):
            return []  # the usual case, vectorised (the loop below costs ~20 us a call)
        problems = []
        names, values = self.joint_names, np.asarray(q, dtype=float)
        if self._mimic_map is not None:
            names, values = self._pin_names, self.pinocchio_q(values)
        for name, value in zip(names, values):
            lower, upper = self._bounds[name]
            if not (lower - tolerance <= value <= upper + tolerance):
                kind = self.movable_joint(name).type
                scale, unit = 1.0 / joint_scale(kind), joint_unit(kind)
                problems.append(
                    f"joint {name!r} at {value * scale:.2f} {unit} is outside its limits "
                    f"[{lower * scale:.2f}, {upper * scale:.2f}] {unit}"
                )
        return problems

    # -- writing -------------------------------------------------------------------------

    def to_xml(self) -> str:
        """The URDF text with the current parameter values (joint offsets folded into origins;
        joints off the chain unchanged): :func:`rcmcal.robot.origins.write_urdf`; the file's
        header comments kept."""
        return with_header(write_urdf(self._tree, self._joints, self.values), self.header_comments)


def _bounds(joint: _Joint) -> tuple[float, float]:
    """A joint's position limits as modelled (continuous joints: +-CONTINUOUS_RANGE_RAD)."""
    if joint.type == "continuous":
        return -CONTINUOUS_RANGE_RAD, CONTINUOUS_RANGE_RAD
    return joint.lower, joint.upper


class _ThreadData(threading.local):
    """One :class:`pinocchio.Data` per thread for a model structure, created on first use."""

    def __init__(self, model: pin.Model) -> None:
        self._model = model
        self._data: pin.Data | None = None

    def __reduce__(self) -> tuple:  # a copy in another process starts with its own workspace
        return (_ThreadData, (self._model,))

    def get(self) -> pin.Data:
        if self._data is None:
            self._data = self._model.createData()
        return self._data
