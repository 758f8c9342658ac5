"""URDF text as XML: parsed safely, stripped to its kinematics, its numbers read and checked.

No DTD or entities are accepted (no entity bombs, no external entities); namespaced attributes
and elements (``drake:...``, ``xacro:...`` leftovers) are kept verbatim and ignored, declared or
not. A malformed file is refused with one line naming the file, the element and the value.
"""

from __future__ import annotations

import io
import math
import xml.etree.ElementTree as ET
import xml.parsers.expat

from rcmcal.errors import RobotModelError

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


def check_numbers(root: ET.Element, source: str) -> None:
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
