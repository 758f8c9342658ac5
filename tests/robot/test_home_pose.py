"""The automatic home pose (issue 35): on the vendor arms mounted by ``rcmcal mount`` and on
the shipped robots, every plane's default maneuver passes the drivers' jump check at the
default frame counts, no joint travels more than twice the pivot (peak to peak), the needle
clears the base plane and the links; ``--home`` still overrides; protocol and calibrate say
where the needle and the RCM are."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from rcmcal.cli.main import main
from rcmcal.plugin.manager import default_registry
from rcmcal.robot.home import HOME_MIN_BASE_CLEARANCE_M, HOME_MIN_LINK_CLEARANCE_M, HomeJudge
from rcmcal.robot.home_clearance import (
    LINK_RADIUS_M,
    link_capsules,
    needle_clearance,
    primitive_capsule,
    segment_distance,
)
from rcmcal.robot.rcm import check_trajectory, solve_needle_pose
from rcmcal.robot.resolve import resolve_robot
from rcmcal.sim.maneuver_frames import REPETITIONS, ManeuverFrames

VENDOR = Path(__file__).resolve().parents[1] / "data" / "vendor_arms"
#: The vendor arms and the link their needle is mounted on (tests/data/vendor_arms/README.md).
ARMS = {
    "ur5e": ("ur5e/ur5e.urdf", "wrist_3_link"),
    "kinova_gen3_6dof": ("kinova_gen3_6dof/gen3_6dof.urdf", "end_effector_link"),
    "franka_fr3": ("franka_fr3/fr3.urdf", "fr3_link8"),
}
ROBOTS = ("eye5dof", "vs060", *ARMS)
#: The issue's bound: a joint's peak-to-peak travel over the pivot's peak-to-peak sweep.
MAX_TRAVEL_RATIO = 2.0


@pytest.fixture(scope="module")
def mounted(tmp_path_factory) -> Path:
    """The vendor arms with a needle, each mounted by ``rcmcal mount`` (URDF + robot spec)."""
    folder = tmp_path_factory.mktemp("mounted")
    for name, (urdf, link) in ARMS.items():
        assert (
            main(["mount", str(VENDOR / urdf), "--link", link, "-o", str(folder / f"{name}.urdf")])
            == 0
        )
    return folder


def robot_arg(name: str, folder: Path) -> str:
    return name if name in ("eye5dof", "vs060") else str(folder / f"{name}.yaml")


@pytest.fixture(scope="module")
def setups(mounted):
    return {
        name: resolve_robot(robot_arg(name, mounted), default_registry().robots) for name in ROBOTS
    }


def default_samplings() -> dict[str, int]:
    """Samples per pivot cycle: ``simulate``'s default frames over its pivots, and the
    protocol's (calibrate's) default maneuver."""
    simulate = ManeuverFrames("xz").frames // REPETITIONS
    return {"simulate": simulate, "protocol": 60}


@pytest.mark.parametrize("name", ROBOTS)
def test_every_plane_runs_at_the_default_frames_and_no_joint_turns_twice_the_pivot(setups, name):
    setup = setups[name]
    controller = setup.controller()
    for spec in setup.plane_specs:
        for what, samples in default_samplings().items():
            maneuver = controller.maneuver(
                spec.name, np.array(spec.normal), samples_per_cycle=samples
            )
            # the check every robot driver runs before anything moves (jumps, limits, speed)
            check_trajectory(setup.model, maneuver.joint_names, maneuver.q, maneuver.times_s)
            sweep = np.ptp(maneuver.angles_rad)
            for k, joint in enumerate(maneuver.joint_names):
                if setup.model.movable_joint(joint).type == "prismatic":
                    continue
                ratio = np.ptp(maneuver.q[:, k]) / sweep
                assert ratio <= MAX_TRAVEL_RATIO, (name, spec.name, what, joint, ratio)


@pytest.mark.parametrize("name", ROBOTS)
def test_simulate_renders_every_plane_at_the_default_frame_count(
    setups, mounted, tmp_path, cli, name
):
    for spec in setups[name].plane_specs:
        folder = tmp_path / spec.name
        argv = ["simulate", robot_arg(name, mounted), "--plane", spec.name, "-o", folder]
        done = cli(*argv, "--width", "160", "--height", "120", "--json")
        assert done.code == 0, done.err
        assert json.loads(done.out)["frames"] == ManeuverFrames(spec.name).frames
        assert len(list(folder.glob("frame_*.png"))) == ManeuverFrames(spec.name).frames


@pytest.mark.parametrize("name", ROBOTS)
def test_the_needle_clears_the_base_plane_and_the_links_at_home(setups, name):
    setup = setups[name]
    report = setup.home_report()
    state = setup.needle.state(setup.home)
    hub = state.point_at(setup.needle_length_m)
    assert min(state.tip[2], hub[2]) == pytest.approx(report.clearance.base_plane_m)
    assert report.clearance.base_plane_m > 0 and report.clearance.links_m > 0
    assert report.sigma_min_m > 0 and math.isfinite(report.condition_number)
    if name in ARMS:  # derived homes keep the selection's margin
        assert report.clearance.base_plane_m >= HOME_MIN_BASE_CLEARANCE_M
        assert report.clearance.links_m >= HOME_MIN_LINK_CLEARANCE_M


def low_hanging_needle(setup) -> np.ndarray:
    """The issue's failure: the needle hanging straight down, its tip 10.4 mm above the
    mounting plane (Gen3: joints 4 and 6 turn 3.6-4.5x the pivot from there)."""
    down = np.diag([1.0, -1.0, -1.0])  # the tip frame's z along the base's -z
    tip = np.array([0.35, -0.2, 0.0104])
    return solve_needle_pose(setup.needle, tip, down[:, 2], setup.home, "the low home", down)


def test_the_issues_low_hanging_needle_is_caught_and_home_still_overrides(
    setups, mounted, tmp_path, cli
):
    setup = setups["kinova_gen3_6dof"]
    q = low_hanging_needle(setup)
    judge = HomeJudge(setup.model, setup.needle, setup.rcm_distance_m, setup.needle_length_m)
    problem, _ = judge.problem(q)
    assert problem is not None and "base plane" in problem
    assert needle_clearance(setup.model, setup.needle, q, 0.0).base_plane_m == pytest.approx(0.0104)
    home = ",".join(f"{v:.6f}" for v in np.degrees(q))
    spec = mounted / "kinova_gen3_6dof.yaml"
    shown = cli("protocol", spec, f"--home={home}", "--json")
    assert shown.code == 0, shown.err
    pose = json.loads(shown.out)["home_pose"]
    assert pose["needle_tip_mm"] == pytest.approx([350.0, -200.0, 10.4], abs=1e-3)
    assert pose["clearance"]["to"] == "the base plane"
    travel = pose["travel"]
    assert max(t["max_ratio"] for t in travel.values()) > MAX_TRAVEL_RATIO
    assert not all(t["runs_at_default_frames"] for t in travel.values())
    planes = [p for p, t in travel.items() if not t["runs_at_default_frames"]]
    text = cli("protocol", spec, f"--home={home}").out
    assert "clearance 10.4 mm (to the base plane)" in text
    assert re.search(rf"{planes[0]} \d+\.\d\dx \(\w+, jumps\)", text), text
    refused = cli("simulate", spec, f"--home={home}", "--plane", planes[0], "-o", tmp_path / "f")
    assert refused.code != 0 and re.search(r"joint '\w+' jumps by", refused.err), refused.err
    assert not (tmp_path / "f").exists()


def test_a_wrist_near_its_singularity_is_passed_over_for_travel(setups):
    setup = setups["kinova_gen3_6dof"]
    q = setup.home.copy()
    q[setup.model.joint_names.index("joint_5")] = math.radians(4.0)  # axes 4 and 6 nearly aligned
    judge = HomeJudge(setup.model, setup.needle, setup.rcm_distance_m, setup.needle_length_m)
    problem, badness = judge.problem(q)
    assert problem is not None and ("travels" in problem or "jumps" in problem), problem
    assert judge.problem(setup.home)[0] is None


def test_protocol_prints_the_home_tip_rcm_clearance_and_conditioning(setups, mounted, cli):
    setup = setups["ur5e"]
    result = cli("protocol", mounted / "ur5e.yaml", "--json")
    assert result.code == 0, result.err
    pose = json.loads(result.out)["home_pose"]
    state = setup.needle.state(setup.home)
    assert pose["needle_tip_mm"] == pytest.approx(state.tip * 1e3)
    assert pose["rcm_mm"] == pytest.approx(state.point_at(setup.rcm_distance_m) * 1e3)
    assert pose["clearance"]["clearance_mm"] > 0
    assert pose["singularity"]["sigma_min_mm_per_rad"] > 0
    text = cli("protocol", mounted / "ur5e.yaml")
    assert text.code == 0, text.err
    tip = ", ".join(f"{v * 1e3:.1f}" for v in state.tip)
    assert f"home pose (base frame): needle tip ({tip}) mm, RCM (" in text.out
    assert re.search(
        r"clearance \d+\.\d mm \(to (the base plane|link \w+)\); task Jacobian", text.out
    )


@pytest.mark.slow
def test_calibrate_banner_and_json_give_the_home_pose(tmp_path):
    import subprocess
    import sys

    argv = [sys.executable, "-m", "rcmcal", "calibrate", "eye5dof", "--max-iterations", "1"]
    argv += ["--width", "640", "--height", "480", "--pixel-size-mm", "0.1", "--no-history"]
    text = subprocess.run(
        [*argv, "-o", str(tmp_path / "text.urdf")], capture_output=True, text=True, timeout=300
    )
    assert text.returncode == 0, text.stderr
    lines = text.stderr.splitlines()
    assert lines[1].startswith("home pose (base frame): needle tip (-70.4, 112.1, 112.8) mm"), (
        text.stderr
    )
    assert lines[2].lstrip().startswith("clearance "), text.stderr
    as_json = subprocess.run(
        [*argv, "-o", str(tmp_path / "json.urdf"), "--json"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert as_json.returncode == 0, as_json.stderr
    pose = json.loads(as_json.stdout)["home_pose"]
    assert pose["needle_tip_mm"] == pytest.approx([-70.4, 112.1, 112.8], abs=0.05)
    assert pose["clearance"]["clearance_mm"] > 0


# -- the geometry ----------------------------------------------------------------------------


def test_segment_distance():
    o, x = np.zeros(3), np.array([1.0, 0.0, 0.0])
    assert segment_distance(
        o, x, np.array([0.5, 1.0, 0.0]), np.array([0.5, 1.0, 2.0])
    ) == pytest.approx(1.0)
    assert segment_distance(
        o, x, np.array([2.0, 0.0, 0.0]), np.array([3.0, 0.0, 0.0])
    ) == pytest.approx(1.0)
    assert segment_distance(
        o, o, np.array([0.0, 2.0, 0.0]), np.array([0.0, 2.0, 0.0])
    ) == pytest.approx(2.0)
    skew = segment_distance(o, x, np.array([0.5, -1.0, 0.3]), np.array([0.5, 1.0, 0.3]))
    assert skew == pytest.approx(0.3)


def test_primitive_shapes_become_capsules():
    import xml.etree.ElementTree as ET

    import pinocchio as pin

    at = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1]))
    a, b, r = primitive_capsule(ET.fromstring('<cylinder radius="0.05" length="0.2"/>'), at)
    assert np.allclose(a, [0, 0, 0.0]) and np.allclose(b, [0, 0, 0.2]) and r == 0.05
    a, b, r = primitive_capsule(ET.fromstring('<box size="0.1 0.4 0.2"/>'), pin.SE3.Identity())
    assert (
        np.allclose(a, [0, -0.2, 0])
        and np.allclose(b, [0, 0.2, 0])
        and r == pytest.approx(0.5 * math.hypot(0.1, 0.2))
    )
    assert primitive_capsule(ET.fromstring('<mesh filename="a.stl"/>'), at) is None


def test_meshes_give_skeleton_capsules_and_the_needles_own_links_are_skipped(setups):
    setup = setups["ur5e"]
    capsules = link_capsules(setup.model, setup.needle)
    links = {c.link for c in capsules}
    assert {c.source for c in capsules} == {"skeleton"} and {c.radius_m for c in capsules} == {
        LINK_RADIUS_M
    }
    assert "forearm_link" in links and "base_link_inertia" in links
    assert not links & {"wrist_3_link", "wrist_2_link", "needle_tip_holder", "needle_tip"}


def test_a_collision_primitive_is_used_and_a_malformed_one_falls_back_to_the_skeleton():
    from rcmcal.robot.model import RobotModel
    from rcmcal.robot.mount import Mount, mount_instrument
    from rcmcal.robot.rcm import Needle

    mesh = '<mesh filename="package://ur_description/meshes/ur5e/collision/forearm.stl"/>'
    text = (VENDOR / ARMS["ur5e"][0]).read_text()
    assert text.count(mesh) == 1

    def forearm(replaced: str) -> list:
        mounted = mount_instrument(replaced, "ur5e", Mount("wrist_3_link"))
        model = RobotModel.from_xml(mounted, "ur5e", "needle_tip")
        capsules = link_capsules(model, Needle(model, "needle_tip"))
        return [c for c in capsules if c.link == "forearm_link"]

    (cylinder,) = forearm(text.replace(mesh, '<cylinder radius="0.06" length="0.39"/>'))
    assert cylinder.source == "collision" and cylinder.radius_m == 0.06
    assert np.linalg.norm(cylinder.b - cylinder.a) == pytest.approx(0.39)
    broken = text.replace(mesh, '<box size="0.1 0.1"/>')  # a malformed box is no shape
    assert [c.source for c in forearm(broken)] == ["skeleton"]
