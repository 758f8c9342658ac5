"""Robot descriptions as people ship them: xacro, package paths, the chain to the tip, the
default tip, mimic joints, velocity limits, a file named like a registered robot."""

from __future__ import annotations

import importlib.util
import json
import math
import re
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from rcmcal.errors import ArgumentError, ManeuverError, RobotModelError
from rcmcal.robot.description import DescriptionOptions, find_package, read_description
from rcmcal.robot.model import RobotModel, shipped_urdf
from rcmcal.robot.rcm import check_trajectory
from rcmcal.robot.resolve import resolve_robot
from rcmcal.robot.tip_choice import choose_tip
from rcmcal.robot.urdf_joints import read_structure
from rcmcal.robot.urdf_xml import parse_xml, yourdfpy_check

DATA = Path(__file__).parents[1] / "data"
PACKAGES = DATA / "xacro"
DEMO = PACKAGES / "demo_description" / "urdf" / "demo_arm.urdf.xacro"
#: The xacro tests run where the optional extra is installed (pip install -e '.[test,xacro]').
needs_xacro = pytest.mark.skipif(
    importlib.util.find_spec("xacro") is None, reason="needs pip install 'rcmcal[xacro]'"
)


@pytest.fixture(autouse=True)
def _no_ros_environment(monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)


def link(name: str) -> str:
    return f'<link name="{name}"/>'


def joint(name, parent, child, kind="revolute", xyz="0 0 0.1", axis="0 0 1", extra=""):  # noqa: ANN001, ANN201
    limit = (
        '<limit lower="-2" upper="2" effort="1" velocity="1"/>'
        if kind in ("revolute", "prismatic")
        else ""
    )
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/><axis xyz="{axis}"/>{limit}{extra}</joint>'
    )


def arm(
    prefix: str, parent: str, axes=("0 0 1", "0 1 0", "0 1 0", "0 0 1", "0 1 0", "0 0 1")
) -> str:  # noqa: ANN001
    """A serial arm ``prefix``1..n hanging from ``parent``; its last link is ``prefix``n."""
    parts, previous = [], parent
    for i, axis in enumerate(axes, start=1):
        parts += [link(f"{prefix}{i}"), joint(f"{prefix}j{i}", previous, f"{prefix}{i}", axis=axis)]
        previous = f"{prefix}{i}"
    return "".join(parts)


def robot(*parts: str, name: str = "test") -> str:
    return f'<robot name="{name}">{"".join(parts)}</robot>'


def write(tmp_path: Path, text: str, name: str = "robot.urdf") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


# -- xacro -------------------------------------------------------------------------------------


@needs_xacro
def test_xacro_with_macros_args_includes_and_find(cli):
    result = cli("protocol", DEMO, "--package-path", PACKAGES, "--json")
    assert result.code == 0, result.err
    protocol = json.loads(result.out)
    assert protocol["tip_frame"] == "tcp" and protocol["dof"] == 6
    assert protocol["tip_frame_reason"] == "named like a tool frame ('tcp')"
    joints = {p["joint"] for p in protocol["parameters"]}
    assert not any("finger" in j for j in joints)  # off the chain: not analysed


@needs_xacro
def test_xacro_arguments_reach_the_description():
    options = DescriptionOptions((("prefix", "r_"), ("tool_length", "0.25")), (str(PACKAGES),))
    model = RobotModel.load(DEMO, tip_frame="r_tcp", description=options)
    assert model.values["r_tcp_joint.z"] == pytest.approx(0.25)
    assert model.joint_names[0] == "r_joint_1"


@needs_xacro
def test_packages_are_found_through_ros_package_path(monkeypatch):
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(PACKAGES))
    assert find_package("demo_description", DescriptionOptions()).name == "demo_description"
    assert read_description(DEMO).startswith(b"<?xml")


def test_packages_are_found_through_ament_prefix_path(tmp_path, monkeypatch):
    share = tmp_path / "install" / "share"
    share.mkdir(parents=True)
    (share / "demo_description").symlink_to(PACKAGES / "demo_description")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "install"))
    assert find_package("demo_description", DescriptionOptions()).name == "demo_description"


