"""``rcmcal new-plugin``: scaffold a pip-installable robot plugin package from a URDF.

The package (``rcmcal-NAME/``) holds a pyproject with the ``rcmcal`` entry point, the robot
module (a :class:`~rcmcal.descriptors.RobotSpec` whose every field is filled with what can be
derived from the URDF, the choices only the author can make marked ``TODO(author)``), the URDF
as package data found with :mod:`importlib.resources`, a test that runs
:func:`rcmcal.testing.check_plugin`, and a README.

What is derived (the bare-URDF defaults of :func:`rcmcal.robot_setup.resolve_robot`): the tip frame
(the end of the longest chain), the needle axis (+z of the tip frame), a well-conditioned home
pose within the joint limits, the planes (from the needle at home), and candidate instrument
parameters (the translations of the fixed joints between the last movable joint and the tip).
"""

from __future__ import annotations

import json
import keyword
import math
import re
import shutil
import textwrap
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from rcmcal import __version__
from rcmcal.descriptors import RobotSpec
from rcmcal.errors import RcmcalError
from rcmcal.robot import RobotModel

NAME_PATTERN = re.compile(r"^[a-z][a-z0-9]*([-_][a-z0-9]+)*$")
#: Decimal places of the home pose written into the robot module (degrees or mm).
HOME_DECIMALS = 3


class ScaffoldError(RcmcalError):
    """The plugin cannot be scaffolded: bad name, unusable URDF, output folder not empty."""


@dataclass
class ScaffoldResult:
    """What :func:`scaffold_plugin` wrote and derived."""

    directory: Path
    distribution: str
    module: str
    robot: str
    spec: RobotSpec
    files: list[Path] = field(default_factory=list)
    todos: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def names_for(name: str) -> tuple[str, str]:
    """(distribution, import name) of the plugin package for robot ``name``."""
    if not NAME_PATTERN.match(name):
        raise ScaffoldError(
            f"robot name {name!r}: use lowercase letters and digits, words joined by - or _ "
            "(e.g. ur5-needle), starting with a letter"
        )
    stem = name.replace("_", "-")
    distribution = f"rcmcal-{stem}"
    module = "rcmcal_" + stem.replace("-", "_")
    if keyword.iskeyword(module) or not module.isidentifier():  # pragma: no cover - defensive
        raise ScaffoldError(f"robot name {name!r} gives no valid Python module name")
    return distribution, module


@dataclass(frozen=True)
class _UrdfJoint:
    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]


def _joints(urdf_text: str) -> list[_UrdfJoint]:
    root = ET.fromstring(urdf_text)
    joints = []
    for element in root.findall("joint"):
        origin = element.find("origin")
        xyz_text = origin.get("xyz", "0 0 0") if origin is not None else "0 0 0"
        joints.append(
            _UrdfJoint(
                element.get("name"),
                element.get("type"),
                element.find("parent").get("link"),
                element.find("child").get("link"),
                tuple(float(v) for v in xyz_text.split()),
            )
        )
    return joints


def chain_to(joints: list[_UrdfJoint], frame: str) -> list[_UrdfJoint]:
    """The joints from the root to link (or joint) ``frame``, root first."""
    by_child = {j.child: j for j in joints}
    by_name = {j.name: j for j in joints}
    link = by_name[frame].child if frame in by_name and frame not in by_child else frame
    chain = []
    while link in by_child:
        joint = by_child[link]
        chain.append(joint)
        link = joint.parent
    return chain[::-1]


def _check_output(directory: Path) -> None:
    if directory.exists():
        if not directory.is_dir():
            raise ScaffoldError(f"{directory} exists and is not a folder; choose another with -o")
        if any(directory.iterdir()):
            raise ScaffoldError(
                f"{directory} exists and is not empty; refusing to overwrite it "
                "(choose another folder with -o, or remove it)"
            )


