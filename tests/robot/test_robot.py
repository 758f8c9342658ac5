"""The URDF robot model: Eq. 7 closed form, parameters, perturbed copies, round trip."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from rcmcal.errors import RobotModelError
from rcmcal.robot.model import RobotModel, shipped_urdf
from rcmcal.robot.rcm import Needle

PAPER_MM = {"d1": 101.0, "d3": 63.1, "d5": 65.9, "o1": 4.5, "o2": 17.7, "l1": 29.5, "l2": 49.0}


def eq7(q: np.ndarray, p: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 7 of the paper, corrected (as printed, p_x has ``l2*s2`` where ``l2*s4`` is meant; with
    it the three lines agree): tip position and needle direction."""
    qx, qy, qz, t2, t4 = q
    c2, s2, c4, s4 = np.cos(t2), np.sin(t2), np.cos(t4), np.sin(t4)
    u = p["d5"] * c4 + p["l2"] * s4 + p["o1"]
    h = p["l1"] - p["o2"]
    tip = np.array(
        [
            qx - u * c2 + h * s2,
            qy + p["d3"] - p["d5"] * s4 + p["l2"] * c4,
            qz + p["d1"] + u * s2 + h * c2,
        ]
    )
    return tip, np.array([-c4 * c2, -s4, c4 * s2])


def test_eye5dof_nominal_values_are_the_papers(eye5dof):
    for alias, value_mm in PAPER_MM.items():
        assert eye5dof.model.values[eye5dof.canonical(alias)] == pytest.approx(value_mm * 1e-3)


@pytest.mark.parametrize("perturbed", [False, True])
def test_eye5dof_matches_corrected_eq7(eye5dof, perturbed):
    rng = np.random.default_rng(7)
    params = {k: v * 1e-3 for k, v in PAPER_MM.items()}
    model = eye5dof.model
    if perturbed:  # Eq. 7 must hold for any parameter values, not just the nominal ones
        params = {k: v + rng.uniform(-0.005, 0.005) for k, v in params.items()}
        model = model.with_values({eye5dof.canonical(k): v for k, v in params.items()})
    needle = eye5dof.needle.on(model)
    for _ in range(200):
        q = rng.uniform(model.lower, model.upper)
        state = needle.state(q)
        tip, direction = eq7(q, params)
        assert np.max(np.abs(state.tip - tip)) < 1e-9
        assert np.max(np.abs(state.direction - direction)) < 1e-9


def test_direction_is_derivative_of_tip_by_d5(eye5dof):
    """Eq. 7: the needle direction (hub -> tip) equals d tip / d d5."""
    q = np.array([0.01, -0.02, 0.003, 0.2, -0.15])
    step = 1e-6
    name = eye5dof.canonical("d5")
    plus = eye5dof.needle.on(eye5dof.model.with_deltas({name: step})).state(q).tip
    minus = eye5dof.needle.on(eye5dof.model.with_deltas({name: -step})).state(q).tip
    np.testing.assert_allclose(
        (plus - minus) / (2 * step), eye5dof.needle.state(q).direction, atol=1e-8
    )


def test_parameters_enumerate_every_origin_component_and_offsets(vs060):
    model = vs060.model
    names = {p.name for p in model.parameters}
    for joint in ("joint_1", "holder_d6", "needle"):
        for component in ("x", "y", "z", "roll", "pitch", "yaw"):
            assert f"{joint}.{component}" in names
    assert "joint_3.offset" in names and "holder_d6.offset" not in names
    assert model.parameter("joint_3.offset").unit == "rad"
    assert model.parameter("holder_d6.x").unit == "m"
    with pytest.raises(RobotModelError, match="unknown parameter"):
        model.parameter("joint_3.banana")


def _rebuilt(model: RobotModel) -> RobotModel:
    """The same robot parsed again from its written URDF: the slow, obviously right way."""
    return RobotModel.from_xml(model.to_xml())


@pytest.mark.parametrize(
    "change",
    [
        {"holder_d6.x": 0.057},  # fixed joint after the last movable joint
        {"holder_d7.roll": 0.02},  # fixed joint rotation
        {"joint_4.x": -0.013, "joint_3.pitch": 0.01},  # movable joint origins
        {"joint_5.offset": 0.03},  # zero offset of a revolute joint
    ],
)
def test_perturbed_copy_equals_reparsed_urdf(vs060, change):
    perturbed = vs060.model.with_values(change)
    reparsed = _rebuilt(perturbed)
    rng = np.random.default_rng(3)
    a, b = vs060.needle.on(perturbed), vs060.needle.on(reparsed)
    for _ in range(20):
        q = rng.uniform(-1.0, 1.0, vs060.model.dof)
        pa, pb = a.state(q), b.state(q)
        np.testing.assert_allclose(pa.tip, pb.tip, atol=1e-12)
        np.testing.assert_allclose(pa.direction, pb.direction, atol=1e-12)


