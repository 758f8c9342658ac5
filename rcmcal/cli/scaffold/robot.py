"""``rcmcal new-plugin --kind robot``: scaffold a pip-installable robot plugin package from a URDF.

The package (``rcmcal-NAME/``) holds a pyproject with the ``rcmcal`` entry point, the robot
module (a :class:`~rcmcal.robot.spec.RobotSpec` whose every field is filled with what can be
derived from the URDF, the choices only the author can make marked ``TODO(author)``), the URDF
as package data found with :mod:`importlib.resources`, a test that runs
:func:`rcmcal.testing.check_plugin`, and a README.

What is derived (the bare-URDF defaults of :func:`rcmcal.robot.resolve.resolve_robot`): the tip frame
(the end of the longest chain), the needle axis (+z of the tip frame), a well-conditioned home
pose within the joint limits, the planes (from the needle at home), and candidate instrument
parameters (the translations of the fixed joints between the last movable joint and the tip).

Names from the URDF (robot, links, joints) are data, never code: they enter the generated
Python only as ``repr`` literals, and comments and the README only as ``ascii`` literals (one
line, quoted, escaped), whatever they hold (newlines, quotes, backslashes, unicode). Every
generated module is parsed back and its values compared with what was meant before anything is
written; the package is built in a temporary folder and moved into place whole.
"""

from __future__ import annotations

import ast
import re
import textwrap
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from rcmcal import __version__
from rcmcal.cli.scaffold.common import (
    ScaffoldError,
    check_output,
    names_for,
    parses,
    pyproject,
    write_package,
)
from rcmcal.cli.scaffold.common import q as _q
from rcmcal.cli.scaffold.common import shown as _shown
from rcmcal.files import read_file_bytes
from rcmcal.robot.model import RobotModel
from rcmcal.robot.spec import RobotSpec
from rcmcal.units import joint_scale, joint_unit

#: Largest URDF the scaffold reads (bytes), as rcmcal's description reader.
MAX_URDF_BYTES = 64 * 1024 * 1024
#: Longest file name kept for the packaged URDF (the rest of the name is cut).
MAX_URDF_NAME = 100
#: Decimal places of the home pose written into the robot module (degrees or mm).
HOME_DECIMALS = 3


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