@needs_xacro
@pytest.mark.parametrize(
    "argv, message",
    [
        ([], "--package-path: ROS package 'demo_description' not found"),
        (["--package-path", PACKAGES, "--xacro-arg", "tool_length"], "--xacro-arg: 'tool_length'"),
    ],
)
def test_xacro_errors_are_one_line(argv, message, cli):
    result = cli("protocol", DEMO, *argv)
    assert result.code == 2 and len(result.err_lines) == 1, result.err
    assert message in result.err


@needs_xacro
def test_an_undefined_xacro_argument_and_a_broken_xacro_are_one_line(tmp_path, cli):
    text = '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r"><link name="${arg}"/>'
    undefined = write(tmp_path, text.replace("${arg}", "$(arg missing)") + "</robot>", "a.xacro")
    broken = write(tmp_path, text, "b.xacro")
    for path, message in ((undefined, "undefined xacro argument 'missing'"), (broken, "xacro")):
        result = cli("trajectory", path, "--plane", "xz", "-o", tmp_path / "out.csv")
        assert result.code == 2 and len(result.err_lines) == 1, result.err
        assert message in result.err
    assert not (tmp_path / "out.csv").exists()


def test_a_missing_xacro_package_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "xacro", None)
    with pytest.raises(RobotModelError, match=r"pip install 'rcmcal\[xacro\]'"):
        read_description(DEMO)


def test_xacro_arg_syntax():
    with pytest.raises(ArgumentError, match="NAME:=VALUE"):
        from rcmcal.robot.description import parse_xacro_arg

        parse_xacro_arg("novalue")


# -- the chain to the tip ----------------------------------------------------------------------


def gripper_arm() -> str:
    """Five arm joints, a tool frame and two finger joints (the second a mimic)."""
    return robot(
        link("base"),
        arm("a", "base", ("0 0 1", "0 1 0", "0 1 0", "0 0 1", "0 1 0")),
        link("tool0"),
        joint("tool_joint", "a5", "tool0", kind="fixed", xyz="0 0 0.05"),
        link("finger_left"),
        joint("finger_joint", "a5", "finger_left", kind="prismatic", axis="0 1 0"),
        link("finger_right"),
        joint(
            "finger_joint_mimic",
            "a5",
            "finger_right",
            kind="prismatic",
            axis="0 -1 0",
            extra='<mimic joint="finger_joint"/>',
        ),
    )


def test_a_five_joint_arm_with_a_gripper_gets_a_protocol(tmp_path, cli):
    path = write(tmp_path, gripper_arm())
    result = cli("protocol", path, "--json")
    assert result.code == 0, result.err
    protocol = json.loads(result.out)
    assert protocol["tip_frame"] == "tool0" and protocol["dof"] == 5


def test_the_end_of_the_longest_chain_avoids_gripper_joints(tmp_path):
    text = gripper_arm().replace('name="tool0"', 'name="wrist_end"')
    text = text.replace('link="tool0"', 'link="wrist_end"')
    structure = read_structure(parse_xml(text, "t").getroot(), "t")
    tip, reason = choose_tip(*structure, "t")
    assert tip == "wrist_end"
    assert "avoiding gripper joints 'finger_joint', 'finger_joint_mimic'" in reason


def test_a_gripper_tip_warns(tmp_path, cli):
    path = write(tmp_path, gripper_arm())
    result = cli("protocol", path, "--tip-frame", "finger_left", "--home", "0,30,60,0,40,10")
    assert "gripper-like joints (finger_joint)" in result.err


def test_two_equally_plausible_tips_are_refused_with_the_list(tmp_path, cli):
    text = robot(
        link("torso"),
        arm("l", "torso"),
        link("l_tool"),
        joint("l_tool_joint", "l6", "l_tool", kind="fixed"),
        arm("r", "torso"),
        link("r_tool"),
        joint("r_tool_joint", "r6", "r_tool", kind="fixed"),
    )
    result = cli("protocol", write(tmp_path, text))
    assert result.code == 2 and len(result.err_lines) == 1
    assert "several frames could be the tip ('l_tool', 'r_tool')" in result.err