def test_chained_incremental_copies_equal_the_reparsed_urdf(eye5dof):
    """Copies of copies re-compose only what changed; the result is the whole file's."""
    rng = np.random.default_rng(11)
    model = eye5dof.model
    names = [p.name for p in model.parameters]
    for _ in range(30):
        chosen = rng.choice(names, size=3, replace=False)
        model = model.with_deltas({n: float(rng.uniform(-0.01, 0.01)) for n in chosen})
    reparsed = _rebuilt(model)
    a, b = eye5dof.needle.on(model), eye5dof.needle.on(reparsed)
    for _ in range(20):
        q = rng.uniform(model.lower, model.upper)
        np.testing.assert_allclose(a.state(q).tip, b.state(q).tip, atol=1e-12)
        np.testing.assert_allclose(a.state(q).direction, b.state(q).direction, atol=1e-12)


def test_fixed_joint_parameter_moves_the_tip(eye5dof):
    q = np.zeros(5)
    base = eye5dof.needle.state(q)
    moved = eye5dof.needle.on(eye5dof.model.with_deltas({"l2.y": 0.005})).state(q)
    np.testing.assert_allclose(moved.tip - base.tip, [0.0, 0.005, 0.0], atol=1e-12)


def test_perturbed_copy_leaves_original_untouched(vs060):
    q = vs060.home
    before = vs060.needle.state(q).tip.copy()
    copy = vs060.model.with_deltas({"holder_d6.x": 0.01})
    assert copy.values["holder_d6.x"] == pytest.approx(0.06)
    np.testing.assert_array_equal(vs060.needle.state(q).tip, before)
    assert vs060.model.values["holder_d6.x"] == pytest.approx(0.05)


def test_prismatic_offset_shifts_along_axis(eye5dof):
    moved = eye5dof.model.with_values({"x.offset": 0.002})
    delta = eye5dof.needle.on(moved).state(np.zeros(5)).tip - eye5dof.needle.state(np.zeros(5)).tip
    np.testing.assert_allclose(delta, [0.002, 0, 0], atol=1e-12)


@pytest.mark.parametrize("urdf", ["eye5dof.urdf", "vs060.urdf"])
def test_urdf_round_trip(tmp_path, urdf):
    model = RobotModel.load(shipped_urdf(urdf))
    changed = model.with_deltas(
        {model.parameters[4].name: 0.0123, model.parameters[8].name: -0.004}
    )
    path = tmp_path / urdf
    path.write_text(changed.to_xml())
    loaded = RobotModel.load(path)
    for p in loaded.parameters:
        assert loaded.values[p.name] == changed.values[p.name], p.name
    q = np.linspace(-0.3, 0.3, model.dof)
    for fid in range(len(model.model.frames)):
        np.testing.assert_allclose(
            loaded.frame_pose(q, fid).homogeneous,
            changed.frame_pose(q, fid).homogeneous,
            atol=1e-12,
        )
    assert loaded.checksum == model.checksum


def test_offset_round_trip_keeps_kinematics(tmp_path, vs060):
    changed = vs060.model.with_values({"joint_2.offset": 0.02})
    loaded = RobotModel.from_xml(changed.to_xml())
    assert loaded.values["joint_2.offset"] == 0.0
    q = vs060.home
    fid = vs060.needle.frame_id
    np.testing.assert_allclose(
        loaded.frame_pose(q, fid).homogeneous, changed.frame_pose(q, fid).homogeneous, atol=1e-12
    )


def test_unresolvable_meshes_do_not_stop_loading():
    text = (
        open(shipped_urdf("eye5dof.urdf"))
        .read()
        .replace(
            '<link name="d5_link"/>',
            '<link name="d5_link"><visual><geometry><mesh filename="package://nowhere/d5.stl"/>'
            "</geometry></visual></link>",
        )
    )
    model = RobotModel.from_xml(text)
    assert "package://nowhere/d5.stl" in model.to_xml()
    assert model.dof == 5


def test_matches_pinocchio_own_parser(vs060):
    """The composed placements equal what Pinocchio's URDF parser builds."""
    reference = pin.buildModelFromXML(vs060.model.to_xml())
    data = reference.createData()
    q = vs060.home
    pin.framesForwardKinematics(reference, data, q)
    fid = reference.getFrameId("needle_tip")
    np.testing.assert_allclose(data.oMf[fid].translation, vs060.needle.state(q).tip, atol=1e-12)


@pytest.mark.parametrize(
    "text, message",
    [
        ("<robot", "malformed URDF"),
        ("<notrobot/>", "not a URDF"),
        ('<robot name="a"><link name="a"/></robot>', "no movable joints"),
        (
            '<robot name="a"><link name="a"/><link name="b"/><joint name="j" type="floating">'
            '<parent link="a"/><child link="b"/></joint></robot>',
            "floating",
        ),
    ],
)
def test_bad_urdf_is_reported(text, message):
    with pytest.raises(RobotModelError, match=message):
        RobotModel.from_xml(text)


def test_missing_frame_is_reported(eye5dof):
    with pytest.raises(RobotModelError, match="does not exist"):
        Needle(eye5dof.model, "no_such_frame")
