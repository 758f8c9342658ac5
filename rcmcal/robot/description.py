"""Robot descriptions before any kinematics: reading URDF (and xacro), validating its structure,
the chain to the tip and the choice of the tip.

Everything here works on the XML alone, so a malformed file is refused with one line that names
the file, the element and the value, before Pinocchio (whose C++ parser can crash or loop on a
bad tree) ever sees it. Units: SI (m, rad), as in URDF.

- :func:`parse_xml`: bytes -> element tree. No DTD or entities (no entity bombs, no external
  entities); namespaced attributes and elements (``drake:...``, ``xacro:...`` leftovers) are
  kept verbatim and ignored, declared or not.
- :func:`read_structure`: the joints and the root link, checked: one root, one parent per link,
  no cycle, every link reachable, finite numbers, limits ordered, mimic joints well-formed.
"""

from __future__ import annotations

import io
import math
import re
import xml.etree.ElementTree as ET
import xml.parsers.expat
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rcmcal.errors import ArgumentError, RobotModelError
from rcmcal.files import read_file_bytes
from rcmcal.robot import packages as ros_packages
from rcmcal.robot.xacro_sandbox import expand_xacro

#: File names taken as robot descriptions (not registered names).
DESCRIPTION_SUFFIXES = (".urdf", ".URDF", ".xacro")
MOVABLE_TYPES = ("revolute", "continuous", "prismatic")
JOINT_TYPES = MOVABLE_TYPES + ("fixed",)
#: A URDF larger than this is refused before parsing (bytes): real descriptions are far smaller.
MAX_URDF_BYTES = 64 * 1024 * 1024
#: Numbers read from these attributes must be finite (element path -> attribute -> count).
_NUMERIC = {
    ("origin", "xyz"): 3,
    ("origin", "rpy"): 3,
    ("axis", "xyz"): 3,
}
#: Elements whose attributes are all single numbers (``<mimic joint=...>`` aside).
_SCALAR_ELEMENTS = ("limit", "mimic", "mass", "inertia", "dynamics", "safety_controller")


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


# -- XML ---------------------------------------------------------------------------------------


def parse_xml(data: bytes | str, source: str) -> ET.ElementTree:
    """Parse URDF text without namespace processing, DTDs or entities.

    Raises :class:`RobotModelError` naming ``source`` and the line.
    """
    if isinstance(data, str):
        data = data.encode("utf-8")
    if len(data) > MAX_URDF_BYTES:
        raise RobotModelError(
            f"{source}: {len(data) / 1e6:.0f} MB is too large for a robot description "
            f"(at most {MAX_URDF_BYTES / 1e6:.0f} MB)"
        )
    if not data.strip():
        raise RobotModelError(f"malformed URDF {source}: the file is empty")
    builder = ET.TreeBuilder(insert_comments=True)
    parser = xml.parsers.expat.ParserCreate()

    def refuse_dtd(*_args: object) -> None:
        raise RobotModelError(
            f"{source}: the URDF declares a DTD or XML entities, which rcmcal does not expand"
        )

    parser.StartDoctypeDeclHandler = refuse_dtd
    parser.EntityDeclHandler = refuse_dtd
    parser.StartElementHandler = builder.start
    parser.EndElementHandler = builder.end
    parser.CharacterDataHandler = builder.data
    parser.CommentHandler = builder.comment
    parser.buffer_text = True
    try:
        parser.Parse(data, True)
    except xml.parsers.expat.ExpatError as exc:
        reason = xml.parsers.expat.ErrorString(exc.code)
        raise RobotModelError(
            f"malformed URDF {source}: {reason} (line {exc.lineno}, column {exc.offset + 1})"
        ) from None
    except (LookupError, UnicodeError, ValueError) as exc:  # an unknown or wrong encoding
        raise RobotModelError(f"malformed URDF {source}: {exc}") from None
    try:
        root = builder.close()
    except AssertionError:  # pragma: no cover - expat already refuses unbalanced documents
        raise RobotModelError(f"malformed URDF {source}: unbalanced elements") from None
    if root.tag != "robot":
        raise RobotModelError(f"{source}: not a URDF (root element <{root.tag}>, expected <robot>)")
    return ET.ElementTree(root)


def is_namespaced(name: str) -> bool:
    """Whether an element or attribute name carries a prefix (``drake:joint``)."""
    return ":" in name


