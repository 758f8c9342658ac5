"""``rcmcal record --tracker-driver``: one maneuver's tracker poses into a CSV that
``evaluate --poses`` reads (issue 35); its bad inputs refused in one line, nothing written."""

from __future__ import annotations

import json
import os

import pytest
import yaml

PAPER = "d5=2.65,o2=-1.8,l2=-1.42"


def _record(cli, folder, *extra):
    done = cli(
        "record", "--tracker-driver", "sim", "--robot", "eye5dof", "--perturb", PAPER,
        "-o", folder / "poses.csv", "--save-tool", folder / "tool.yaml", "--json", *extra,
    )  # fmt: skip
    assert done.code == 0, done.err
    return json.loads(done.out)


def _evaluate(cli, folder, plane):
    done = cli(
        "evaluate", "--poses", folder / "poses.csv", "--tool", folder / "tool.yaml",
        "--plane", plane, "--json",
    )  # fmt: skip
    assert done.code == 0, done.err
    return json.loads(done.out)


@pytest.mark.parametrize("plane", ["xz", "xy"])
def test_recorded_poses_measure_the_sims_true_rcm(cli, tmp_path, plane):
    """Noise-free, evaluate --poses on the file gives the simulated robot's true RCM-to-tip
    and deviation; with the tracker's default noise, within three of its own sigmas."""
    exact = _record(cli, tmp_path, "--plane", plane, "--tracker-option", "noise_mm=0",
                    "--tracker-option", "noise_deg=0", "--tracker-option", "drop_fraction=0")  # fmt: skip
    truth = exact["simulation"]
    assert abs(truth["deviation_deg"]) > 5  # the paper's errors: far from a pivot
    measured = _evaluate(cli, tmp_path, plane)
    assert measured["frames_used"] == exact["poses"] == 481 and exact["frames_skipped"] == 0
    assert measured["rcm_to_tip_mm"] == pytest.approx(truth["rcm_to_tip_mm"], abs=0.005)
    assert measured["deviation_deg"] == pytest.approx(truth["deviation_deg"], abs=0.005)
    noisy = _record(cli, tmp_path, "--plane", plane, "--tracker-option", "seed=1")
    assert 0 < noisy["frames_skipped"] < 0.05 * 481  # 2 % dropped by default
    measured = _evaluate(cli, tmp_path, plane)
    assert (
        abs(measured["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"]) < 3 * measured["rcm_to_tip_std_mm"]
    )
    assert (
        abs(measured["deviation_deg"] - truth["deviation_deg"]) < 3 * measured["deviation_std_deg"]
    )
    header, first = (tmp_path / "poses.csv").read_text().splitlines()[:2]
    assert header == "Tool,Frame,Time_s,State,Tx,Ty,Tz,Q0,Qx,Qy,Qz"
    assert first.startswith("sim,0,0.000000,OK,")
    assert noisy["duration_s"] == pytest.approx(8.0, abs=0.5)  # the maneuver's, 2 pivots
    assert yaml.safe_load((tmp_path / "tool.yaml").read_text())["needle_length_mm"] == 35.0


def test_a_recording_replayed_for_a_duration(cli, tmp_path):
    """--duration: the lab moves the robot; here the recorded driver plays a file back."""
    _record(cli, tmp_path, "--plane", "xz")
    source = tmp_path / "source.csv"
    (tmp_path / "poses.csv").rename(source)
    done = cli(
        "record", "--tracker-driver", "recorded", "--tracker-option", f"source={source}",
        "--tool", tmp_path / "tool.yaml", "--duration", "0.05", "-o", tmp_path / "again.csv",
    )  # fmt: skip
    assert done.code == 0, done.err
    assert "wrote" in done.out and "rcmcal evaluate --poses" in done.out
    again = (tmp_path / "again.csv").read_text().splitlines()
    assert len(again) == len(source.read_text().splitlines())
    # a tracker without a true tool, on a robot rcmcal moves: --tool's tool is the one used
    done = cli(
        "record", "--tracker-driver", "recorded", "--tracker-option", f"source={source}",
        "--tool", tmp_path / "tool.yaml", "--robot", "eye5dof", "--plane", "xz",
        "--robot-driver", "sim", "-o", tmp_path / "moved.csv", "--json",
    )  # fmt: skip
    assert done.code == 0, done.err
    assert json.loads(done.out)["tool"]["tool"] == "sim" and (tmp_path / "moved.csv").is_file()


