"""docs/ros.md stays true: its rig file loads and names the ros drivers with valid options,
and every fault message it explains is one the drivers raise."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[2] / "docs" / "ros.md"
SOURCES = ("robot.py", "camera.py", "bridge.py", "images.py")


def test_the_rig_file_of_the_docs_names_the_ros_drivers(tmp_path):
    from rcmcal.drivers.options import parse_options
    from rcmcal.drivers.rig import load_rig
    from rcmcal.plugin.manager import default_registry

    (block,) = re.findall(r"```yaml\n(.*?)```", DOC.read_text(), re.S)
    for name in ("camera_xz.yaml", "camera_xy.yaml", "joint_limits.yaml"):
        (tmp_path / name).write_text("")
    rig_file = tmp_path / "rig.yaml"
    rig_file.write_text(block)
    try:
        rig = load_rig(rig_file)
    except Exception as exc:  # noqa: BLE001 - the empty files are not checked here
        if "joint_limits" not in str(exc):
            raise
        rig_file.write_text(block.replace("  joint_limits: joint_limits.yaml", "  #"))
        rig = load_rig(rig_file)
    registry = default_registry()
    robot = registry.robot_driver(rig.robot.driver)
    assert robot.name == "ros"
    options = parse_options(robot.options, rig.robot.options, robot.name)
    assert options["joint_map"].startswith("x=joint_x")
    for camera in rig.cameras.values():
        spec = registry.camera_driver(camera.driver)
        assert parse_options(spec.options, camera.options, spec.name)["url"].startswith("ws://")


@pytest.mark.parametrize(
    "phrase",
    re.findall(
        r"^\| `([^`]*)` \|",
        DOC.read_text().split("### What each fault message means")[1].split("## Bags in")[0],
        re.M,
    ),
)
def test_every_fault_the_docs_explain_is_raised(phrase):
    source = "".join(
        (Path(__file__).resolve().parents[2] / "rcmcal" / "ros" / name).read_text()
        for name in SOURCES
    )
    source += (Path(__file__).resolve().parents[2] / "rcmcal" / "robot" / "rcm.py").read_text()
    words = [w for w in re.split(r"[^a-z_/]+", phrase.split("(")[0].lower()) if len(w) > 3]
    text = source.lower()
    assert words and all(w in text for w in words), phrase