def kinematic_copy(root: ET.Element) -> ET.Element:
    """A copy without meshes, comments, namespaced elements and namespaced attributes."""
    robot = ET.Element(root.tag, {k: v for k, v in root.attrib.items() if not is_namespaced(k)})
    for child in root:
        if not isinstance(child.tag, str) or is_namespaced(child.tag):
            continue
        if child.tag in ("visual", "collision"):
            continue
        robot.append(kinematic_copy(child))
    robot.text = None
    return robot


# -- numbers -----------------------------------------------------------------------------------


def floats(text: str | None, count: int, where: str, source: str) -> list[float]:
    """``count`` finite numbers from a space-separated attribute (zeros when absent)."""
    if text is None:
        return [0.0] * count
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        raise RobotModelError(f"{source}: {where}: not numbers: {text[:80]!r}") from None
    if len(values) != count:
        raise RobotModelError(f"{source}: {where}: expected {count} numbers, got {text[:80]!r}")
    if not all(math.isfinite(v) for v in values):
        raise RobotModelError(f"{source}: {where}: numbers must be finite, got {text[:80]!r}")
    return values


def number(element: ET.Element, attribute: str, where: str, source: str, default: float) -> float:
    text = element.get(attribute)
    if text is None:
        return default
    return floats(text, 1, f"{where} {attribute}", source)[0]


def _check_numbers(root: ET.Element, source: str) -> None:
    """Every origin, axis, limit, mimic and inertial number of the file is finite."""
    for owner in root:
        if owner.tag not in ("link", "joint"):
            continue
        label = f"{owner.tag} {owner.get('name')!r}"
        for element in owner.iter():
            for attribute in element.attrib:
                if (element.tag, attribute) in _NUMERIC:
                    where = f"{label} <{element.tag} {attribute}>"
                    floats(element.get(attribute), _NUMERIC[element.tag, attribute], where, source)
            if element.tag in _SCALAR_ELEMENTS:
                for attribute, text in element.attrib.items():
                    if attribute not in ("joint",) and not is_namespaced(attribute):
                        floats(text, 1, f"{label} <{element.tag} {attribute}>", source)


# -- structure ---------------------------------------------------------------------------------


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
    _check_numbers(root, source)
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
            f"{source}: {len(roots)} root links ({_listed(roots)}); every link but one must be "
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


def _listed(names: list[str], most: int = 5) -> str:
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


