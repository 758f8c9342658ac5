"""rcmcal.testing: a registry without entry points and the robot contract check."""

from __future__ import annotations

import math
import types
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rcmcal.errors import PluginError
from rcmcal.plugin import (
    DriverOption,
    DriverOptionError,
    PlaneSpec,
    RcmcalError,
    RobotDriverSpec,
    RobotSpec,
    SegmenterSpec,
    hookimpl,
)
from rcmcal.plugin.manager import default_registry
from rcmcal.testing import (
    ContractError,
    RobotContractError,
    check_plugin,
    check_robot_spec,
    driver_options,
    registry_with,
    robot_setup,
    sim_rig,
)

ROOT = Path(__file__).resolve().parents[1]
ARM_URDF = str(ROOT / "examples/rcmcal-example-arm/src/rcmcal_example_arm/urdf/example_arm.urdf")
ARM_HOME = {
    "shoulder": math.radians(30),
    "elbow": math.radians(90),
    "wrist_pitch": math.radians(60),
}
ARM = RobotSpec(
    name="kit-arm",
    description="the example arm",
    urdf=ARM_URDF,
    tip_frame="needle_tip",
    home=ARM_HOME,
    aliases={"t1": "holder.z"},
    instrument_parameters=("t1", "holder.y"),
    planes=(PlaneSpec("xz", (0.0, 1.0, 0.0)), PlaneSpec("yz", (1.0, 0.0, 0.0))),
)

