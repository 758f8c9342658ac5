"""The one resolver: the registered robots come in as an argument, a protocol's robot as plain
values, and each resolution reads its URDF once."""

from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from rcmcal.errors import RobotModelError, UnknownNameError
from rcmcal.plugin.manager import default_registry
from rcmcal.robot import model as model_module
from rcmcal.robot.model import shipped_urdf
from rcmcal.robot.resolve import DeclaredRobot, resolve_declared, resolve_robot
from rcmcal.robot.setup import RobotSetup
from rcmcal.units import joint_scale, joint_unit

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE_URDF = ROOT / "examples/rcmcal-example-arm/src/rcmcal_example_arm/urdf/example_arm.urdf"


@pytest.fixture
def loads(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The description files read (each a URDF load)."""
    seen: list[str] = []
    original = model_module.read_description

    def counting(path, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        seen.append(str(path))
        return original(path, *args, **kwargs)

    monkeypatch.setattr(model_module, "read_description", counting)
    return seen


def declared_of(setup: RobotSetup, urdf: str = "") -> DeclaredRobot:
    """The robot of ``setup`` as a protocol declares it (home in mm and degrees)."""
    model = setup.model
    home = []
    for name, value in zip(model.joint_names, setup.home):
        kind = model.movable_joint(name).type
        home.append((name, value / joint_scale(kind), joint_unit(kind)))
    spec = setup.spec
    return DeclaredRobot(
        name=setup.name,
        urdf=urdf,
        checksum=model.checksum,
        tip_frame=spec.tip_frame,
        needle_axis=tuple(spec.needle_axis),
        home=tuple(home),
        aliases=dict(spec.aliases),
        instrument_parameters=tuple(spec.instrument_parameters),
        planes=tuple(setup.plane_specs),
        needle_length_m=spec.needle_length_m,
        rcm_distance_m=spec.rcm_distance_m,
    )


def test_an_unknown_name_lists_the_registered_robots():
    with pytest.raises(UnknownNameError, match=r"unknown robot 'nope' \(registered: a, b; see"):
        resolve_robot("nope", dict.fromkeys(["b", "a"]))


def test_a_registered_robot_is_looked_up_in_the_robots_given(eye5dof, loads):
    setup = resolve_robot("eye5dof", {"eye5dof": eye5dof.spec})
    assert loads == [eye5dof.spec.urdf]
    assert setup.tip_frame_reason == "the robot's plugin declares it"
    np.testing.assert_allclose(setup.home, eye5dof.home)


def test_a_bare_urdf_needs_no_registered_robots_and_is_read_once(loads):
    setup = resolve_robot(shipped_urdf("vs060.urdf"), {})
    assert loads == [shipped_urdf("vs060.urdf")]
    assert not setup.registered


def test_a_yaml_spec_is_read_once(tmp_path, loads):
    (tmp_path / "urdf").mkdir()
    shutil.copyfile(EXAMPLE_URDF, tmp_path / "urdf" / "example_arm.urdf")
    document = {"name": "myarm", "urdf": "urdf/example_arm.urdf", "tip_frame": "needle_tip"}
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(document))
    setup = resolve_robot(str(path), {})
    assert len(loads) == 1
    assert setup.name == "myarm" and setup.tip_frame_reason == "the robot spec declares it"


def test_a_declared_robot_is_found_by_name_and_read_once(eye5dof, loads):
    setup = resolve_declared(declared_of(eye5dof), None, default_registry().robots)
    assert loads == [eye5dof.spec.urdf]
    np.testing.assert_allclose(setup.home, eye5dof.home, atol=1e-12)
    assert setup.plane_specs == eye5dof.plane_specs
    assert setup.instrument_parameters == eye5dof.instrument_parameters
    assert setup.tip_frame_reason == "the robot spec declares it"


def test_a_declared_robot_uses_the_model_already_loaded(eye5dof, loads):
    setup = resolve_declared(declared_of(eye5dof), "eye5dof", {}, eye5dof.model)
    assert loads == []
    assert setup.model is not eye5dof.model and setup.model.checksum == eye5dof.model.checksum


def test_a_declared_robot_needs_a_urdf_it_can_find(eye5dof):
    with pytest.raises(RobotModelError, match="cannot find the URDF of robot 'eye5dof'"):
        resolve_declared(declared_of(eye5dof), None, {})
    found = resolve_declared(declared_of(eye5dof, urdf=eye5dof.spec.urdf), None, {})
    assert found.model.checksum == eye5dof.model.checksum


def test_a_declared_robot_of_another_structure_is_refused(eye5dof, vs060):
    with pytest.raises(RobotModelError, match="was generated for a different robot"):
        resolve_declared(declared_of(eye5dof), "vs060", default_registry().robots)


def test_a_declared_home_in_the_wrong_unit_is_refused(eye5dof):
    declared = declared_of(eye5dof, urdf=eye5dof.spec.urdf)
    joint, value, unit = declared.home[0]
    wrong = "mm" if unit == "deg" else "deg"
    bad = replace(declared, home=((joint, value, wrong), *declared.home[1:]))
    with pytest.raises(RobotModelError, match=r"protocol home\[0\]\.unit: joint"):
        resolve_declared(bad, None, {})
