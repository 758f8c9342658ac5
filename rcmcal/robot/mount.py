"""Mounting an instrument on a robot description, and telling whether a tip has one.

A vendor's description ends at the flange. :func:`mount_instrument` adds what a lab screws on
it, as two fixed joints below a link of the user's choice:

- ``<TIP>_holder_joint``: the link -> ``<TIP>_holder``, the holder's offset (m) and rotation
  (roll, pitch, yaw in rad) from the link;
- ``<TIP>_needle_joint``: ``<TIP>_holder`` -> ``TIP``, the needle, its length along the
  holder's +z (the needle's hub at the holder, the tip frame at its end, +z along it).

Both links get a small stated inertia (:data:`HOLDER_MASS_KG`, and the needle's mass as a steel
cylinder) so a physics engine never gives them its 1 kg default; the needle carries a visual
cylinder of its diameter (no collision shape: it would touch the flange it is mounted on).

:func:`needle_like` says whether a tip frame carries an instrument: the tip link, or a link
of the fixed tool between the last movable joint and it, is named like one
(:data:`NEEDLE_WORDS`) or has a cylinder shape. A flange (``tool0``, ``link_ee``) does not.
Units: SI inside (m, rad, kg).
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import TYPE_CHECKING

from rcmcal.errors import RobotModelError
from rcmcal.robot.urdf_xml import parse_xml
from rcmcal.units import NEEDLE_DIAMETER_MM

if TYPE_CHECKING:
    from rcmcal.robot.model import RobotModel

DEFAULT_TIP_FRAME = "needle_tip"
#: Default needle: 35 mm shoulder to tip (the robot spec's default), 0.642 mm across (23G:
#: the one default of ``mount``, ``simulate`` and ``evaluate``,
#: :data:`~rcmcal.vision.needle_depth.NEEDLE_DIAMETER_MM`).
DEFAULT_NEEDLE_LENGTH_MM = 35.0
DEFAULT_NEEDLE_DIAMETER_MM = NEEDLE_DIAMETER_MM
#: The holder's stated mass (kg) and inertia (kg m^2, each diagonal term).
HOLDER_MASS_KG = 0.05
HOLDER_INERTIA_KG_M2 = 1e-5
#: Density of the needle (stainless steel, kg/m^3).
STEEL_DENSITY_KG_M3 = 8000.0
#: Words that make a link an instrument's, not a flange's.
NEEDLE_WORDS = ("needle", "instrument", "cannula", "trocar", "probe", "holder", "shaft", "tool_tip")


@dataclass(frozen=True)
class Mount:
    """Where and what to mount (SI units).

    Attributes:
        link: the link the holder is fixed to (the flange).
        offset_m: the holder's position in the link's frame.
        rpy_rad: the holder's rotation from the link (roll, pitch, yaw).
        needle_length_m: shoulder (the hub's front face, at the holder) to tip, along the
            holder's +z.
        needle_diameter_m: the needle's diameter (its visual and mass only).
        tip_frame: the name of the new tip link.
    """

    link: str
    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    needle_length_m: float = DEFAULT_NEEDLE_LENGTH_MM * 1e-3
    needle_diameter_m: float = DEFAULT_NEEDLE_DIAMETER_MM * 1e-3
    tip_frame: str = DEFAULT_TIP_FRAME

    @property
    def holder_link(self) -> str:
        return f"{self.tip_frame}_holder"

    @property
    def joints(self) -> tuple[str, str]:
        """The holder's and the needle's joint names."""
        return f"{self.tip_frame}_holder_joint", f"{self.tip_frame}_needle_joint"


def _fmt(values: tuple[float, ...] | list[float]) -> str:
    return " ".join(f"{v:.15g}" for v in values)


def _check(root: ET.Element, mount: Mount, source: str) -> None:
    links = {e.get("name") for e in root.findall("link")}
    joints = {e.get("name") for e in root.findall("joint")}
    if mount.link not in links:
        close = sorted(links, key=lambda n: (mount.link not in str(n), str(n)))[:5]
        raise RobotModelError(
            f"{source}: no link {mount.link!r} to mount the instrument on "
            f"(links include {', '.join(map(str, close))})"
        )
    for name in (mount.tip_frame, mount.holder_link):
        if name in links:
            raise RobotModelError(f"{source}: a link {name!r} exists already; choose --tip-frame")
    for name in mount.joints:
        if name in joints:
            raise RobotModelError(f"{source}: a joint {name!r} exists already; choose --tip-frame")
    if not (mount.needle_length_m > 0 and mount.needle_diameter_m > 0):
        raise RobotModelError("the needle's length and diameter must be positive")
    values = (*mount.offset_m, *mount.rpy_rad, mount.needle_length_m, mount.needle_diameter_m)
    if not all(math.isfinite(v) for v in values):
        raise RobotModelError("the mount's offsets, angles and needle sizes must be finite")


def _inertial(mass_kg: float, inertia: tuple[float, float, float], z_m: float) -> ET.Element:
    inertial = ET.Element("inertial")
    ET.SubElement(inertial, "origin", xyz=_fmt((0.0, 0.0, z_m)), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=f"{mass_kg:.6g}")
    ixx, iyy, izz = inertia
    ET.SubElement(
        inertial, "inertia", ixx=f"{ixx:.6g}", ixy="0", ixz="0", iyy=f"{iyy:.6g}", iyz="0",
        izz=f"{izz:.6g}",
    )  # fmt: skip
    return inertial


def _needle_link(mount: Mount) -> ET.Element:
    """The tip link: the needle as a steel cylinder from the hub (-length on z) to the tip."""
    length, radius = mount.needle_length_m, mount.needle_diameter_m / 2
    mass = STEEL_DENSITY_KG_M3 * math.pi * radius**2 * length
    across = mass * (3 * radius**2 + length**2) / 12 + 1e-9  # never exactly zero
    along = mass * radius**2 / 2 + 1e-9
    link = ET.Element("link", name=mount.tip_frame)
    link.append(_inertial(mass, (across, across, along), -length / 2))
    visual = ET.SubElement(link, "visual")
    ET.SubElement(visual, "origin", xyz=_fmt((0.0, 0.0, -length / 2)), rpy="0 0 0")
    geometry = ET.SubElement(visual, "geometry")
    ET.SubElement(geometry, "cylinder", radius=f"{radius:.6g}", length=f"{length:.6g}")
    return link


def _fixed_joint(name: str, parent: str, child: str, xyz: tuple, rpy: tuple) -> ET.Element:
    joint = ET.Element("joint", name=name, type="fixed")
    ET.SubElement(joint, "origin", xyz=_fmt(xyz), rpy=_fmt(rpy))
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    return joint


def mount_comment(mount: Mount) -> str:
    """What was mounted, for the written URDF's comment (mm and degrees)."""
    offset = ",".join(f"{v * 1e3:g}" for v in mount.offset_m)
    rpy = ",".join(f"{math.degrees(v):g}" for v in mount.rpy_rad)
    return (
        f" instrument mounted by `rcmcal mount`: holder on {mount.link} at {offset} mm, "
        f"rpy {rpy} deg; needle {mount.needle_length_m * 1e3:g} mm long, "
        f"{mount.needle_diameter_m * 1e3:g} mm across, along +z of {mount.tip_frame} "
    )


def mount_instrument(text: bytes | str, source: str, mount: Mount) -> str:
    """The URDF text of the description ``text`` (expanded URDF) with ``mount`` added.

    Raises :class:`RobotModelError` naming ``source`` when the link is missing, a new name is
    taken, or a number is not usable.
    """
    root = parse_xml(text, source).getroot()
    _check(root, mount, source)
    holder_joint, needle_joint = mount.joints
    holder = ET.Element("link", name=mount.holder_link)
    holder.append(_inertial(HOLDER_MASS_KG, (HOLDER_INERTIA_KG_M2,) * 3, 0.0))
    additions = [
        ET.Comment(mount_comment(mount)),
        holder,
        _needle_link(mount),
        _fixed_joint(holder_joint, mount.link, mount.holder_link, mount.offset_m, mount.rpy_rad),
        _fixed_joint(
            needle_joint, mount.holder_link, mount.tip_frame,
            (0.0, 0.0, mount.needle_length_m), (0.0, 0.0, 0.0),
        ),
    ]  # fmt: skip
    for element in additions:
        element.tail = "\n  "
        root.append(element)
    ET.indent(root, space="  ")
    from rcmcal.robot.model import header_comments

    header = "".join(f"<!--{c}-->\n" for c in header_comments(text))
    return '<?xml version="1.0"?>\n' + header + ET.tostring(root, encoding="unicode") + "\n"


# -- does a tip carry an instrument? ----------------------------------------------------------


def _words(name: str) -> str:
    return "_".join(w for w in re.split(r"[^a-z0-9]+", name.lower()) if w)


def _looks_like_needle(link: ET.Element | None, name: str) -> bool:
    words = _words(name)
    if any(re.search(rf"(^|_){word}(_|$)", words) for word in NEEDLE_WORDS):
        return True
    return link is not None and link.find("./*/geometry/cylinder") is not None


def needle_like(root: ET.Element, tip_frame: str, tool_links: list[str]) -> bool:
    """Whether the tip link or a link of its fixed tool (``tool_links``: between the last
    movable joint and the tip) looks like an instrument (the module docstring)."""
    links = {e.get("name"): e for e in root.findall("link")}
    return any(_looks_like_needle(links.get(n), n) for n in (tip_frame, *tool_links))


def tip_has_needle(model: RobotModel, tip_frame: str) -> bool:
    """:func:`needle_like` for ``tip_frame`` (a link or a fixed joint) of ``model``."""
    by_name = {j.name: j for j in model.all_joints}
    tool = [by_name[name].child for name in model.tool_joints(tip_frame) if name in by_name]
    tip = by_name[tip_frame].child if tip_frame in by_name else tip_frame
    return needle_like(model.root, tip, tool)


def no_needle_warning(source: str, tip_frame: str) -> str:
    """The one line saying that ``tip_frame`` of ``source`` has no instrument."""
    return (
        f"the tip frame {tip_frame!r} of {source} has no needle-like link (no needle, holder or "
        f"cylinder at or before it): it looks like the flange; mount the instrument with "
        f"`rcmcal mount {source} --link {tip_frame} -o MOUNTED.urdf` and use MOUNTED.urdf"
    )
