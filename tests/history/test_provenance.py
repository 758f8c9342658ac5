"""Provenance: the document, and the calibrated URDF's header comment."""

from __future__ import annotations

import hashlib
import json

from rcmcal.history.provenance import (
    checksums,
    command_line,
    from_urdf,
    headline,
    mark_urdf,
    provenance,
)
from rcmcal.robot.model import RobotModel, header_comments

URDF = """<?xml version='1.0' encoding='utf-8'?>
<!-- the vendor's own comment -->
<robot name="r"><link name="a"/><link name="b"/>
<joint name="j" type="revolute"><parent link="a"/><child link="b"/>
<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>
"""


def test_checksums_are_the_sha256_of_the_files(tmp_path):
    path = tmp_path / "robot.urdf"
    path.write_text(URDF)
    sums = checksums(path, None, {"xz": path, "xy": tmp_path / "absent.yaml"})
    assert sums["description"]["sha256"] == hashlib.sha256(URDF.encode()).hexdigest()
    assert sums["protocol"] is None and sums["cameras"]["xy"] is None
    assert sums["cameras"]["xz"] == sums["description"]


def test_the_command_line_is_quoted_and_masked():
    argv = ["calibrate", "my robot.urdf", "--history", "postgresql://u:topsecret@h/db"]
    line = command_line(argv)
    assert line.startswith("rcmcal calibrate 'my robot.urdf' --history")
    assert "topsecret" not in line


def test_the_urdf_comment_holds_the_provenance_and_no_double_dash(tmp_path):
    path = tmp_path / "robot.urdf"
    path.write_text(URDF)
    prov = provenance(
        ["calibrate", "r", "--assembly-seed", "3", "---odd"],
        "simulation",
        checksums(path),
        seeds={"assembly_seed": 3},
    )
    marked = mark_urdf(URDF, prov)
    comments = header_comments(marked)
    assert len(comments) == 2 and "the vendor's own comment" in comments[1]
    assert "--" not in comments[0] and not comments[0].endswith("-")
    assert "SIMULATION" in comments[0] and "not a calibration of a real one" in comments[0]
    assert from_urdf(marked) == json.loads(json.dumps(prov))
    assert RobotModel.from_xml(marked, "<marked>").values == RobotModel.from_xml(URDF, "x").values


def test_a_second_calibration_replaces_the_first_comment():
    first = mark_urdf(URDF, provenance(["calibrate", "r"], "hardware", utc="2026-01-01T00:00:00Z"))
    second = mark_urdf(
        first, provenance(["calibrate", "r"], "hardware", utc="2026-02-01T00:00:00Z")
    )
    assert second.count("rcmcal provenance") == 1
    assert from_urdf(second)["utc"] == "2026-02-01T00:00:00Z"
    assert "the vendor's own comment" in second


def test_the_headline_says_the_mode():
    base = provenance(["verify", "r"], "hardware")
    assert "HARDWARE" in headline(base) and "not a calibration" not in headline(base)
    assert "dry run" in headline(provenance(["verify", "r"], "rehearsal"))


def test_a_camera_driver_that_knows_its_serial_is_named_by_it():
    """The contracts' optional ``serial`` of a camera driver reaches the provenance; a driver
    without one gets None; the robot's serial is the flag's."""
    from types import SimpleNamespace

    from rcmcal.cli.commands.run_provenance import rig_devices

    class Plain:  # a camera driver's required members, as far as completing it needs
        def stop(self) -> None: ...

    class Basler(Plain):
        serial = "40012345"

    source = SimpleNamespace(
        robot_driver=Plain(),
        robot_label="ros (url ws://arm:9090)",
        plane_cameras={
            "xz": SimpleNamespace(driver=Basler(), label="basler (serial 40012345)"),
            "xy": SimpleNamespace(driver=Plain(), label="opencv"),
        },
    )
    devices = {d["role"]: d for d in rig_devices(source, robot_serial="ARM-7")}
    assert devices["robot"]["serial"] == "ARM-7" and devices["robot"]["driver"] == "Plain"
    assert devices["camera:xz"]["serial"] == "40012345"
    assert devices["camera:xy"]["serial"] is None and devices["camera:xy"]["label"] == "opencv"