def derive_spec(
    name: str,
    urdf: Path,
    tip_frame: str | None = None,
    needle_axis: str | None = None,
) -> tuple[RobotSpec, RobotModel, list[_UrdfJoint]]:
    """The robot spec derived from a bare URDF (SI units; the URDF path as given)."""
    from rcmcal.plugins import PluginRegistry, new_manager
    from rcmcal.robot_setup import resolve_robot

    model = RobotModel.load(urdf)
    empty = PluginRegistry(manager=new_manager())
    setup = resolve_robot(str(urdf), tip_frame=tip_frame, needle_axis=needle_axis, registry=empty)
    joints = _joints(urdf.read_text(encoding="utf-8"))
    home = {}
    for joint_name, value in zip(model.joint_names, setup.home):
        kind = model.movable_joint(joint_name).type
        shown = round(value * 1e3 if kind == "prismatic" else math.degrees(value), HOME_DECIMALS)
        home[joint_name] = shown * 1e-3 if kind == "prismatic" else math.radians(shown)
    spec = RobotSpec(
        name=name,
        description=f"{model.name} ({model.dof}-DoF) from {urdf.name}",
        urdf=str(urdf),
        tip_frame=setup.spec.tip_frame,
        needle_axis=tuple(float(v) for v in setup.spec.needle_axis),
        home=home,
        aliases={},
        instrument_parameters=setup.spec.instrument_parameters,
        planes=(),
    )
    return spec, model, joints


def scaffold_plugin(
    name: str,
    urdf: str | Path,
    output: str | Path | None = None,
    tip_frame: str | None = None,
    needle_axis: str | None = None,
) -> ScaffoldResult:
    """Write the plugin package for robot ``name`` from ``urdf`` into ``output``
    (default ``./rcmcal-NAME``). Refuses an existing non-empty folder."""
    from rcmcal.plugins import default_registry
    from rcmcal.testing import check_robot_spec

    distribution, module = names_for(name)
    directory = Path(output) if output is not None else Path(distribution)
    _check_output(directory)
    urdf = Path(urdf)
    if not urdf.is_file():
        raise ScaffoldError(f"URDF file not found: {urdf}")
    if name in default_registry().robots:
        raise ScaffoldError(
            f"a robot named {name!r} is already registered (see `rcmcal robots`); "
            "two plugins registering one name conflict, so choose another name"
        )
    spec, model, joints = derive_spec(name, urdf, tip_frame, needle_axis)
    report = check_robot_spec(spec, raise_on_failure=False)

    package = directory / "src" / module
    urdf_name = re.sub(r"[^A-Za-z0-9._-]+", "_", urdf.name)
    if not urdf_name.endswith(".urdf"):
        urdf_name += ".urdf"
    result = ScaffoldResult(directory, distribution, module, name, spec)
    result.warnings = [*report.problems, *report.warnings]
    files = {
        directory / "pyproject.toml": _pyproject(name, distribution, module),
        package / "__init__.py": _robot_module(name, module, spec, model, joints, urdf, urdf_name),
        directory / "tests" / f"test_{module}.py": _test_module(name, module),
        directory / "README.md": _readme(name, distribution, module, urdf_name, spec),
    }
    (package / "urdf").mkdir(parents=True, exist_ok=True)
    shutil.copyfile(urdf, package / "urdf" / urdf_name)
    result.files.append(package / "urdf" / urdf_name)
    for path, text in files.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        result.files.append(path)
    result.todos = [
        line.strip()
        for line in files[package / "__init__.py"].splitlines()
        if "TODO(author)" in line and line.strip().startswith("#")
    ]
    return result


# -- templates ---------------------------------------------------------------------------


def _pyproject(name: str, distribution: str, module: str) -> str:
    return f"""\
[build-system]
requires = ["setuptools>=61"]
build-backend = "setuptools.build_meta"

[project]
name = "{distribution}"
version = "0.1.0"
description = "rcmcal robot plugin: {name}"
readme = "README.md"
requires-python = ">=3.10"
dependencies = ["rcmcal>=0.1"]

[project.optional-dependencies]
test = ["pytest>=7"]

# The entry point rcmcal discovers: `rcmcal robots` lists the robot once this is installed.
[project.entry-points.rcmcal]
{name} = "{module}"

[tool.setuptools.packages.find]
where = ["src"]

[tool.setuptools.package-data]
{module} = ["urdf/*.urdf"]
"""


def _q(text: str) -> str:
    """A double-quoted Python string literal."""
    return json.dumps(text)


def _str_tuple(items: list[str]) -> str:
    inner = ", ".join(_q(item) for item in items)
    return f"({inner},)" if len(items) == 1 else f"({inner})"


def _fmt(value: float) -> str:
    text = f"{value:.{HOME_DECIMALS}f}".rstrip("0")
    return text + "0" if text.endswith(".") else text