def yourdfpy_check(data: bytes, source: str) -> None:
    """A second opinion from yourdfpy (slow to import: for contract checks and tests, not the
    hot path). Raises :class:`RobotModelError` with its first line."""
    import logging

    import yourdfpy

    text = ET.tostring(kinematic_copy(parse_xml(data, source).getroot()))
    log = logging.getLogger("yourdfpy")
    level = log.level
    log.setLevel(logging.CRITICAL)  # it logs parse details; we report one line
    try:
        urdf = yourdfpy.URDF.load(
            io.BytesIO(text),
            build_scene_graph=False,
            build_collision_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy raises lxml and value errors of many kinds
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotModelError(f"malformed URDF {source}: {first}") from None
    finally:
        log.setLevel(level)
    if urdf.robot is None:
        raise RobotModelError(f"malformed URDF {source}: no <robot> element")


# -- the default tip ---------------------------------------------------------------------------

#: Frame names a person would pick as the tip, most specific first (matched as name words).
TIP_WORDS = ("needle", "tcp", "tool", "ee", "end_effector", "eef", "flange", "tip")
#: Names containing these belong to a finger or jaw: never the tip, never an arm joint.
FINGER_PARTS = ("finger", "jaw", "claw", "thumb", "knuckle")
#: Joints named with these (or a finger part) belong to a hand or gripper, never to the arm;
#: links so named are tip candidates only when named like a tool frame too (``hand_tcp``).
GRIPPER_PARTS = FINGER_PARTS + ("gripper", "palm")
GRIPPER_WORDS = ("hand",)


def _words(name: str) -> list[str]:
    return [w for w in re.split(r"[^a-z0-9]+|(?<=[a-z])(?=[0-9])", name.lower()) if w]


def _has_word(name: str, words: Iterable[str]) -> str | None:
    lowered, parts = name.lower(), _words(name)
    for word in words:
        if word in parts or ("_" in word and word in lowered):
            return word
    return None


def gripper_like(name: str) -> bool:
    """Named like a part of a hand or gripper (``fr3_leftfinger``, ``gripper_joint``, ...)."""
    lowered = name.lower()
    return any(p in lowered for p in GRIPPER_PARTS) or _has_word(name, GRIPPER_WORDS) is not None


def gripper_joints(chain: Iterable[JointInfo]) -> list[str]:
    """The movable joints of ``chain`` named like hand or gripper joints."""
    return [j.name for j in chain if j.movable and gripper_like(j.name)]


def choose_tip(joints: list[JointInfo], root_link: str, source: str) -> tuple[str, str]:
    """The default tip frame of a bare URDF and the reason it was chosen.

    A link named like a tool frame (:data:`TIP_WORDS`, most specific word first, the deepest
    of one chain) not behind gripper joints and no finger part; else the end of the longest
    chain that passes no gripper joint and is no finger part (a gripper's base link is the
    tool). Equally plausible links on different branches are refused with the list. Equally plausible candidates on different branches
    are refused with the list.
    """
    parent_of = {j.child: j for j in joints}

    def chain(link: str) -> list[JointInfo]:
        out = []
        while link in parent_of:
            out.append(parent_of[link])
            link = parent_of[link].parent
        return out

    links = [root_link] + [j.child for j in joints]
    reachable = [link for link in links if not gripper_joints(chain(link))]
    tools = [link for link in reachable if not any(p in link.lower() for p in FINGER_PARTS)]
    for word in TIP_WORDS:
        named = [link for link in tools if _has_word(link, (word,))]
        if named:
            ends = [
                n for n in named if not any(n != m and n in _ancestors(m, chain) for m in named)
            ]
            if len(ends) > 1:
                raise RobotModelError(
                    f"{source}: several frames could be the tip ({_listed(ends)}); choose one "
                    "as the tip frame"
                )
            return ends[0], f"named like a tool frame ({word!r})"
    depth = {link: (sum(j.movable for j in chain(link)), len(chain(link))) for link in tools}
    best = max(depth.values())
    ends = [link for link in tools if depth[link] == best]
    if len(ends) > 1:
        raise RobotModelError(
            f"{source}: several chains end {best[0]} movable joints from the root "
            f"({_listed(ends)}); choose the tip frame"
        )
    tip = ends[0]
    skipped = sorted({g for link in links for g in gripper_joints(chain(link))})
    why = f"end of the longest chain ({best[0]} movable joints)"
    if skipped:
        why += f", avoiding gripper joints {_listed(skipped, 3)}"
    return tip, why


def _ancestors(link: str, chain: Callable[[str], list[JointInfo]]) -> set[str]:
    return {j.parent for j in chain(link)}


# -- xacro and package paths -------------------------------------------------------------------


@dataclass(frozen=True)
class DescriptionOptions:
    """How a description file is read: xacro arguments and the folders packages are found in.

    ``package_paths`` are searched first, then ``ROS_PACKAGE_PATH`` and ``AMENT_PREFIX_PATH``
    (``<prefix>/share/<package>``). A folder is a package (its ``package.xml`` names it, or its
    name is the package's) or holds packages (up to two levels down).
    """

    xacro_args: tuple[tuple[str, str], ...] = ()
    package_paths: tuple[str, ...] = ()


def parse_xacro_arg(text: str) -> tuple[str, str]:
    """``NAME:=VALUE`` (xacro's own syntax) -> ``(NAME, VALUE)``."""
    name, sep, value = text.partition(":=")
    if not sep or not name.strip():
        raise ArgumentError("xacro_arg", f"{text!r}: give NAME:=VALUE")
    return name.strip(), value


def find_package(name: str, options: DescriptionOptions) -> Path:
    """The folder of ROS package ``name``. Raises :class:`ArgumentError` naming it."""
    return ros_packages.find_package(name, options.package_paths)


def read_description(path: str | Path, options: DescriptionOptions | None = None) -> bytes:
    """The URDF bytes of a description file: a URDF as is, a ``.xacro`` expanded."""
    options = options or DescriptionOptions()
    path = Path(path)
    if not path.exists():
        raise RobotModelError(f"URDF file not found: {path}")
    if not path.is_file():
        raise RobotModelError(f"not a file: {path}")
    if path.suffix == ".xacro":
        return expand_xacro(path, options.xacro_args, options.package_paths)
    return read_file_bytes(path, "URDF", RobotModelError, limit=MAX_URDF_BYTES)


def chain_dof(
    path: str | Path, tip_frame: str | None, options: DescriptionOptions | None = None
) -> int:
    """Degrees of freedom of the chain to ``tip_frame`` (the whole file when None), from the
    XML alone: no kinematics library is imported (``rcmcal robots`` stays fast)."""
    joints, _ = read_structure(
        parse_xml(read_description(path, options), str(path)).getroot(), str(path)
    )
    chain = chain_to(tip_frame, joints, str(path)) if tip_frame else joints
    independent = {j.mimic.joint if j.mimic else j.name for j in chain if j.movable}
    return len(independent)
