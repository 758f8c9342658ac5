"""``--target-uncertainty-mm``: the frames and amplitude that reach a target within the limits,
or why none can (the order of preference on a toy predictor; the robots' own maneuvers)."""

from __future__ import annotations

import json

import pytest

from rcmcal.uncertainty.budget import Budget, Component
from rcmcal.uncertainty.predict import predict_camera
from rcmcal.uncertainty.target import AMPLITUDE_STEP_DEG, choose_sweep


def toy(frames: int, amplitude: float) -> Budget:
    """A line fit of 1 mm at one frame and 1 degree, and a 0.01 mm floor."""
    return Budget.of(
        [Component("line_fit", 1.0 / (frames**0.5 * amplitude), 0.0), Component("bias", 0.01, 0)]
    )


def frames(r: int) -> int:
    return 60 * r + 1


def free(amplitude: float) -> None:
    return None


def test_the_protocols_amplitude_comes_first_with_the_fewest_repetitions():
    choice = choose_sweep(0.03, toy, frames, 6.0, free, 60.0)
    assert choice.reachable and choice.sweep.amplitude_deg == 6.0
    r = choice.sweep.repetitions
    assert toy(frames(r), 6.0).u_mm <= 0.03 < toy(frames(r - 1), 6.0).u_mm


def test_a_wider_sweep_only_when_the_repetitions_cannot_and_the_narrowest_that_can():
    choice = choose_sweep(0.0105, toy, frames, 6.0, free, 60.0)
    s = choice.sweep
    assert choice.reachable and s.amplitude_deg > 6.0 and s.budget.u_mm <= 0.0105
    narrower = s.amplitude_deg - AMPLITUDE_STEP_DEG
    assert toy(frames(20), narrower).u_mm > 0.0105  # the step below fails even with 20
    assert toy(frames(s.repetitions - 1), s.amplitude_deg).u_mm > 0.0105


def test_unreachable_by_the_floor_and_by_the_limits():
    floor = choose_sweep(0.009, toy, frames, 6.0, free, 60.0)
    assert not floor.reachable and "the bias component alone (0.01 mm) exceeds it" in floor.reason

    def stops_at_7_23(amplitude: float) -> str | None:
        return "joint j2 over its velocity limit" if amplitude > 7.23 else None

    limited = choose_sweep(0.0105, toy, frames, 6.0, stops_at_7_23, 60.0)
    assert not limited.reachable and limited.widest_deg == pytest.approx(7.2)
    assert "stop the sweep at +-7.2 deg (joint j2 over its velocity limit)" in limited.reason
    assert limited.best.repetitions == 20 and limited.best.budget.u_mm > 0.0105
    capped = choose_sweep(0.01001, toy, frames, 6.0, free, 30.0)
    assert not capped.reachable and "at most 30 deg" in capped.reason
    own = choose_sweep(0.03, toy, frames, 6.0, lambda a: "joint j1 leaves its limits", 60.0)
    assert not own.reachable and "the protocol's own maneuver" in own.reason


def _limits(tmp_path, joints: dict[str, float]):
    path = tmp_path / "joint_limits.yaml"
    body = "".join(
        f"  {name}:\n    has_velocity_limits: true\n    max_velocity: {v}\n"
        for name, v in joints.items()
    )
    path.write_text("joint_limits:\n" + body)
    return path


#: The default rig (0.016 mm/px, 0.05 px): the 0.1 px bias is 0.0016 mm, so this target needs
#: a wider sweep than +-6 deg at 20 repetitions (1201 frames).
TARGET_MM = 0.00161
ROBOTS = {"eye5dof": ("theta2", "theta4"), "vs060": ("joint_5", "joint_6")}


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_a_target_reached_only_by_a_wider_sweep_and_one_the_joint_limits_stop(robot, cli, tmp_path):
    done = cli("protocol", robot, "--target-uncertainty-mm", TARGET_MM, "--json")
    assert done.code == 0, done.err
    target = json.loads(done.out)["prediction"]["target"]
    assert target["reachable"] and "protocol's amplitude" in target["order"]
    for plane, t in target["planes"].items():
        assert t["amplitude_deg"] > 6.0 and t["u_mm"] <= TARGET_MM, plane
        narrower = predict_camera(
            0.016, 1201, t["amplitude_deg"] - AMPLITUDE_STEP_DEG, 1.0, sweep_rms=2**-0.5
        )
        assert narrower.u_mm > TARGET_MM  # the step below fails even with 20 repetitions
    limits = _limits(tmp_path, dict.fromkeys(ROBOTS[robot], 0.25))
    out = tmp_path / "protocol.yaml"
    stopped = cli(
        "protocol", robot, "--target-uncertainty-mm", TARGET_MM, "--joint-limits", limits,
        "--json", "-o", out,
    )  # fmt: skip
    assert stopped.code == 0, stopped.err
    target = json.loads(stopped.out)["prediction"]["target"]
    assert not target["reachable"] and target["joint_limits"] == str(limits)
    for plane, t in target["planes"].items():
        assert 6.0 <= t["widest_amplitude_deg"] < 10.0, plane
        assert "velocity limit" in t["limit"] and "stop the sweep at" in t["reason"]
        assert t["best"]["u_mm"] > TARGET_MM
    text = cli("protocol", robot, "--target-uncertainty-mm", TARGET_MM, "--joint-limits", limits)
    assert text.code == 0 and "cannot: it needs a sweep of" in text.out