def _vector(values) -> str:  # noqa: ANN001
    return "(" + ", ".join(repr(round(float(v), 12) + 0.0) for v in values) + ")"


def _robot_module(
    name: str,
    module: str,
    spec: RobotSpec,
    model: RobotModel,
    joints: list[_UrdfJoint],
    urdf: Path,
    urdf_name: str,
) -> str:
    from rcmcal.planes import derive_plane_specs
    from rcmcal.rcm import Needle

    needle = Needle(model, spec.tip_frame, spec.needle_axis)
    q_home = model.configuration(spec.home)
    state = needle.state(q_home)
    planes = derive_plane_specs(state.direction)
    home_lines, prismatic = [], []
    for k, joint_name in enumerate(model.joint_names):
        kind = model.movable_joint(joint_name).type
        if kind == "prismatic":
            prismatic.append(joint_name)
            value, unit = spec.home[joint_name] * 1e3, "mm"
            lo, hi = model.lower[k] * 1e3, model.upper[k] * 1e3
        else:
            value, unit = math.degrees(spec.home[joint_name]), "deg"
            lo, hi = math.degrees(model.lower[k]), math.degrees(model.upper[k])
        limits = f"limits [{lo:.1f}, {hi:.1f}] {unit}"
        if kind == "continuous":
            limits = "continuous"
        home_lines.append(f"    {_q(joint_name)}: {_fmt(value)},  # {limits}")
    chain = [j.child for j in chain_to(joints, spec.tip_frame)]
    tool_links = ", ".join(chain[-4:])
    instrument = "".join(f"    {_q(p)},\n" for p in spec.instrument_parameters)
    alias_examples = "".join(
        f'    # "t{k}": {_q(p)},\n' for k, p in enumerate(spec.instrument_parameters, start=1)
    )
    plane_lines = "\n".join(f"#   {p.name}: normal {_vector(p.normal)}" for p in planes)
    tip = ", ".join(f"{v * 1e3:.1f}" for v in state.tip)
    direction = ", ".join(f"{v:+.3f}" for v in state.direction)
    return f'''\
"""rcmcal robot plugin: {name}.

Generated by ``rcmcal new-plugin {name} --urdf {urdf.name}`` (rcmcal {__version__}) from
``{model.name}`` ({model.dof} movable joints). Every value below was derived from the URDF;
the lines marked ``TODO(author)`` are decisions only you can make. Run ``pytest`` after each
change: it runs rcmcal's contract check (:func:`rcmcal.testing.check_plugin`).

Units: :class:`~rcmcal.descriptors.RobotSpec` takes SI (metres, radians), as URDF does.
``HOME`` below is in degrees (millimetres for prismatic joints), the needle in millimetres;
both are converted in :func:`rcmcal_robots`.
"""

from __future__ import annotations

import math
from importlib import resources

import rcmcal
from rcmcal.descriptors import PlaneSpec, RobotSpec

ROBOT_NAME = {_q(name)}
URDF_FILE = {_q(urdf_name)}  # package data: urdf/{urdf_name}

# TODO(author): one line shown by `rcmcal robots`.
DESCRIPTION = {_q(spec.description)}

# TODO(author): the frame at the needle tip. Derived: the end of the URDF's longest chain,
# whose last links are
#   {tool_links}
# Add a fixed joint and a link for your needle's tip to the URDF if it has none; name it here.
TIP_FRAME = {_q(spec.tip_frame)}

# TODO(author): the needle direction, hub -> tip, in TIP_FRAME (a unit vector). Derived: +z.
NEEDLE_AXIS = {_vector(spec.needle_axis)}

# TODO(author): the pose the calibration starts from: degrees for revolute joints,
# millimetres for prismatic ones. Derived: a well-conditioned pose inside the joint limits
# (rcmcal.robot_setup.well_conditioned_home), where the needle can move in all five task directions.
# There the needle tip is at ({tip}) mm, pointing ({direction}).
# Replace it with your robot's working pose, away from singularities and the joint limits.
HOME = {{
{chr(10).join(home_lines)}
}}
PRISMATIC_JOINTS = {_str_tuple(prismatic)}  # joints whose HOME value is in millimetres

# TODO(author): short names for the parameters you talk about (a paper's d1, d2, ...).
# Every parameter is "<urdf joint>.<component>", component one of x y z roll pitch yaw offset.
ALIASES: dict[str, str] = {{
{alias_examples}}}

# TODO(author): the parameters a new instrument (needle holder, cannula) changes: the ones a
# calibration adjusts (aliases allowed). Derived: the translations of the fixed joints between
# the last movable joint and the tip frame.
INSTRUMENT_PARAMETERS = (
{instrument})

# TODO(author): fix the two working planes once your camera views are set up, e.g.
# (PlaneSpec("xz", (0.0, 1.0, 0.0)), PlaneSpec("yz", (1.0, 0.0, 0.0))); each normal (world
# frame) must be perpendicular to the needle at home. Empty: derived from the needle at home,
# which at the home pose above gives
{plane_lines}
PLANES: tuple[PlaneSpec, ...] = ()

# TODO(author): your needle: shoulder-to-tip length, and the RCM distance from the tip (mm).
NEEDLE_LENGTH_MM = {_fmt(spec.needle_length_m * 1e3)}
RCM_DISTANCE_MM = {_fmt(spec.rcm_distance_m * 1e3)}


def urdf_path() -> str:
    """The packaged URDF, found with importlib.resources (wheel and editable install alike)."""
    return str(resources.files(__name__) / "urdf" / URDF_FILE)


def home_si() -> dict[str, float]:
    """HOME in SI units (radians, metres)."""
    return {{
        joint: value * 1e-3 if joint in PRISMATIC_JOINTS else math.radians(value)
        for joint, value in HOME.items()
    }}


@rcmcal.hookimpl
def rcmcal_robots() -> list[RobotSpec]:
    return [
        RobotSpec(
            name=ROBOT_NAME,
            description=DESCRIPTION,
            urdf=urdf_path(),
            tip_frame=TIP_FRAME,
            needle_axis=NEEDLE_AXIS,
            home=home_si(),
            aliases=ALIASES,
            instrument_parameters=INSTRUMENT_PARAMETERS,
            planes=PLANES,
            needle_length_m=NEEDLE_LENGTH_MM * 1e-3,
            rcm_distance_m=RCM_DISTANCE_MM * 1e-3,
        )
    ]
'''


