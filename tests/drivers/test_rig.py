"""The rig file: validated on load, errors name the key."""

from __future__ import annotations

import pytest

from rcmcal.drivers.rig import RigError, load_rig

GOOD = """
robot: {driver: pybullet, options: {seed: 3}}
cameras:
  xz: {driver: basler, options: {serial: "40012345", pfs: xz.pfs}, camera_file: xz.yaml}
  xy: {driver: opencv, options: {source: 0}}
tolerance: {position_mm: 0.2, deviation_deg: 0.5}
method: rules
max_iterations: 4
"""


def test_a_rig_file_loads(tmp_path):
    (tmp_path / "xz.pfs").write_text("x")
    (tmp_path / "xz.yaml").write_text("x")
    (tmp_path / "rig.yaml").write_text(GOOD)
    rig = load_rig(tmp_path / "rig.yaml")
    assert rig.robot.driver == "pybullet" and rig.robot.options == {"seed": 3}
    assert set(rig.cameras) == {"xz", "xy"}
    assert rig.cameras["xz"].options["pfs"] == str(tmp_path / "xz.pfs")  # beside the rig
    assert rig.cameras["xz"].camera_file == str(tmp_path / "xz.yaml")
    assert rig.cameras["xy"].camera_file is None and rig.cameras["xy"].options == {"source": 0}
    assert (rig.tolerance_mm, rig.tolerance_deg, rig.method, rig.max_iterations) == (
        0.2,
        0.5,
        "rules",
        4,
    )
    assert rig.segmenter is None


@pytest.mark.parametrize(
    "text, message",
    [
        ("robots: {driver: sim}", "unknown key robots .*did you mean robot"),
        ("robot: {options: {}}", "robot.driver is missing"),
        ("robot: {driver: 3}", "robot.driver must be text"),
        ("robot: [sim]", "robot must be a mapping"),
        ("cameras: {xz: {driver: basler, option: {}}}", "unknown key cameras.xz.option"),
        (
            "cameras: {xz: {driver: basler, camera_file: nope.yaml}}",
            "cameras.xz.camera_file: .*not found",
        ),
        (
            "cameras: {xz: {driver: basler, options: {serial: [1, 2]}}}",
            "cameras.xz.options.serial: expected a single value",
        ),
        ("tolerance: {position_mm: .nan}", "tolerance.position_mm must be a finite number > 0"),
        ("tolerance: {position_mm: true}", "tolerance.position_mm must be a number"),
        ("tolerance: {position: 1}", "unknown key tolerance.position"),
        ("max_iterations: 2.5", "max_iterations must be an integer"),
        ("- a\n- b", "the rig must be a mapping"),
        ("robot: {driver: [", "not valid YAML"),
    ],
)
def test_bad_rig_files_name_the_key(tmp_path, text, message):
    path = tmp_path / "rig.yaml"
    path.write_text(text)
    with pytest.raises(RigError, match=message) as info:
        load_rig(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_missing_rig_file(tmp_path):
    with pytest.raises(RigError, match="cannot read rig file"):
        load_rig(tmp_path / "none.yaml")