def humanoid() -> str:
    """A waist, two 7-joint arms, two 6-joint legs and a 2-joint head: 29 joints."""
    seven = ("0 0 1", "0 1 0", "0 0 1", "0 1 0", "0 0 1", "0 1 0", "0 0 1")
    parts = [link("pelvis"), link("torso"), joint("waist", "pelvis", "torso")]
    parts += [arm("larm", "torso", seven), arm("rarm", "torso", seven)]
    parts += [
        arm("lleg", "pelvis"),
        arm("rleg", "pelvis"),
        arm("head", "torso", ("0 0 1", "0 1 0")),
    ]
    parts += [link("r_tool"), joint("r_tool_joint", "rarm7", "r_tool", kind="fixed")]
    return robot(*parts, name="humanoid")


def test_a_humanoid_arm_is_its_chain_only(tmp_path, cli):
    path = write(tmp_path, humanoid())
    assert RobotModel.load(path).dof == 29
    result = cli("protocol", path, "--json")
    assert result.code == 0, result.err
    protocol = json.loads(result.out)
    assert protocol["tip_frame"] == "r_tool" and protocol["dof"] == 8  # waist + 7 arm joints
    joints = {p["joint"] for p in protocol["parameters"]}
    assert joints == {"waist", "r_tool_joint"} | {f"rarmj{i}" for i in range(1, 8)}


def test_home_by_joint_names_on_the_chain(tmp_path, cli):
    path = write(tmp_path, humanoid())
    result = cli("protocol", path, "--home", "rarmj2=30,rarmj4=60,rarmj6=30", "--json")
    assert result.code == 0, result.err
    home = {h["joint"]: h["value"] for h in json.loads(result.out)["home"]}
    assert home["rarmj4"] == pytest.approx(60) and home["waist"] == 0
    off_chain = cli("protocol", path, "--home", "larmj2=30")
    assert off_chain.code == 2 and "--home: unknown joint 'larmj2'" in off_chain.err


def test_the_software_urdf_keeps_joints_off_the_chain(tmp_path):
    path = write(tmp_path, humanoid())
    model = RobotModel.load(path, tip_frame="r_tool")
    written = model.with_deltas({"r_tool_joint.z": 0.001}).to_xml()
    reread = RobotModel.from_xml(written)
    assert reread.dof == 29 and reread.checksum == model.checksum
    assert reread.values["r_tool_joint.z"] == pytest.approx(0.101)


# -- mimic joints ------------------------------------------------------------------------------


def parallelogram(mimic: bool) -> str:
    """An arm whose forearm keeps its pitch: joint b turns by -q(a) + 0.1, as a parallelogram's
    coupling link makes it. Written with a mimic joint, or with b as a joint of its own."""
    extra = '<mimic joint="a" multiplier="-1" offset="0.1"/>' if mimic else ""
    names = ("base", "turret", "upper", "fore", "w1", "w2", "w3", "tip")
    return robot(
        *(link(n) for n in names),
        joint("yaw", "base", "turret", axis="0 0 1", xyz="0 0 0.1"),
        joint("a", "turret", "upper", axis="0 1 0", xyz="0 0 0.2"),
        joint("b", "upper", "fore", axis="0 1 0", xyz="0 0 0.3", extra=extra),
        joint("c", "fore", "w1", axis="1 0 0", xyz="0.25 0 0"),
        joint("d", "w1", "w2", axis="0 1 0", xyz="0.1 0 0"),
        joint("e", "w2", "w3", axis="1 0 0", xyz="0.05 0 0"),
        joint("f", "w3", "tip", axis="0 1 0", xyz="0.04 0 0"),
    )


def test_a_mimic_parallelogram_matches_the_same_mechanism_without_mimic():
    mimic = RobotModel.from_xml(parallelogram(True), tip_frame="tip")
    plain = RobotModel.from_xml(parallelogram(False), tip_frame="tip")
    assert mimic.joint_names == ("yaw", "a", "c", "d", "e", "f") and mimic.dof == 6
    assert mimic.mimic_joints == ("b",)
    fid_m, fid_p = mimic.frame_id("tip"), plain.frame_id("tip")
    rng = np.random.default_rng(3)
    for _ in range(100):
        q = rng.uniform(-1, 1, 6)
        q_plain = np.insert(q, 2, -q[1] + 0.1)
        m, p = mimic.frame_pose(q, fid_m), plain.frame_pose(q_plain, fid_p)
        assert np.max(np.abs(m.homogeneous - p.homogeneous)) < 1e-12
        # the Jacobian in the robot's coordinates: the mimic column folded into its leader's
        jac_p = plain.frame_jacobian(q_plain, fid_p)
        expected = np.delete(jac_p, 2, axis=1)
        expected[:, 1] -= jac_p[:, 2]
        np.testing.assert_allclose(mimic.frame_jacobian(q, fid_m), expected, atol=1e-12)