def chain_links(urdf_text: str, frame: str) -> list[str]:
    """The links from the root to link (or joint) ``frame``, root first (a URDF that
    :class:`~rcmcal.robot.model.RobotModel` has already loaded)."""
    parent_of, child_of = {}, {}
    for joint in ET.fromstring(urdf_text).findall("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is not None and child is not None:
            parent_of[child.get("link")] = parent.get("link")
            child_of[joint.get("name")] = child.get("link")
    link = child_of.get(frame, frame) if frame not in parent_of else frame
    chain = [link]
    while chain[-1] in parent_of and len(chain) <= len(parent_of):
        chain.append(parent_of[chain[-1]])
    return chain[::-1]


def derive_spec(
    name: str,
    urdf: Path,
    tip_frame: str | None = None,
    needle_axis: str | None = None,
    needle_length_m: float | None = None,
) -> tuple[RobotSpec, RobotModel]:
    """The robot spec derived from a bare URDF (SI units; the URDF path as given)."""
    from rcmcal.robot.resolve import resolve_robot

    model = RobotModel.load(urdf)
    setup = resolve_robot(
        str(urdf), {}, tip_frame=tip_frame, needle_axis=needle_axis, needle_length_m=needle_length_m
    )
    home = {}
    for joint_name, value in zip(model.joint_names, setup.home):
        scale = joint_scale(model.movable_joint(joint_name).type)
        home[joint_name] = round(value / scale, HOME_DECIMALS) * scale  # as the file shows it
    spec = RobotSpec(
        name=name,
        description=f"{_one_line(model.name)} ({model.dof}-DoF) from {_one_line(urdf.name)}",
        urdf=str(urdf),
        tip_frame=setup.spec.tip_frame,
        needle_axis=tuple(float(v) for v in setup.spec.needle_axis),
        home=home,
        aliases={},
        instrument_parameters=setup.spec.instrument_parameters,
        planes=(),
        needle_length_m=setup.spec.needle_length_m,
    )
    return spec, model


def _one_line(text: str, limit: int = 60) -> str:
    """``text`` with its whitespace runs (newlines included) as single spaces, cut to
    ``limit`` characters: fit for a one-line description."""
    flat = " ".join(str(text).split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


def packaged_urdf_name(urdf: Path) -> str:
    """The URDF's file name inside the package: safe characters only, ``.urdf`` at the end."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", urdf.name).strip("._") or "robot"
    stem = stem.removesuffix(".urdf")[:MAX_URDF_NAME]
    return f"{stem}.urdf"


def scaffold_plugin(
    name: str,
    urdf: str | Path,
    output: str | Path | None = None,
    tip_frame: str | None = None,
    needle_axis: str | None = None,
    needle_length_m: float | None = None,
) -> ScaffoldResult:
    """Write the plugin package for robot ``name`` from ``urdf`` into ``output``
    (default ``./rcmcal-NAME``). Refuses an existing non-empty folder; writes nothing unless
    the whole package is written."""
    from rcmcal.plugin.manager import default_registry
    from rcmcal.testing import check_robot_spec

    distribution, module = names_for(name)
    directory = Path(output) if output is not None else Path(distribution)
    check_output(directory)
    urdf = Path(urdf)
    if not urdf.exists():
        raise ScaffoldError(f"URDF file not found: {urdf}")
    # one bounded read of a regular file: what is packaged is what was checked
    urdf_bytes = read_file_bytes(urdf, "URDF", ScaffoldError, limit=MAX_URDF_BYTES)
    if name in default_registry().robots:
        raise ScaffoldError(
            f"a robot named {name!r} is already registered (see `rcmcal robots`); "
            "two plugins registering one name conflict, so choose another name"
        )
    spec, model = derive_spec(name, urdf, tip_frame, needle_axis, needle_length_m)
    report = check_robot_spec(spec, raise_on_failure=False)
    urdf_name = packaged_urdf_name(urdf)
    urdf_text = urdf_bytes.decode("utf-8", errors="replace")
    robot_module = _robot_module(name, spec, model, urdf, urdf_name, urdf_text)
    _verify_module(robot_module, _expected_values(spec, urdf_name))
    files: dict[Path, str | bytes] = {
        Path("src", module, "urdf", urdf_name): urdf_bytes,
        Path("pyproject.toml"): pyproject(name, distribution, module, "robot", "urdf/*.urdf"),
        Path("src", module, "__init__.py"): robot_module,
        Path("tests", f"test_{module}.py"): _test_module(name, module),
        Path("README.md"): _readme(name, distribution, module, urdf_name, spec),
    }
    written = write_package(directory, files)
    result = ScaffoldResult(directory, distribution, module, name, spec, written)
    result.warnings = [*report.problems, *report.warnings]
    result.todos = [
        line.strip()
        for line in robot_module.splitlines()
        if "TODO(author)" in line and line.strip().startswith("#")
    ]
    return result


def _expected_values(spec: RobotSpec, urdf_name: str) -> dict[str, object]:
    """What the generated robot module's literals must evaluate to."""
    return {
        "ROBOT_NAME": spec.name,
        "URDF_FILE": urdf_name,
        "DESCRIPTION": spec.description,
        "TIP_FRAME": spec.tip_frame,
        "INSTRUMENT_PARAMETERS": tuple(spec.instrument_parameters),
        "HOME": list(spec.home),  # the keys; the values are rounded for people
    }


#: The only statements and functions a generated robot module holds at its top level.
_ALLOWED_STATEMENTS = (ast.Expr, ast.Import, ast.ImportFrom, ast.Assign, ast.AnnAssign)
_ALLOWED_FUNCTIONS = frozenset({"urdf_path", "home_si", "rcmcal_robots"})


def _verify_module(text: str, expected: dict[str, object]) -> None:
    """Parse the generated module back: only docstring, imports, literal assignments and
    functions at its top level, and each literal equal to what was meant."""
    tree = parses(text, "robot module")
    values = {}
    for index, node in enumerate(tree.body):
        if isinstance(node, ast.FunctionDef) and node.name in _ALLOWED_FUNCTIONS:
            continue
        is_docstring = index == 0 and isinstance(node, ast.Expr)
        if not isinstance(node, _ALLOWED_STATEMENTS) or (
            isinstance(node, ast.Expr) and not is_docstring
        ):
            raise ScaffoldError(
                f"generated robot module: unexpected statement at line {node.lineno}"
            )
        if isinstance(node, ast.Assign | ast.AnnAssign):
            target = node.targets[0] if isinstance(node, ast.Assign) else node.target
            values[target.id] = ast.literal_eval(node.value)
    for key, value in expected.items():
        got = list(values.get(key, {})) if key == "HOME" else values.get(key)
        if got != value:  # pragma: no cover - a template bug, never the user's input
            raise ScaffoldError(f"generated robot module: {key} is {got!r}, not {value!r}")


# -- templates ---------------------------------------------------------------------------


def _str_tuple(items: list[str]) -> str:
    inner = ", ".join(_q(item) for item in items)
    return f"({inner},)" if len(items) == 1 else f"({inner})"


def _fmt(value: float) -> str:
    text = f"{value:.{HOME_DECIMALS}f}".rstrip("0")
    return text + "0" if text.endswith(".") else text


def _vector(values: Iterable[float]) -> str:
    return "(" + ", ".join(repr(round(float(v), 12) + 0.0) for v in values) + ")"


def _home_lines(spec: RobotSpec, model: RobotModel) -> tuple[list[str], list[str]]:
    """The lines of the HOME dict (degrees or mm, the limits in a comment) and the names of
    the prismatic joints."""
    lines, prismatic = [], []
    for k, joint_name in enumerate(model.joint_names):
        kind = model.movable_joint(joint_name).type
        if kind == "prismatic":
            prismatic.append(joint_name)
        scale, unit = joint_scale(kind), joint_unit(kind)
        value = spec.home[joint_name] / scale
        lo, hi = model.lower[k] / scale, model.upper[k] / scale
        limits = "continuous" if kind == "continuous" else f"limits [{lo:.1f}, {hi:.1f}] {unit}"
        lines.append(f"    {_q(joint_name)}: {_fmt(value)},  # {limits}")
    return lines, prismatic


def _robot_module(
    name: str, spec: RobotSpec, model: RobotModel, urdf: Path, urdf_name: str, urdf_text: str
) -> str:
    from rcmcal.geometry.plane import derive_plane_specs
    from rcmcal.robot.rcm import Needle

    needle = Needle(model, spec.tip_frame, spec.needle_axis)
    state = needle.state(model.configuration(spec.home))
    planes = derive_plane_specs(state.direction)
    home_lines, prismatic = _home_lines(spec, model)
    chain = chain_links(urdf_text, spec.tip_frame)
    tool_links = "\n".join(f"#   {_shown(link)}" for link in chain[-4:])
    instrument = "".join(f"    {_q(p)},\n" for p in spec.instrument_parameters)
    alias_examples = "".join(
        f"    # 't{k}': {_shown(p)},\n" for k, p in enumerate(spec.instrument_parameters, start=1)
    )
    plane_lines = "\n".join(f"#   {p.name}: normal {_vector(p.normal)}" for p in planes)
    tip = ", ".join(f"{v * 1e3:.1f}" for v in state.tip)
    direction = ", ".join(f"{v:+.3f}" for v in state.direction)
    return f'''\
"""rcmcal robot plugin: {name}.

Generated by ``rcmcal new-plugin`` (rcmcal {__version__}) from a URDF with {model.dof} movable
joints (the URDF's file and robot names are in the comment below). Every value below was
derived from the URDF; the lines marked ``TODO(author)`` are decisions only you can make. Run
``pytest`` after each change: it runs rcmcal's contract check (:func:`rcmcal.testing.check_plugin`).

Units: :class:`~rcmcal.plugin.RobotSpec` takes SI (metres, radians), as URDF does.
``HOME`` below is in degrees (millimetres for prismatic joints), the needle in millimetres;
both are converted in :func:`rcmcal_robots`.
"""

from __future__ import annotations

import math
from importlib import resources

from rcmcal.plugin import PlaneSpec, RobotSpec, hookimpl

# From the URDF file {_shown(urdf.name)}, robot {_shown(model.name)}.
ROBOT_NAME = {_q(name)}
URDF_FILE = {_q(urdf_name)}  # package data: the folder urdf/ beside this module

# TODO(author): one line shown by `rcmcal robots`.
DESCRIPTION = {_q(spec.description)}

# TODO(author): the frame at the needle tip. Derived: the end of the URDF's longest chain,
# whose last links are
{tool_links}
# Add a fixed joint and a link for your needle's tip to the URDF if it has none; name it here.
TIP_FRAME = {_q(spec.tip_frame)}

# TODO(author): the needle direction, hub -> tip, in TIP_FRAME (a unit vector). Derived: +z.
NEEDLE_AXIS = {_vector(spec.needle_axis)}

# TODO(author): the pose the calibration starts from: degrees for revolute joints,
# millimetres for prismatic ones. Derived: a well-conditioned pose inside the joint limits
# (rcmcal.robot.setup.well_conditioned_home), where the needle can move in all five task
# directions. There the needle tip is at ({tip}) mm, pointing ({direction}).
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


@hookimpl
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

        - `TIP_FRAME` (derived: {_shown(spec.tip_frame)}, the end of the longest chain) and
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
