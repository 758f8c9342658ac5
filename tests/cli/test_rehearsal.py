"""Rehearsal semantics: the two seeds, the old flag refused, a dry run marked as one, and
``simulate --perturb`` relative to the nominal robot whatever ``--urdf`` says."""

from __future__ import annotations

import json

import pytest

from rcmcal.cli.commands.rehearsal import Rehearsal, rehearsal_of
from rcmcal.robot.urdf_xml import parse_xml

SMALL = ["--width", "1006", "--height", "759", "--pixel-size-mm", "0.064"]


@pytest.mark.parametrize(
    "argv",
    [
        ["calibrate", "eye5dof", "--seed", "3"],
        ["calibrate", "eye5dof", "--seed"],
        ["simulate", "eye5dof", "--plane", "xz", "--seed", "3", "-o", "x"],
    ],
)
def test_the_old_seed_flag_is_refused_naming_the_new_ones(cli, argv):
    result = cli(*argv)
    assert result.code == 2 and len(result.err_lines) == 1
    assert "--assembly-seed" in result.err and "--noise-seed" in result.err


def test_perfect_belongs_to_the_dry_run(cli, tmp_path):
    result = cli("calibrate", "eye5dof", "--perfect", "-o", tmp_path / "x.urdf")
    assert result.code == 2 and "--perfect" in result.err and len(result.err_lines) == 1


def test_a_rehearsal_marks_the_urdf_and_names_its_assembly():
    rehearsal = Rehearsal("pybullet", 4, False, None)
    marked = rehearsal.mark("<?xml version='1.0' encoding='utf-8'?>\n<robot name='r'/>\n")
    root = parse_xml(marked, "marked").getroot()  # still one valid URDF
    assert root.tag == "robot" and marked.splitlines()[1].startswith("<!-- REHEARSAL")
    assert "seed 4" in marked and "--assembly-seed 4" in rehearsal.title("arm")
    perfect = Rehearsal("pybullet", None, True, None)
    assert "nominal robot" in perfect.title("arm") and "REHEARSAL" in perfect.title("arm")


def test_only_a_rehearsing_driver_makes_a_rehearsal():
    class Driver:
        rehearsal = {"driver": "pybullet", "assembly_seed": 2, "perfect": False}

    class Plain:  # declares no rehearsal: the contract's default, None
        def execute(self, joint_names, times_s, q): ...

    assert rehearsal_of(Plain()) is None
    assert rehearsal_of(None) is None  # a rig without a robot driver
    assert rehearsal_of(Driver()).assembly_seed == 2


def test_replay_prints_the_noise_seed(cli, tmp_path):
    from rcmcal.cli.commands import study_replay as study

    assert "--noise-seed" in open(study.__file__).read().split("def run_replay")[1][:1500]


def _truth(cli, tmp_path, name, *argv):
    out = tmp_path / name
    result = cli("simulate", "eye5dof", "--plane", "xz", "--frames", "30", "--width", "400",
                 "--height", "300", "--pixel-size-mm", "0.16", "-o", out, "--json", *argv)  # fmt: skip
    assert result.code == 0, result.err
    return json.loads(result.out)


def test_simulate_perturbs_the_nominal_robot_whatever_the_urdf_says(cli, eye5dof, tmp_path):
    """Round 2 of the offline path: ``--urdf NEXT.urdf --perturb SAME`` renders the same
    physical robot, driven by the updated software. Here the update is exact: the physical
    robot is the software one, so the RCM lies where the protocol puts it."""
    name = eye5dof.canonical("d5")
    software = eye5dof.model.with_deltas({name: 0.0015})
    urdf = tmp_path / "next.urdf"
    urdf.write_text(software.to_xml())
    first = _truth(cli, tmp_path, "round1", "--perturb", "d5=1.5")
    second = _truth(cli, tmp_path, "round2", "--urdf", urdf, "--perturb", "d5=1.5")
    exact = _truth(cli, tmp_path, "nominal")
    assert abs(first["rcm_to_tip_mm"] - exact["rcm_to_tip_mm"]) > 0.5  # the error, seen
    assert second["rcm_to_tip_mm"] == pytest.approx(exact["rcm_to_tip_mm"], abs=1e-6)
    assert second["perturbation"] == {} or all(
        abs(v) < 1e-9 for v in second["perturbation"].values()
    )


def test_simulate_draws_an_assembly_from_its_seed(cli, tmp_path):
    drawn = _truth(cli, tmp_path, "drawn", "--assembly-seed", "3")
    assert drawn["perturbation"] and drawn["seed"] == 0  # the noise seed, still its default


@pytest.mark.slow
def test_a_dry_run_rehearses_an_imperfect_assembly_and_says_so(cli, tmp_path):
    pytest.importorskip("pybullet")
    out, report = tmp_path / "rehearsal.urdf", tmp_path / "rehearsal.html"
    result = cli("calibrate", "eye5dof", "--dry-run", *SMALL, "-o", out, "--report", report,
                 "--json")  # fmt: skip
    assert result.code == 0, result.err
    doc = json.loads(result.out)
    assert doc["rehearsal"] == {
        "driver": "pybullet", "assembly_seed": 0, "perfect": False, "physical_urdf": None
    }  # fmt: skip
    assert any(it["updates"] for it in doc["iterations"])  # an update was exercised
    assert "REHEARSAL" in out.read_text().splitlines()[1]
    assert "<h1>REHEARSAL (dry run)" in report.read_text()


def test_update_names_nominal_current_and_next_and_says_whether_within_tolerance(
    cli, tmp_path, eye5dof
):
    protocol = tmp_path / "p.yaml"
    assert cli("protocol", "eye5dof", "-o", protocol).code == 0
    measured = tmp_path / "m.json"
    measured.write_text(json.dumps({"xz": {"rcm_to_tip_mm": 21.0, "deviation_deg": 0.0},
                                    "xy": {"rcm_to_tip_mm": 21.0, "deviation_deg": 0.0}}))  # fmt: skip
    current = tmp_path / "current.urdf"
    current.write_text(eye5dof.model.with_deltas({eye5dof.canonical("d5"): 0.0005}).to_xml())
    argv = ["update", "--protocol", protocol, "--measured", measured, "--json"]
    doc = json.loads(cli(*argv, "--urdf", current, "-o", tmp_path / "n.urdf").out)
    d5 = doc["parameters"]["d5"]
    assert d5["current"] == pytest.approx(d5["nominal"] + 0.5)
    assert doc["within_tolerance"] is False and set(doc["within_tolerance_planes"]) == {"xz", "xy"}
    measured.write_text(json.dumps({"xz": {"rcm_to_tip_mm": 20.1, "deviation_deg": 0.1},
                                    "xy": {"rcm_to_tip_mm": 20.1, "deviation_deg": 0.1}}))  # fmt: skip
    doc = json.loads(cli(*argv, "-o", tmp_path / "m.urdf").out)
    assert doc["within_tolerance"] is True and "current" not in doc["parameters"]["d5"]


def test_a_perfect_rehearsal_has_no_assembly_seed(cli, tmp_path):
    argv = ["calibrate", "eye5dof", "--dry-run", "--perfect", "--assembly-seed", "3"]
    result = cli(*argv, "-o", tmp_path / "x.urdf")
    assert result.code == 2 and "not both" in result.err and len(result.err_lines) == 1
