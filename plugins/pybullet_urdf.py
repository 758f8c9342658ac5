"""The description as the PyBullet dry run loads it, and what PyBullet prints.

:func:`prepare_urdf` turns the physical robot's URDF text into one PyBullet can load whatever the
vendor shipped:

- meshes (``package://PKG/...``, ``file://...`` or a path relative to the URDF) are found
  through the package paths given, ``ROS_PACKAGE_PATH`` and ``AMENT_PREFIX_PATH`` and the package
  that holds the URDF (the search of xacro's ``$(find)``), and written as absolute paths; a mesh
  found nowhere is dropped (its ``<visual>`` or ``<collision>``) with a note: the dry run tracks
  joints and needs no geometry, only the self-collision check loses that shape;
- a link without ``<inertial>`` gets :data:`DEFAULT_LINK_MASS_KG` and
  :data:`DEFAULT_LINK_INERTIA_KG_M2` (PyBullet's own default is 1 kg and 1 kg m^2, which a
  flange or a needle cannot carry), with a note;
- ``<dynamics damping friction>`` stay as the description gives them (PyBullet applies them);
- a link whose ``<inertial>`` no body can have (not positive definite, or principal moments
  breaking the triangle inequality: :mod:`rcmcal.robot.inertia`) gets a warning line naming it.

:func:`captured_output` keeps PyBullet's C-level prints (its build-time banner, its parser's
reasons) off stdout and stderr and hands them back, so an error passes PyBullet's reason on in
one line. Units: SI.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

#: What a link without ``<inertial>`` weighs in the dry run (kg) and its inertia (kg m^2 about
#: each axis): small against any arm link, large enough for a stable simulation.
DEFAULT_LINK_MASS_KG = 0.01
DEFAULT_LINK_INERTIA_KG_M2 = 1e-6
#: PyBullet's message prefix: ``b3Error[file,line]:``.
_MARK = re.compile(r"b3(Warning|Error|Printf)(?:\[[^\]]*\])?:")
#: How many names a note lists before "...".
NAMES_SHOWN = 4


@dataclass
class PreparedUrdf:
    """The URDF text for PyBullet and what was changed to load it."""

    text: str
    dropped_meshes: list[str] = field(default_factory=list)
    default_inertia: list[str] = field(default_factory=list)
    #: one line per link whose ``<inertial>`` no body can have (its name, why)
    impossible_inertia: list[str] = field(default_factory=list)

    def notes(self) -> list[str]:
        """One line per kind of change, for the user."""
        notes = []
        if self.dropped_meshes:
            notes.append(
                f"dry run: {len(self.dropped_meshes)} mesh(es) not found and left out "
                f"({_listed(self.dropped_meshes)}): the dry run tracks joints and needs no "
                "geometry, only the self-collision check loses those shapes; give "
                "--package-path DIR (the folder holding their ROS packages) to keep them"
            )
        if self.default_inertia:
            notes.append(
                f"dry run: {len(self.default_inertia)} link(s) without <inertial> "
                f"({_listed(self.default_inertia)}) get {DEFAULT_LINK_MASS_KG:g} kg and "
                f"{DEFAULT_LINK_INERTIA_KG_M2:g} kg m^2 (give them their real <inertial>)"
            )
        notes += [
            f"dry run: the URDF's inertia of {line} (fix the vendor's <inertial>: the physics "
            "of this link is not to be trusted)"
            for line in self.impossible_inertia
        ]
        return notes


def _listed(names: Sequence[str]) -> str:
    shown = ", ".join(names[:NAMES_SHOWN])
    return shown + (", ..." if len(names) > NAMES_SHOWN else "")


def find_mesh(filename: str, source: str, package_paths: Sequence[str]) -> Path | None:
    """The file a mesh reference names, or None when it is found nowhere."""
    from rcmcal.errors import ArgumentError
    from rcmcal.robot.packages import enclosing_package, find_package

    if filename.startswith("package://"):
        package, _, rest = filename[len("package://") :].partition("/")
        roots = list(package_paths)
        own = enclosing_package(Path(source).resolve()) if source else None
        if own is not None:
            roots.append(str(own.parent))
        try:
            path = find_package(package, roots) / rest
        except (ArgumentError, OSError):
            return None
    elif filename.startswith("file://"):
        path = Path(filename[len("file://") :])
    else:
        path = Path(filename)
        if not path.is_absolute():
            path = Path(source).resolve().parent / path
    return path if path.is_file() else None


def _resolve_meshes(link: ET.Element, source: str, paths: Sequence[str], dropped: list) -> None:
    for shape in [*link.findall("visual"), *link.findall("collision")]:
        mesh = shape.find("geometry/mesh")
        if mesh is None:
            continue
        found = find_mesh(mesh.get("filename", ""), source, paths)
        if found is None:
            dropped.append(mesh.get("filename", "?"))
            link.remove(shape)
        else:
            mesh.set("filename", str(found))


def _default_inertial() -> ET.Element:
    inertial = ET.Element("inertial")
    ET.SubElement(inertial, "mass", value=f"{DEFAULT_LINK_MASS_KG:g}")
    value = f"{DEFAULT_LINK_INERTIA_KG_M2:g}"
    ET.SubElement(inertial, "inertia", ixx=value, ixy="0", ixz="0", iyy=value, iyz="0", izz=value)
    return inertial


def prepare_urdf(text: str, source: str, package_paths: Sequence[str] = ()) -> PreparedUrdf:
    """The URDF ``text`` (of the file ``source``, for relative meshes) ready for PyBullet
    (see the module docstring)."""
    from rcmcal.robot.inertia import impossible_inertias
    from rcmcal.robot.urdf_xml import parse_xml

    root = parse_xml(text, source).getroot()
    prepared = PreparedUrdf("", impossible_inertia=impossible_inertias(root))
    for link in root.findall("link"):
        _resolve_meshes(link, source, package_paths, prepared.dropped_meshes)
        if link.find("inertial") is None:
            link.insert(0, _default_inertial())
            prepared.default_inertia.append(link.get("name", "?"))
    prepared.text = ET.tostring(root, encoding="unicode")
    return prepared


# -- what PyBullet prints ------------------------------------------------------------------


@contextlib.contextmanager
def captured_output(lines: list[str]) -> Iterator[None]:
    """Send what C code writes to stdout and stderr into a temporary file while the block runs;
    its non-empty lines are appended to ``lines`` (also when the block raises)."""
    sys.stdout.flush()
    sys.stderr.flush()
    with tempfile.TemporaryFile("w+b") as sink:
        saved = [os.dup(1), os.dup(2)]
        try:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            yield
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            sink.seek(0)
            text = sink.read().decode("utf-8", "replace")
            lines.extend(line.strip() for line in text.splitlines() if line.strip())


def pybullet_reason(lines: Sequence[str]) -> str:
    """PyBullet's own reason among its printed ``lines``, as one line ("" when none): its
    errors, and the warnings that say what it could not find."""
    text = " ".join(line for line in lines if "build time" not in line)
    marks = list(_MARK.finditer(text))
    messages = [
        (mark.group(1), text[mark.end() : after.start() if after else len(text)].strip())
        for mark, after in zip(marks, [*marks[1:], None])
    ]
    if not marks and text:
        messages = [("Error", text)]
    wanted = [m for kind, m in messages if kind == "Error" or "cannot" in m.lower() or "find" in m]
    return "; ".join(dict.fromkeys(m for m in wanted if m))[:400]
