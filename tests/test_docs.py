"""The docs: every hook documented (signature and example) and exercised by a test; the
Python examples work; the shell commands the docs show work when followed literally.

Convention in docs/*.md: ```sh blocks run as written, in order, in one empty folder (with
``examples/`` reachable), and are tested here when every rcmcal command they use exists in
``rcmcal --help``; ```text blocks are templates with the reader's names in capitals.
"""

from __future__ import annotations

import inspect
import os
import re
import stat
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from rcmcal.plugin import hookspecs
from rcmcal.plugin.manager import hook_names
from rcmcal.robot.spec import RobotSpec, load_robot_spec
from rcmcal.testing import registry_with
from tests.cli.test_scaffold import CleanEnv, build_backend_path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
GUIDE = DOCS / "plugins.md"
DOC_FILES = ("plugins.md", "user-guide.md")
FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```", re.M | re.S)


def blocks(path: Path, language: str) -> list[str]:
    return [body for lang, body in FENCE.findall(path.read_text()) if lang == language]


def hookspec_names() -> list[str]:
    return [
        name
        for name, fn in inspect.getmembers(hookspecs, inspect.isfunction)
        if name.startswith("rcmcal_")
    ]


def test_the_plugin_manager_knows_every_hookspec():
    assert sorted(hookspec_names()) == sorted(hook_names())


@pytest.mark.parametrize("name", hookspec_names())
def test_every_hook_is_documented_with_its_signature_and_an_example(name):
    guide = GUIDE.read_text()
    returns = inspect.signature(getattr(hookspecs, name)).return_annotation
    heading = f"### `{name}() -> {returns}`"
    assert heading in guide, f"docs/plugins.md lacks the heading {heading}"
    section = guide.split(heading, 1)[1].split("\n### ", 1)[0].split("\n## ", 1)[0]
    examples = re.findall(r"```python\n(.*?)```", section, re.S)
    assert any(f"def {name}()" in code and "@hookimpl" in code for code in examples), (
        f"docs/plugins.md: the section of {name} has no example implementing it"
    )


@pytest.mark.parametrize("name", hookspec_names())
def test_every_hook_is_exercised_by_a_test(name):
    users = [
        path.name
        for path in sorted((ROOT / "tests").rglob("test_*.py"))
        if path.name != "test_docs.py" and name in path.read_text()
    ]
    assert users, f"no test under tests/ implements or calls the hook {name}"


@pytest.mark.parametrize("doc", DOC_FILES)
def test_the_python_examples_compile(doc):
    for index, code in enumerate(blocks(DOCS / doc, "python")):
        compile(code, f"{doc}[python block {index}]", "exec")


def _run_example(code: str, module_name: str = "docs_example") -> types.ModuleType:
    module = types.ModuleType(module_name)
    exec(compile(code, f"<{module_name}>", "exec"), module.__dict__)
    return module


def _example_for(hook: str) -> str:
    return next(code for code in blocks(GUIDE, "python") if f"def {hook}()" in code)


def test_the_robot_example_registers_a_robot(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "examples" / "rcmcal-example-arm" / "src"))
    # its URDF is package data: run it as the module of an existing package
    module = _run_example(_example_for("rcmcal_robots"), "rcmcal_example_arm")
    spec = registry_with(module).robot("myarm")
    assert isinstance(spec, RobotSpec) and spec.urdf.endswith("urdf/myarm.urdf")
    assert spec.instrument_parameters == ("t1", "t2")


def test_the_segmenter_example_segments_a_frame():
    module = _run_example(_example_for("rcmcal_segmenters"))
    spec = registry_with(module).segmenter("dark")
    frame = np.full((40, 60, 3), 220, np.uint8)
    frame[18:22, 5:50] = 80  # the needle
    frame[15:25, 45:55] = 10  # its shoulder
    seg = spec.factory().segment(frame)
    assert seg.needle_mask.sum() > seg.shoulder_mask.sum() > 0 and spec.available


def test_the_camera_driver_example_grabs_frames():
    from rcmcal.drivers.options import parse_options

    module = _run_example(_example_for("rcmcal_camera_drivers"))
    spec = registry_with(module).camera_driver("labcam")
    camera = spec.factory(**parse_options(spec.options, {"exposure_us": "5000"}, spec.name))
    camera.open()
    camera.start()
    camera.stop()
    frames = list(camera.frames())
    camera.close()
    assert camera.exposure_us == 5000.0 and [f.index for f in frames] == list(range(len(frames)))


def test_the_robot_driver_example_executes(eye5dof):
    module = _run_example(_example_for("rcmcal_robot_drivers"))
    spec = registry_with(module).robot_driver("labarm")
    robot = spec.factory(setup=eye5dof, host="10.0.0.2")
    q = np.zeros((3, eye5dof.model.dof))
    assert robot.host == "10.0.0.2" and np.array_equal(robot.execute([], np.zeros(3), q), q)


def test_the_yaml_robot_spec_of_the_guide_is_valid(tmp_path):
    (yaml_text,) = [b for b in blocks(GUIDE, "yaml") if "tip_frame" in b]
    urdf = ROOT / "examples/rcmcal-example-arm/src/rcmcal_example_arm/urdf/example_arm.urdf"
    (tmp_path / "example_arm.urdf").write_bytes(urdf.read_bytes())
    (tmp_path / "myarm.yaml").write_text(yaml_text)
    spec = load_robot_spec(tmp_path / "myarm.yaml")
    assert spec.name == "myarm" and len(spec.planes) == 2


# -- the shell commands, followed literally ----------------------------------------------


def _commands() -> set[str]:
    done = subprocess.run(
        [sys.executable, "-m", "rcmcal", "--help"], capture_output=True, text=True
    )
    listing = done.stdout.split("positional arguments:")[1].split("options:")[0]
    return set(re.findall(r"^    (\S+)", listing, re.M))


def _script(path: Path, text: str) -> None:
    path.write_text("#!/bin/sh\n" + text)
    path.chmod(path.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)


def _shell_env(tmp_path: Path) -> dict[str, str]:
    """A clean environment whose bin/ has `rcmcal` and `pip` (this environment's packages
    visible, what the docs install going into the clean one only)."""
    env = CleanEnv(tmp_path / "venv")
    bin_dir = Path(env.python).parent
    # this checkout's rcmcal (the shared environment may hold another's), its plugins the env's
    _script(bin_dir / "rcmcal", f'PYTHONPATH="{ROOT}" exec "{env.python}" -m rcmcal "$@"\n')
    backend = build_backend_path()
    pip_env = ""
    if backend is not None:
        pip_env = "PIP_NO_BUILD_ISOLATION=0 " + (f'PYTHONPATH="{backend}" ' if backend else "")
    _script(bin_dir / "pip", f'{pip_env}exec "{env.python}" -m pip "$@"\n')
    variables = dict(env.env)
    variables["PATH"] = f"{bin_dir}{os.pathsep}{variables.get('PATH', '')}"
    return variables


#: The vendor's packages the guide's last section starts from, in the folder it runs in.
VENDOR_PACKAGES = ("lbr_description", "lbr_ros2_control")


def _run_block(doc: str, index: int, block: str, work: Path, env: dict[str, str]) -> str:
    """Run one ``sh`` block in ``work``; its stderr."""
    done = subprocess.run(
        ["bash", "-euo", "pipefail", "-c", block], capture_output=True, text=True, cwd=work, env=env
    )
    assert done.returncode == 0, f"{doc} sh block {index}:\n{block}\n{done.stderr[-2000:]}"
    assert "Traceback" not in done.stderr, f"{doc} sh block {index}:\n{done.stderr}"
    return done.stderr


def _is_vendor_block(block: str) -> bool:
    return "rcmcal mount" in block and block not in sequence_blocks()


#: The user guide's section that takes a 6-axis arm through every command, and the files it
#: starts from (copied into its folder, as the section says).
SEQUENCE = "## 8. The whole sequence on a 6-axis arm"
SEQUENCE_DATA = (
    "tests/data/vendor_arms/ur5e/ur5e.urdf",
    "tests/data/bard_pivot/PivotCalibration",
    "tests/data/opencv_left",
)


def sequence_blocks() -> list[str]:
    """The ``sh`` blocks of the user guide's :data:`SEQUENCE` section, in order."""
    text = (DOCS / "user-guide.md").read_text()
    section = text.split(SEQUENCE, 1)[1].split("\n## ", 1)[0]
    return [body for lang, body in FENCE.findall(section) if lang == "sh"]


@pytest.mark.slow
@pytest.mark.parametrize("doc", DOC_FILES)
def test_the_shell_commands_of_the_docs_work(doc, tmp_path):
    available = _commands()
    env = _shell_env(tmp_path)
    work = tmp_path / "work"
    work.mkdir()
    (work / "examples").symlink_to(ROOT / "examples")
    ran, skipped = 0, []
    for index, block in enumerate(blocks(DOCS / doc, "sh")):
        used = re.findall(r"^rcmcal\s+([a-z][\w-]*)", block, re.M)
        missing = sorted(set(used) - available)
        if missing:
            skipped.append((index, missing))  # a command that has not landed yet
            continue
        if _is_vendor_block(block) or block in sequence_blocks():
            continue  # the tests below run them, from the vendor's files
        _run_block(doc, index, block, work, env)
        ran += 1
    assert ran >= 3, (ran, skipped)


@pytest.mark.slow
def test_the_guide_takes_a_vendors_description_to_a_rehearsed_calibration(tmp_path):
    """The user guide's last section, followed literally from the KUKA LBR Med 7's packages
    (tests/data/xacro, as lbr_fri_ros2_stack ships them): mount, new-plugin, pip install into a
    clean environment, protocol, calibrate, and the rig's dry run, which exercises an update
    and marks its outputs as a rehearsal's."""
    import shutil

    pytest.importorskip("pybullet", reason="the pybullet extra is not installed")
    pytest.importorskip("xacro", reason="the xacro extra is not installed")
    env = _shell_env(tmp_path)
    work = tmp_path / "work"
    work.mkdir()
    for package in VENDOR_PACKAGES:
        shutil.copytree(ROOT / "tests" / "data" / "xacro" / package, work / package)
    (block,) = [b for b in blocks(DOCS / "user-guide.md", "sh") if _is_vendor_block(b)]
    stderr = _run_block("user-guide.md", -1, block, work, env)
    assert "rehearsal (pybullet dry run" in stderr and "--assembly-seed 0" in stderr
    assert "left out" in stderr  # the vendor's meshes are not here: a note, not an error
    rehearsal = (work / "med7.rehearsal.urdf").read_text()
    assert "REHEARSAL" in rehearsal.splitlines()[1]
    from rcmcal.robot.model import RobotModel

    nominal = RobotModel.load(work / "med7_needle.urdf")
    rehearsed = RobotModel.from_xml(rehearsal, "rehearsal")
    changed = [n for n, v in nominal.values.items() if abs(rehearsed.values[n] - v) > 1e-6]
    assert changed and all(n.startswith("needle_tip_needle_joint.") for n in changed)
    assert "<h1>REHEARSAL (dry run)" in (work / "med7.rehearsal.html").read_text()
    from rcmcal.plugin.manager import default_registry

    assert "med7-needle" not in default_registry().robots  # installed in the clean env only


@pytest.mark.slow
def test_the_guide_takes_a_6_axis_arm_through_every_command(tmp_path):
    """The user guide's section 8, followed literally from the vendored UR5e, bard pivot and
    OpenCV chessboard files: mount to study, every output checked for what the text says."""
    import json
    import shutil

    pytest.importorskip("pybullet", reason="the pybullet extra is not installed")
    pytest.importorskip("mcap", reason="the ros extra is not installed")
    env = _shell_env(tmp_path)
    work = tmp_path / "work"
    work.mkdir()
    for source in SEQUENCE_DATA:
        path = ROOT / source
        copy = shutil.copytree if path.is_dir() else shutil.copyfile
        copy(path, work / path.name)
    found = sequence_blocks()
    assert len(found) >= 6 and all(re.search(r"^rcmcal ", b, re.M) for b in found)
    stderr = "".join(_run_block("user-guide.md", k, b, work, env) for k, b in enumerate(found))
    used = set(re.findall(r"^rcmcal\s+([a-z][\w-]*)", "".join(found), re.M))
    assert used >= {"mount", "new-plugin", "protocol", "calibrate", "evaluate", "pivot",
                    "record", "update", "study", "camera-calibrate"}  # fmt: skip
    assert "rehearsal (pybullet dry run" in stderr
    for report in ("ur5e.report.html", "ur5e.rehearsal.html", "ur5e.tracked.html"):
        assert (work / report).read_text().count("<svg class='figure'") == 4, report
    assert "What the tracker measured" in (work / "ur5e.tracked.html").read_text()
    assert "REHEARSAL" in (work / "ur5e.rehearsal.urdf").read_text().splitlines()[1]
    assert "<h2>Joint tracking error</h2>" in (work / "ur5e.rehearsal.html").read_text()
    bag = json.loads((work / "bag_xz.json").read_text())
    assert bag["maneuver"] == 1 and bag["log_estimate"]["plane"] == "xz"
    assert abs(bag["rcm_to_tip_mm"] - bag["log_estimate"]["rcm_to_tip_mm"]) < 1e-6
    for plane in ("xz", "xy"):
        poses = json.loads((work / f"{plane}_poses.json").read_text())
        assert poses["frames_used"] > 200 and 0 < poses["rcm_to_tip_std_mm"] < 0.2
    from rcmcal.robot.model import RobotModel

    software = RobotModel.load(work / "ur5e_needle.urdf").values
    names = [f"needle_tip_needle_joint.{a}" for a in "xyz"]
    for output in ("ur5e.calibrated.urdf", "ur5e.tracked.urdf", "ur5e.next.urdf"):
        values = RobotModel.load(work / output).values
        assert any(abs(values[n] - software[n]) > 1e-4 for n in names), output  # updated
    summary = json.loads((work / "ur5e-study" / "summary.json").read_text())
    assert summary["samples"] == 4 and summary["successes"] >= 1
    assert "pixel_size_mm" in (work / "camera_left.yaml").read_text()
    assert "tip_in_marker_mm" in (work / "pointer.yaml").read_text()