def _test_module(name: str, module: str) -> str:
    return f'''\
"""Tests of the {name} plugin, with rcmcal's test kit (rcmcal.testing)."""

from rcmcal.testing import check_plugin, registry_with

import {module}


def test_the_plugin_registers_the_robot():
    registry = registry_with({module})  # only this plugin, no installed entry points
    assert {_q(name)} in registry.robots


def test_the_robot_meets_the_contract():
    # URDF loads, tip frame exists, home within limits, maneuvers reachable in both planes
    check_plugin({module})
'''


def _readme(name: str, distribution: str, module: str, urdf_name: str, spec: RobotSpec) -> str:
    return textwrap.dedent(
        f"""\
        # {distribution}

        An rcmcal robot plugin: registers the robot `{name}`
        (URDF `src/{module}/urdf/{urdf_name}`) through the `rcmcal` entry-point group.
        Scaffolded by `rcmcal new-plugin`.

        ## Finish it

        The robot module `src/{module}/__init__.py` holds values derived from the URDF.
        Decide each line marked `TODO(author)`:

        - `TIP_FRAME` (derived: `{spec.tip_frame}`, the end of the longest chain) and
          `NEEDLE_AXIS` (derived: +z of the tip frame);
        - `HOME`, in degrees (mm for prismatic joints), derived: a well-conditioned pose;
        - `ALIASES` and `INSTRUMENT_PARAMETERS` (derived: the tool's fixed-joint translations);
        - `PLANES` (derived from the needle at home), `NEEDLE_LENGTH_MM`, `RCM_DISTANCE_MM`.

        Only the URDF's kinematics are used: meshes are not copied and not needed.

        ## Install, check, use

        ```sh
        pip install -e '.[test]'
        python -m pytest          # rcmcal.testing's contract check
        rcmcal robots             # lists {name}
        rcmcal protocol {name}    # the calibration protocol
        rcmcal trajectory {name} --plane PLANE -o traj.csv
        ```

        See rcmcal's `docs/plugins.md` for every hook and `docs/user-guide.md` to calibrate.
        """
    )