def test_a_mimic_parallelogram_matches_its_closed_form():
    """Independent FK: the elbow of a parallelogram keeps the forearm at a fixed pitch."""
    model = RobotModel.from_xml(parallelogram(True), tip_frame="w1")
    fid = model.frame_id("w1")
    rng = np.random.default_rng(4)
    for _ in range(100):
        q = rng.uniform(-1, 1, model.dof)
        yaw, a = q[0], q[1]
        pitch = 0.1  # a + b, whatever a is
        planar = np.array([0.3 * math.sin(a), 0, 0.3 + 0.3 * math.cos(a)])
        planar += 0.25 * np.array([math.cos(pitch), 0, -math.sin(pitch)])
        turn = np.array(
            [[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]]
        )
        np.testing.assert_allclose(model.frame_pose(q, fid).translation, turn @ planar, atol=1e-9)


def test_mimic_limits_are_checked_at_the_leaders_value():
    model = RobotModel.from_xml(parallelogram(True), tip_frame="tip")
    assert model.limit_violations(np.zeros(6)) == []
    problems = model.limit_violations(np.array([0, -1.95, 0, 0, 0, 0]))  # b = 2.05 > 2
    assert problems and "joint 'b'" in problems[0]


def test_a_mimic_robot_runs_a_maneuver_through_the_cli(tmp_path, cli):
    path = write(tmp_path, parallelogram(True))
    result = cli("trajectory", path, "--plane", "xz", "--tip-frame", "tip")
    assert result.code == 0, result.err
    assert result.out.splitlines()[0] == "time_s,angle_deg,yaw_rad,a_rad,c_rad,d_rad,e_rad,f_rad"


# -- velocity limits, names and paths ----------------------------------------------------------


def test_vs060_has_densos_velocity_limits(vs060):
    limits = np.degrees(vs060.model.velocity_limits)
    np.testing.assert_allclose(limits, [225, 150, 163.8, 225, 173.1, 360])


def test_a_maneuver_too_fast_for_a_joint_is_stretched_and_says_so(tmp_path, cli, eye5dof):
    slow = re.sub(
        r'velocity="([^"]+)"',
        lambda m: f'velocity="{float(m.group(1)) * 1e-3}"',
        Path(shipped_urdf("eye5dof.urdf")).read_text(),
    )
    path = write(tmp_path, slow)
    result = cli("trajectory", path, "--plane", "xz", "--home", "0,0,0,0,0")
    assert result.code == 0, result.err
    assert "times slower than planned" in result.err
    times = [float(row.split(",")[0]) for row in result.out.splitlines()[1:]]
    assert times[-1] > 8.0  # planned: two 4 s cycles
    model = RobotModel.load(path)
    maneuver = resolve_robot(path, {}, home="0,0,0,0,0").controller().maneuver("xz", (0, 1, 0))
    check_trajectory(model, maneuver.joint_names, maneuver.q, maneuver.times_s)
    with pytest.raises(ManeuverError, match="above its velocity limit"):
        check_trajectory(model, maneuver.joint_names, maneuver.q, maneuver.times_s / 2)


def test_a_file_named_like_a_registered_robot_is_the_file_with_a_warning(
    tmp_path, cli, monkeypatch
):
    (tmp_path / "eye5dof").write_text(gripper_arm())
    monkeypatch.chdir(tmp_path)
    result = cli("protocol", "eye5dof", "--json")
    assert result.code == 0, result.err
    assert "both a file here and a registered robot" in result.err
    assert json.loads(result.out)["robot"] == "test"


@pytest.mark.slow
def test_yourdfpy_agrees_with_the_shipped_and_generated_descriptions(tmp_path):
    for text in (gripper_arm(), humanoid(), parallelogram(True)):
        yourdfpy_check(text.encode(), "generated")
    for name in ("eye5dof.urdf", "vs060.urdf"):
        yourdfpy_check(Path(shipped_urdf(name)).read_bytes(), name)