def test_bad_prediction_inputs_are_one_line_and_write_nothing(cli, tmp_path):
    out = tmp_path / "protocol.yaml"
    bad = tmp_path / "limits.yaml"
    bad.write_text("joint_limits:\n  no_such_joint: {max_velocity: 1}\n")
    done = cli("protocol", "eye5dof", "--joint-limits", bad, "--target-uncertainty-mm", 0.01,
               "-o", out)  # fmt: skip
    assert done.code == 2 and len(done.err_lines) == 1 and "no_such_joint" in done.err
    assert not out.exists()
    missing = cli("protocol", "eye5dof", "--tool", tmp_path / "none.yaml", "-o", out)
    assert missing.code == 2 and len(missing.err_lines) == 1 and not out.exists()


def test_a_rigs_tracker_is_predicted_from_its_options(cli, tmp_path):
    rig = tmp_path / "rig.yaml"
    rig.write_text(
        "tracker:\n  driver: sim\n"
        "  options: {noise_mm: 0.1, noise_deg: 0.05, oversample: 4, drop_fraction: 0.02}\n"
    )
    done = cli("protocol", "eye5dof", "--rig", rig, "--target-uncertainty-mm", 0.02, "--json")
    assert done.code == 0, done.err
    p = json.loads(done.out)["prediction"]
    t = p["tracker"]
    assert p["source"] == "tracker" and (t["noise_mm"], t["poses_per_frame"]) == (0.1, 4)
    assert t["lever_mm"] == pytest.approx(70.0) and "90 mm behind the tip" in t["notes"][0]
    line = p["uncertainty"]["components"]["line_fit"]
    assert line["basis"].startswith(f"{int(121 * 4 * 0.98)} poses")
    planes = p["target"]["planes"]
    assert all(x["amplitude_deg"] == 6.0 and x["u_mm"] <= 0.02 for x in planes.values())
    rig.write_text("tracker:\n  driver: sim\n  options: {noise_mm: loud}\n")
    bad = cli("protocol", "eye5dof", "--rig", rig)
    assert bad.code == 2 and len(bad.err_lines) == 1 and "noise_mm" in bad.err
    lone = cli("protocol", "eye5dof", "--tracker-noise-deg", "0.05")
    assert lone.code == 2 and "--tracker-noise-mm" in lone.err


#: Narrower position limits (rad) that stop each plane's sweep short of the +-9.5 deg it needs.
NARROW = {
    "eye5dof": {"theta2": (-0.15, 0.15), "theta4": (-0.15, 0.15)},
    "vs060": {"joint_5": (-2.0943951023931953, -0.35), "joint_6": (-0.2, 0.2)},
}


def _narrowed(setup, tmp_path, limits: dict) -> str:
    """A spec of ``setup``'s robot whose URDF holds ``limits`` (lower, upper) on those joints."""
    import dataclasses
    import re
    from pathlib import Path

    from rcmcal.robot.spec import dump_robot_spec

    text = Path(setup.spec.urdf).read_text()
    for joint, (low, high) in limits.items():
        pattern = rf'(<joint name="{joint}".*?<limit )lower="[^"]*" upper="[^"]*"'
        text, n = re.subn(pattern, rf'\g<1>lower="{low}" upper="{high}"', text, flags=re.S)
        assert n == 1, joint
    urdf = tmp_path / "narrow.urdf"
    urdf.write_text(text)
    spec = dataclasses.replace(setup.spec, name=f"{setup.spec.name}-narrow", urdf=str(urdf))
    dump_robot_spec(spec, tmp_path / "narrow.yaml")
    return str(tmp_path / "narrow.yaml")


@pytest.mark.parametrize("robot", sorted(NARROW))
def test_a_target_the_joint_position_limits_stop(robot, cli, tmp_path, request):
    spec = _narrowed(request.getfixturevalue(robot), tmp_path, NARROW[robot])
    rig = ["--pixel-size-mm", "0.064", "--line-noise-px", "0.3", "--target-uncertainty-mm", "0.008"]
    free = json.loads(cli("protocol", robot, *rig, "--json").out)["prediction"]["target"]
    assert all(p["amplitude_deg"] == 9.5 for p in free["planes"].values())  # reachable there
    done = cli("protocol", spec, *rig, "--json")
    assert done.code == 0, done.err
    target = json.loads(done.out)["prediction"]["target"]
    assert not target["reachable"]
    for plane, t in target["planes"].items():
        assert 6.0 <= t["widest_amplitude_deg"] < 9.5, plane
        assert "leaves the joint limits" in t["limit"], t["limit"]
        assert f"stop the sweep at +-{t['widest_amplitude_deg']:.1f} deg" in t["reason"]