def _refused(cli, tmp_path, *argv, match):
    before = sorted(os.listdir(tmp_path))
    done = cli("record", *argv)
    assert done.code == 2, (done.code, done.err)
    assert match in done.err, done.err
    assert done.err.count("\n") == 1 and "Traceback" not in done.err
    assert sorted(os.listdir(tmp_path)) == before  # nothing written, not even half
    return done


def test_bad_inputs_are_one_line_and_write_nothing(cli, tmp_path):
    out = str(tmp_path / "p.csv")
    sim = ("--tracker-driver", "sim", "--robot", "eye5dof", "--plane", "xz")
    (tmp_path / "bad.yaml").write_text("tip_in_marker_mm: [0, 0]\n")
    (tmp_path / "folder.csv").mkdir()
    os.mkfifo(tmp_path / "fifo.csv")
    cases = [
        (("--tracker-driver", "nosuch", "--duration", "1", "-o", out), "nosuch"),
        ((*sim, "--tool", tmp_path / "none.yaml", "-o", out), "not found"),
        ((*sim, "--tool", tmp_path / "bad.yaml", "-o", out), "bad.yaml"),
        ((*sim, "--tool", tmp_path / "folder.csv", "-o", out), "not a regular file"),
        ((*sim, "-o", tmp_path / "folder.csv"), "directory"),
        ((*sim, "-o", tmp_path / "fifo.csv"), "FIFO"),
        ((*sim, "-o", tmp_path / "p.txt"), "name it .csv"),
        ((*sim, "--plane", "yy", "-o", out), "yy"),
        (("--tracker-driver", "sim", "--duration", "1", "-o", out), "--robot ROBOT"),
        (("--tracker-driver", "sim", "-o", out), "--duration S"),
        (("--tracker-driver", "sim", "--robot", "eye5dof", "-o", out), "--plane"),
        (("--tracker-driver", "sim", "--duration", "1", "--plane", "xz", "-o", out), "--plane"),
        (
            ("--tracker-driver", "ndi", "--duration", "1", "--robot-driver", "x", "-o", out),
            "--robot",
        ),
        ((*sim, "--robot-driver", "pybullet", "--perturb", "d5=1", "-o", out), "sim robot"),
        (
            ("--tracker-driver", "ndi", "--robot", "eye5dof", "--plane", "xz", "-o", out),
            "--robot-driver NAME",
        ),
        ((*sim, "--frames", "3", "-o", out), "--camera-driver"),
        (("--camera-driver", "opencv", "--frames", "3", "--tool", "t.yaml", "-o", out), "--tool"),
        (("--frames", "3", "-o", out), "--tracker-driver"),
        ((*sim, "--tracker-option", "noise_mm=-1", "-o", out), "noise_mm"),
    ]
    for argv, match in cases:
        _refused(cli, tmp_path, *argv, match=match)


def test_a_tracker_without_a_tool_or_a_recording_is_refused(cli, tmp_path):
    """A tracker that knows no true tool needs --tool; a missing recording is named."""
    _record(cli, tmp_path, "--plane", "xz")
    for source, match in (("poses.csv", "give --tool tool.yaml"), ("none.csv", "not found")):
        _refused(
            cli, tmp_path, "--tracker-driver", "recorded", "--tracker-option",
            f"source={tmp_path / source}", "--duration", "1", "-o", tmp_path / "p.csv",
            match=match,
        )  # fmt: skip
