"""The arm's accuracy class in a robot spec (issue 32): its default, its bounds, its round
trip, the shipped robots' values, and the protocol's warning when the class is large."""

from __future__ import annotations

import dataclasses
import json

import pytest
import yaml

from rcmcal.analysis.analyzer import Tolerance, analyse
from rcmcal.analysis.arm_accuracy import ARM_SHARE_OF_TOLERANCE, arm_accuracy_warnings, arm_effects
from rcmcal.robot.spec import (
    DEFAULT_JOINT_OFFSET_DEG,
    DEFAULT_LINK_LENGTH_MM,
    ArmAccuracy,
    RobotSpecError,
    dump_robot_spec,
    load_robot_spec,
)
from tests.robot.test_robotspec import VALID, changed, folder, write  # noqa: F401

LOOSE = ArmAccuracy(joint_offset_deg=1.0, link_length_mm=0.1)


def test_without_arm_accuracy_the_vendor_default_applies(folder):  # noqa: F811
    spec = load_robot_spec(write(folder, VALID))
    assert spec.arm_accuracy == ArmAccuracy(DEFAULT_JOINT_OFFSET_DEG, DEFAULT_LINK_LENGTH_MM)
    assert (DEFAULT_JOINT_OFFSET_DEG, DEFAULT_LINK_LENGTH_MM) == (0.05, 0.1)


def test_a_declared_class_is_read_and_written_back(folder):  # noqa: F811
    given = {"joint_offset_deg": 0.2, "link_length_mm": 0.5}
    spec = load_robot_spec(write(folder, changed(arm_accuracy=given)))
    assert spec.arm_accuracy == ArmAccuracy(0.2, 0.5)
    partial = load_robot_spec(write(folder, changed(arm_accuracy={"link_length_mm": 0})))
    assert partial.arm_accuracy == ArmAccuracy(DEFAULT_JOINT_OFFSET_DEG, 0.0)
    out = folder / "copy.yaml"
    assert yaml.safe_load(dump_robot_spec(spec, out))["arm_accuracy"] == given
    assert load_robot_spec(out).arm_accuracy == spec.arm_accuracy


@pytest.mark.parametrize(
    "value, message",
    [
        ({"joint_offset_deg": 45}, "'arm_accuracy.joint_offset_deg' must be a finite number within [0, 10] deg"),
        ({"link_length_mm": -1}, "'arm_accuracy.link_length_mm' must be a finite number within [0, 50] mm"),
        ({"link_length_mm": "0.1"}, "'arm_accuracy.link_length_mm' must be a number, got str"),
        ({"joint_offset": 0.1}, "unknown key 'arm_accuracy.joint_offset' (did you mean 'arm_accuracy.joint_offset_deg'?)"),
        ([0.05, 0.1], "'arm_accuracy' must be a mapping"),
    ],
)  # fmt: skip
def test_a_class_out_of_bounds_is_refused_naming_the_key(folder, value, message):  # noqa: F811
    with pytest.raises(RobotSpecError) as info:
        load_robot_spec(write(folder, changed(arm_accuracy=value)))
    assert message in str(info.value) and "\n" not in str(info.value)


def test_a_bad_class_on_the_command_line_is_one_line_and_exit_2(folder, cli):  # noqa: F811
    path = write(folder, changed(arm_accuracy={"joint_offset_deg": 1e9}))
    done = cli("protocol", path, "--json")
    assert done.code == 2 and len(done.err_lines) == 1 and "Traceback" not in done.err
    assert "arm_accuracy.joint_offset_deg" in done.err


def test_the_shipped_robots_state_their_class(eye5dof, vs060):
    assert eye5dof.spec.arm_accuracy == ArmAccuracy(0.05, 0.1)
    assert vs060.spec.arm_accuracy == ArmAccuracy(0.05, 0.1)


def test_the_class_covers_the_arms_movable_joints_only(vs060):
    effects = {e.name: e for e in arm_effects(analyse(vs060), Tolerance(), LOOSE)}
    assert "joint_5.offset" in effects and "joint_3.z" in effects  # d2, the upper arm
    assert "joint_6.z" not in effects  # d4: an instrument parameter, calibrated
    assert not any(n.startswith(("holder_", "needle")) for n in effects)  # the tool's fixed joints
    assert not any(n.endswith((".roll", ".pitch", ".yaw")) for n in effects)  # not in the class
    assert effects["joint_5.offset"].unit == "deg" and effects["joint_3.z"].unit == "mm"


def test_vs060_with_1_deg_offsets_warns_naming_the_joint(vs060):
    analysis = analyse(vs060)
    assert arm_accuracy_warnings(analysis, Tolerance(), vs060.spec.arm_accuracy) == []
    (warning,) = arm_accuracy_warnings(analysis, Tolerance(), LOOSE)
    effects = {e.name: e for e in arm_effects(analysis, Tolerance(), LOOSE)}
    # 1 deg on joint 5, linearised: 1.23 mm and 4.35 deg in plane xz (the 1 deg ablation
    # itself: 1.23 mm and 4.68 deg)
    joint_5 = effects["joint_5.offset"]
    assert joint_5.position_mm == pytest.approx(1.23, abs=0.02)
    assert joint_5.deviation_deg == pytest.approx(4.35, abs=0.05)
    assert joint_5.share == pytest.approx(joint_5.deviation_deg / 1.0)  # 1 deg tolerance
    assert warning.startswith(
        "arm accuracy class (1 deg joint offsets, 0.1 mm link lengths): within it joint_4.offset"
    )
    assert "joint_5.offset (1 deg) moves the RCM 1.22 mm and tilts it 4.35 deg, 435 %" in warning
    assert f"over {100 * ARM_SHARE_OF_TOLERANCE:.0f} %" in warning and "\n" not in warning


def test_the_protocol_of_a_spec_with_a_large_class_warns(vs060, cli, tmp_path):
    loose = dataclasses.replace(vs060.spec, name="vs060-loose", arm_accuracy=LOOSE)
    dump_robot_spec(loose, tmp_path / "loose.yaml")
    done = cli("protocol", tmp_path / "loose.yaml", "--json")
    assert done.code == 0, done.err
    warnings = json.loads(done.out)["warnings"]
    assert any(
        w.startswith("arm accuracy class (1 deg") and "joint_5.offset" in w for w in warnings
    )
    text = cli("protocol", tmp_path / "loose.yaml")
    assert "warning: arm accuracy class (1 deg joint offsets" in text.out