THREE_DOF = """<robot name="short">
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="b"/><child link="c"/><axis xyz="0 1 0"/>
    <origin xyz="0 0 0.3"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="c"/><child link="d"/><axis xyz="0 1 0"/>
    <origin xyz="0 0 0.3"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""


def plugin_of(*specs: RobotSpec) -> types.SimpleNamespace:
    @hookimpl
    def rcmcal_robots():
        return list(specs)

    return types.SimpleNamespace(__name__="kit_plugin", rcmcal_robots=rcmcal_robots)


def test_registry_with_holds_only_the_given_plugin():
    registry = registry_with(plugin_of(ARM))
    assert list(registry.robots) == ["kit-arm"]  # no entry points: no eye5dof, no vs060
    assert [(i.name, i.distribution) for i in registry.plugins] == [("kit_plugin", "local")]
    assert registry.origin[("robot", "kit-arm")] == "kit_plugin"


def test_registry_with_rejects_duplicates_and_wrong_types():
    with pytest.raises(PluginError, match="registered twice"):
        registry_with(plugin_of(ARM), types.SimpleNamespace(**vars(plugin_of(ARM))))

    @hookimpl
    def rcmcal_robots():
        return [{"name": "not a spec"}]

    with pytest.raises(PluginError, match="must return RobotSpec objects, got dict"):
        registry_with(types.SimpleNamespace(__name__="bad", rcmcal_robots=rcmcal_robots))


@pytest.mark.parametrize("name", ["eye5dof", "vs060"])
def test_the_builtin_robots_meet_the_contract(name):
    report = check_robot_spec(default_registry().robot(name))
    assert report.ok and not report.warnings, report.summary()
    assert any("reachable in plane" in line for line in report.passed)


def test_a_good_spec_passes_every_check():
    report = check_robot_spec(ARM)
    assert report.ok
    planes = [line for line in report.passed if "reachable in plane" in line]
    assert planes == [
        "maneuver of +-6 deg reachable in plane xz",
        "maneuver of +-6 deg reachable in plane yz",
    ]


def expect_problem(spec: RobotSpec, message: str, **options) -> None:  # noqa: ANN003
    report = check_robot_spec(spec, raise_on_failure=False, **options)
    assert not report.ok
    assert any(message in p for p in report.problems), report.summary()
    with pytest.raises(RobotContractError, match=message.replace("(", r"\(").replace(")", r"\)")):
        check_robot_spec(spec, **options)


def test_a_urdf_that_does_not_load(tmp_path):
    expect_problem(replace(ARM, urdf=str(tmp_path / "none.urdf")), "URDF does not load")


def test_too_few_joints(tmp_path):
    path = tmp_path / "short.urdf"
    path.write_text(THREE_DOF)
    expect_problem(replace(ARM, urdf=str(path), home={}), "3 movable joint(s)")


def test_a_missing_tip_frame():
    expect_problem(replace(ARM, tip_frame="tip"), "tip frame 'tip' does not exist")


def test_a_home_pose_outside_the_limits_or_naming_unknown_joints():
    expect_problem(replace(ARM, home={**ARM_HOME, "elbow": 3.0}), "joint 'elbow' at 171.89 deg")
    expect_problem(replace(ARM, home={"knee": 0.1}), "unknown joint 'knee'")


def test_aliases_and_instrument_parameters_must_exist():
    expect_problem(replace(ARM, aliases={"t1": "holder.w"}), "alias 't1' -> 'holder.w'")
    expect_problem(replace(ARM, instrument_parameters=("t9",)), "instrument parameter 't9'")


def test_planes_must_contain_the_needle():
    tilted = (PlaneSpec("xy", (0.0, 0.0, 1.0)), PlaneSpec("yz", (1.0, 0.0, 0.0)))
    expect_problem(replace(ARM, planes=tilted), "maneuver in plane xy")


def test_an_unreachable_maneuver_names_the_plane_and_the_joint():
    # the elbow starts 2 degrees inside its upper limit: a 6 degree pivot leaves it
    near_limit = {**ARM_HOME, "elbow": math.radians(157.97)}
    expect_problem(
        replace(ARM, home=near_limit, planes=()), "leaves the joint limits", amplitude_deg=10
    )


def test_no_instrument_parameters_is_a_warning_not_a_problem():
    report = check_robot_spec(replace(ARM, instrument_parameters=()))
    assert report.ok and any("nothing to adjust" in w for w in report.warnings)


def test_the_contract_error_is_an_assertion_and_a_user_error():
    with pytest.raises(AssertionError):
        check_robot_spec(replace(ARM, tip_frame="tip"))
    assert issubclass(RobotContractError, RcmcalError)


def test_check_plugin_checks_every_robot_and_needs_something():
    other = replace(ARM, name="kit-arm-2", tip_frame="nowhere")
    reports = check_plugin(plugin_of(ARM, other), raise_on_failure=False)
    assert reports["kit-arm"].ok and not reports["kit-arm-2"].ok
    with pytest.raises(RobotContractError, match="robot kit-arm-2: contract broken"):
        check_plugin(plugin_of(ARM, other))
    with pytest.raises(ContractError, match="registers nothing"):
        check_plugin(types.SimpleNamespace(__name__="empty"))


def test_registry_with_collects_segmenters_and_drivers():
    from rcmcal.plugin import RobotDriverSpec

    @hookimpl
    def rcmcal_segmenters():
        return [
            SegmenterSpec("kit-seg", "a segmenter", factory=object),
            SegmenterSpec("kit-net", "needs a module", factory=object, requires=("no_such_mod",)),
        ]

    @hookimpl
    def rcmcal_robot_drivers():
        return [RobotDriverSpec("kit-driver", "a driver", factory=dict)]

    plugin = types.SimpleNamespace(
        __name__="kit_vision",
        rcmcal_segmenters=rcmcal_segmenters,
        rcmcal_robot_drivers=rcmcal_robot_drivers,
    )
    registry = registry_with(plugin)
    assert registry.segmenter("kit-seg").available
    assert not registry.segmenter("kit-net").available
    assert registry.robot_driver("kit-driver").factory(setup=None) == {"setup": None}
    assert registry.plugins[0].hooks == ("rcmcal_segmenters", "rcmcal_robot_drivers")
    assert not registry.robots


# -- robot drivers ------------------------------------------------------------------------


class _PerfectArm:
    """A robot driver reaching exactly what it is told; ``physical`` for the sim cameras."""

    def __init__(self, setup, offset: float = 0.0) -> None:  # noqa: ANN001 - RobotSetup
        self.physical, self.offset = setup.model, offset
        self.reached = None

    def execute(self, joint_names, times_s, q):  # noqa: ANN001, ANN201
        self.reached = np.asarray(q, dtype=float) + self.offset
        return self.reached


class _ArmPlugin:
    @staticmethod
    @hookimpl
    def rcmcal_robot_drivers() -> list[RobotDriverSpec]:
        option = DriverOption("offset", "float", 0.0, help="added to every state", maximum=0.1)
        return [RobotDriverSpec("kit-perfect", "reaches what it is told", _PerfectArm, (option,))]


def test_robot_setup_is_the_setup_of_an_installed_or_given_robot():
    setup = robot_setup("eye5dof")
    assert setup.model.joint_names == ("x", "y", "z", "theta2", "theta4")
    assert robot_setup("kit-arm", plugin_of(ARM)).model.dof == 6
    with pytest.raises(RcmcalError, match="unknown robot 'eye5dof'"):
        robot_setup("eye5dof", plugin_of(ARM))  # only the given plugins


def test_driver_options_are_typed_and_checked_as_rcmcal_does():
    spec = registry_with(_ArmPlugin()).robot_driver("kit-perfect")
    assert driver_options(spec, {}) == {"offset": 0.0}
    assert driver_options(spec, {"offset": "0.01"}) == {"offset": 0.01}
    with pytest.raises(DriverOptionError, match="'offset': '1' is above 0.1"):
        driver_options(spec, {"offset": "1"})
    with pytest.raises(DriverOptionError, match="did you mean 'offset'"):
        driver_options(spec, {"ofset": "0"})


def test_sim_rig_measures_a_plane_through_the_driver(eye5dof):
    controller = eye5dof.controller()
    plane = eye5dof.planes(controller)[0]
    maneuver = controller.maneuver(plane.name, plane.normal)
    with sim_rig(eye5dof, _ArmPlugin(), "kit-perfect", {"offset": "0.001"}) as rig:
        reading = rig.measure(plane.name, maneuver)
    assert reading.details["tracking_error_max_mm"] == pytest.approx(1.0)  # x, y, z: 1 mm
    assert reading.details["tracking_error_max_deg"] == pytest.approx(0.0573, abs=1e-4)  # 1 mrad
    assert reading.rcm_to_tip_mm == pytest.approx(eye5dof.rcm_distance_m * 1e3, abs=0.5)
    with pytest.raises(RcmcalError, match="unknown robot driver 'nope'"):
        sim_rig(eye5dof, _ArmPlugin(), "nope")
