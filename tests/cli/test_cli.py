"""The CLI contract (SPEC.md): JSON listings, the trajectory CSV, bad input exits 2 cleanly."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from dataclasses import astuple

import pytest


def test_robots_json(cli):
    code, out, _ = astuple(cli("robots", "--json"))
    assert code == 0
    rows = {r["name"]: r for r in json.loads(out)}
    assert rows["eye5dof"]["dof"] == 5 and rows["vs060"]["dof"] == 6
    assert rows["eye5dof"]["tip_frame"] == "needle_tip"
    assert set(rows["vs060"]) >= {"name", "description", "plugin", "urdf", "dof", "tip_frame"}


def test_plugins_json(cli):
    code, out, _ = astuple(cli("plugins", "--json"))
    rows = {r["name"]: r for r in json.loads(out)}
    assert code == 0
    assert rows["vs060"]["distribution"] == "rcmcal"
    assert rows["vs060"]["hooks"] == ["rcmcal_robots"]


def test_trajectory_csv(tmp_path, cli):
    out_file = tmp_path / "traj.csv"
    code, _, err = astuple(cli("trajectory", "vs060", "--plane", "xz", "-o", str(out_file)))
    assert code == 0 and "wrote 121 samples" in err
    rows = list(csv.reader(out_file.open()))
    assert rows[0] == [
        "time_s",
        "angle_deg",
        "joint_1_rad",
        "joint_2_rad",
        "joint_3_rad",
        "joint_4_rad",
        "joint_5_rad",
        "joint_6_rad",
    ]
    assert len(rows) == 122
    angles = [float(r[1]) for r in rows[1:]]
    assert max(angles) == pytest.approx(6.0) and min(angles) == pytest.approx(-6.0)


def test_trajectory_of_a_urdf_path(cli):
    # a bare URDF: the tip frame is the end of the longest chain; at this home the needle
    # points along -x, so the derived planes are xz and xy
    code, out, _ = astuple(
        cli("trajectory", "robots/urdf/eye5dof.urdf", "--plane", "xy", "--home", "0,0,0,0,0")
    )
    assert code == 0
    assert out.splitlines()[0] == "time_s,angle_deg,x_m,y_m,z_m,theta2_rad,theta4_rad"


@pytest.mark.parametrize(
    "argv, message",
    [
        (["trajectory", "nope", "--plane", "xz"], "unknown robot 'nope'"),
        (["trajectory", "/no/such/robot.urdf", "--plane", "xz"], "not found"),
        (["trajectory", "eye5dof", "--plane", "yz"], "no plane 'yz'"),
        (["trajectory", "eye5dof", "--plane", "xz", "--amplitude-deg", "45"], "joint limits"),
        (["trajectory", "eye5dof", "--plane", "xz", "--tip-frame", "nope"], "frame 'nope'"),
        (["trajectory", "eye5dof", "--plane", "xz", "--home", "1,2"], "expected 5 values"),
        (["trajectory", "eye5dof", "--plane", "xz", "--home", "x=nan"], "--home: x must be finite"),
        (["trajectory", "eye5dof", "--plane", "xz", "--needle-axis", "up"], "--needle-axis: 'up'"),
        (["trajectory", "eye5dof", "--plane", "xz", "--needle-axis", "0,0,0"], "zero vector"),
        (["trajectory"], "required"),
    ],
)
def test_bad_input_exits_2_with_one_line(argv, message, cli):
    result = cli(*argv)
    assert result.code == 2
    assert message in result.err
    assert len(result.err_lines) == 1, result.err
    assert "Traceback" not in result.err


@pytest.mark.slow
@pytest.mark.parametrize(
    "content, message",
    [
        ("<robot", "malformed URDF"),
        ('<robot name="a"><link name="a"/></robot>', "no movable joints"),
    ],
)
def test_bad_urdf_file_through_the_cli(tmp_path, content, message):
    path = tmp_path / "bad.urdf"
    path.write_text(content)
    done = subprocess.run(
        [sys.executable, "-m", "rcmcal", "trajectory", str(path), "--plane", "xz"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2
    assert message in done.stderr and "Traceback" not in done.stderr


def test_too_few_joints(tmp_path, cli):
    path = tmp_path / "arm.urdf"
    path.write_text(
        '<robot name="a"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
        '<parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    code, _, err = astuple(cli("trajectory", str(path), "--plane", "xz"))
    assert code == 2 and "at least 5" in err


@pytest.mark.slow
def test_commands_do_not_import_torch():
    code = (
        "import sys, contextlib, io\n"
        "import rcmcal\n"
        "from rcmcal.cli.main import main\n"
        "for argv in (['robots'], ['plugins'], ['trajectory', 'eye5dof', '--plane', 'xz']):\n"
        "    with contextlib.redirect_stdout(io.StringIO()):\n"
        "        main(argv)\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


@pytest.mark.slow
def test_sigterm_ends_a_run_like_ctrl_c_and_leaves_nothing(tmp_path):
    import signal

    out = tmp_path / "calibrated.urdf"
    process = subprocess.Popen(
        [sys.executable, "-m", "rcmcal", "calibrate", "eye5dof", "-o", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    first = process.stderr.readline()  # the loop has started
    assert first.startswith("calibrating eye5dof"), first
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130
    assert err.strip().splitlines()[-1] == "rcmcal: interrupted"
    assert list(tmp_path.iterdir()) == []
