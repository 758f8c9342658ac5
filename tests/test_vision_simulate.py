"""``rcmcal simulate`` -> ``rcmcal evaluate``: frames of a perturbed robot, truth from geometry."""

from __future__ import annotations

import json

import pytest

from rcmcal.cli import main


@pytest.mark.parametrize(
    "plane, perturb",
    [("xz", "d5=2,o2=1")],
)
def test_simulate_then_evaluate(tmp_path, capsys, plane, perturb):
    out = tmp_path / plane
    args = [
        "simulate",
        "eye5dof",
        "--plane",
        plane,
        "--perturb",
        perturb,
        "--frames",
        "41",
        "--width",
        "1006",
        "--height",
        "759",
        "--pixel-size-mm",
        "0.064",
        "-o",
        str(out),
        "--json",
    ]
    assert main(args) == 0
    truth = json.loads(capsys.readouterr().out)
    assert json.loads((out / "truth.json").read_text())["rcm_to_tip_mm"] == truth["rcm_to_tip_mm"]
    assert {
        "plane",
        "pixel_size_mm",
        "needle_length_mm",
        "rcm_to_tip_mm",
        "deviation_deg",
        "perturbation",
    } <= set(truth)
    assert len(list(out.glob("frame_*.png"))) == 41
    assert (
        main(
            ["evaluate", str(out), "--pixel-size-mm", "0.064", "--needle-length-mm", "35", "--json"]
        )
        == 0
    )
    res = json.loads(capsys.readouterr().out)
    assert res["frames_used"] == 41
    assert abs(res["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"]) < 0.05
    assert abs(res["deviation_deg"] - truth["deviation_deg"]) < 0.1


def test_simulate_bad_plane(tmp_path, capsys):
    assert main(["simulate", "eye5dof", "--plane", "yz", "-o", str(tmp_path / "x")]) == 2
    assert "unknown plane" in capsys.readouterr().err