def test_the_kinematic_model_is_pinocchio_s_of_the_chain(vs060):
    model = vs060.model
    assert model.model.nq == model.dof == 6
    assert isinstance(model.model, pin.Model)


# -- the default home --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "urdf",
    [
        "robots/urdf/vs060.urdf",
        "examples/rcmcal-example-arm/src/rcmcal_example_arm/urdf/example_arm.urdf",
    ],
)
def test_the_default_home_is_sensible(urdf):
    from rcmcal.robot.home import home_rejection

    setup = resolve_robot(urdf, {})
    assert home_rejection(setup.model, setup.needle, setup.home) is None
    assert [p.name for p in setup.plane_specs][0] == "xz"  # axis-aligned: named planes


def test_home_rules_reject_a_wrist_below_the_mounting_plane_and_a_needle_into_the_column(vs060):
    from rcmcal.robot.home import home_rejection

    model, needle = vs060.model, vs060.needle
    down = model.configuration({"joint_2": math.radians(110), "joint_3": math.radians(90)})
    assert home_rejection(model, needle, down) == "below the mounting plane"
    state = needle.state(vs060.home)
    assert state.tip[2] > 0 and home_rejection(model, needle, vs060.home) is None


def test_the_software_urdf_of_a_humanoid_arm_is_read_on_its_chain(tmp_path, cli):
    path = write(tmp_path, humanoid())
    current = write(
        tmp_path,
        humanoid().replace('xyz="0 0 0.1"/><axis', 'xyz="0 0 0.1"/><axis', 1),
        "current.urdf",
    )
    # its automatic home is not axis-aligned: the aligned one's xz pivot turns rarmj4 2.3x
    # the pivot (rcmcal.robot.home), so its planes are plane1 and plane2
    with pytest.warns(UserWarning, match="no needle-like link"):
        plane = resolve_robot(path, {}).plane_specs[0].name
    result = cli("trajectory", path, "--urdf", current, "--plane", plane, "-o", tmp_path / "t.csv")
    assert result.code == 0, result.err


@pytest.mark.slow
@needs_xacro
def test_a_franka_arm_from_its_xacro_gets_its_tcp_7_dof_and_an_identifiable_instrument(cli):
    fr3 = PACKAGES / "franka_description" / "robots" / "fr3" / "fr3.urdf.xacro"
    result = cli("protocol", fr3, "--package-path", PACKAGES, "--json")
    assert result.code == 0, result.err
    protocol = json.loads(result.out)
    assert protocol["tip_frame"] == "fr3_hand_tcp" and protocol["dof"] == 7
    instrument = {p["name"] for p in protocol["parameters"] if p["instrument"]}
    assert instrument == {f"fr3_hand_tcp_joint.{c}" for c in "xyz"}
    assert set(protocol["identifiability"]["identifiable"]) == instrument
    assert not any("finger" in p["joint"] for p in protocol["parameters"])


def test_chain_dof_from_the_xml_alone(tmp_path):
    from rcmcal.robot.description import chain_dof

    path = write(tmp_path, humanoid())
    assert chain_dof(path, "r_tool") == 8 and chain_dof(path, None) == 29
    assert chain_dof(write(tmp_path, parallelogram(True), "p.urdf"), "tip") == 6
    assert chain_dof(write(tmp_path, gripper_arm(), "g.urdf"), "finger_right") == 6


def test_a_link_and_a_joint_of_the_same_name_mean_the_link(tmp_path, cli):
    """so100-like: the gripper's base link and the jaw joint are both named "gripper"."""
    text = robot(
        link("base"),
        arm("a", "base", ("0 0 1", "0 1 0", "0 1 0", "0 1 0")),
        link("gripper"),
        joint("wrist_roll", "a4", "gripper", axis="0 0 1"),
        link("jaw"),
        joint("gripper", "gripper", "jaw", axis="1 0 0"),
    )
    result = cli("protocol", write(tmp_path, text), "--needle-axis", "x", "--json")
    assert result.code == 0, result.err
    protocol = json.loads(result.out)
    assert protocol["tip_frame"] == "gripper" and protocol["dof"] == 5
