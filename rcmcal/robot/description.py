"""Robot descriptions before any kinematics: reading a URDF or expanding a xacro, with the
options (xacro arguments, package folders) that say how.

Everything below works on the XML alone, so a malformed file is refused with one line that names
the file, the element and the value, before Pinocchio (whose C++ parser can crash or loop on a
bad tree) ever sees it. Units: SI (m, rad), as in URDF.

- :mod:`rcmcal.robot.urdf_xml`: bytes -> element tree, safely; the numbers of the file.
- :mod:`rcmcal.robot.urdf_joints`: the joints and the root link, checked; the chain to a frame.
- :mod:`rcmcal.robot.tip_choice`: the default tip frame of a bare URDF.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rcmcal.errors import ArgumentError, RobotModelError
from rcmcal.files import read_file_bytes
from rcmcal.robot import packages as ros_packages
from rcmcal.robot.urdf_joints import chain_to, read_structure
from rcmcal.robot.urdf_xml import MAX_URDF_BYTES, parse_xml
from rcmcal.robot.xacro_sandbox import expand_xacro

#: File names taken as robot descriptions (not registered names).
DESCRIPTION_SUFFIXES = (".urdf", ".URDF", ".xacro")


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
