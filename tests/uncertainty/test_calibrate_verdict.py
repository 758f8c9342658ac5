"""``rcmcal calibrate``'s verdict end to end on the simulator (small frames; marked slow)."""

from __future__ import annotations

import json

import pytest

from rcmcal.analysis.analyzer import AnalysisSettings, analyse
from rcmcal.analysis.protocol import build_protocol
from rcmcal.analysis.protocol_io import dump_yaml

SMALL = ["--width", "1006", "--height", "759", "--pixel-size-mm", "0.064"]


@pytest.fixture(scope="module")
def protocol_file(tmp_path_factory, eye5dof):
    path = tmp_path_factory.mktemp("verdict") / "eye.yaml"
    path.write_text(
        dump_yaml(build_protocol(analyse(eye5dof, AnalysisSettings(samples_per_cycle=24))))
    )
    return path


def calibrate(cli, protocol_file, *argv):
    res = cli("calibrate", "eye5dof", "--protocol", protocol_file, *SMALL, *argv, "--json")
    return res, json.loads(res.out) if res.out.strip() else None


@pytest.mark.slow
def test_a_clear_pass_is_within_with_its_budget_and_repeats(cli, protocol_file, tmp_path):
    report = tmp_path / "r.html"
    res, doc = calibrate(
        cli, protocol_file, "--perturb", "d5=1.0", "--verify-repeats", "2", "--report", report
    )
    assert res.code == 0 and doc["verdict"] == "within" and doc["decision_rule"] == "guarded"
    for plane, final in doc["final"].items():
        u = final["uncertainty"]
        assert u["U_mm"] == pytest.approx(2 * u["u_mm"]) and 0 < u["U_mm"] < 0.5
        assert {"line_fit", "segmentation", "repeatability"} <= set(u["components"])
        assert len(doc["verification"][plane]["repeats"]) == 2
    assert len(doc["repeats"]) == 4 and all("uncertainty" in it for it in doc["iterations"])
    page = report.read_text()
    assert "Uncertainty and verdict" in page and "expanded U" in page and "Repeats" in page
    assert set(doc["prediction"]) == set(doc["final"]) and "Predicted before moving" in page


@pytest.mark.slow
def test_a_reading_near_the_tolerance_is_undecided_exit_3_unless_simple(cli, protocol_file):
    # no error to correct, a tolerance of 0.02 mm: the reading sits within U of it
    argv = ["--perturb", "d5=0", "--tolerance-mm", "0.01", "--tolerance-deg", "5"]
    res, doc = calibrate(cli, protocol_file, *argv)
    if doc["converged"]:
        assert res.code == 3 and doc["verdict"] == "undecided", doc["verdict_reason"]
        assert (
            "cannot tell" in doc["verdict_reason"]
            and "what would decide it" in doc["verdict_reason"]
        )
        res, doc = calibrate(cli, protocol_file, *argv, "--decision", "simple")
        assert res.code == 0 and doc["verdict"] == "within"
    else:  # the reading itself missed 0.01 mm: then the loop did not converge
        assert res.code == 1


@pytest.mark.slow
def test_an_unconverged_loop_writes_no_urdf_without_the_flag(cli, protocol_file, tmp_path):
    target = tmp_path / "cal.urdf"
    argv = ["--perturb", "o1=3", "--max-iterations", "1", "-o", target]
    res, doc = calibrate(cli, protocol_file, *argv)
    assert res.code == 1 and not doc["converged"] and not target.exists()
    assert doc["output_urdf"] is None and doc["output_urdf_withheld"] == str(target)


@pytest.mark.slow
def test_evaluate_prints_plus_minus_U_and_flags_a_weak_camera_file(cli, tmp_path):
    frames = tmp_path / "xz"
    argv = ["--frames", "40", "--width", "1006", "--height", "759", "--pixel-size-mm", "0.064"]
    done = cli("simulate", "eye5dof", "--plane", "xz", *argv, "--tilt-deg", "0.001,0", "-o", frames)
    assert done.code == 0, done.err
    weak = tmp_path / "weak.yaml"
    fx = 2343.75 * 0.015  # 1.5 % of the simulated focal length
    weak.write_text(
        (frames / "camera.yaml").read_text()
        + f"intrinsics_std:\n   fx: {fx}\n   fy: {fx}\n   cx: 1.0\n   cy: 1.0\n"
    )
    res = cli("evaluate", frames, "--camera", weak, "--needle-length-mm", "35", "--json")
    doc = json.loads(res.out)["uncertainty"]
    assert res.code == 0 and any("exceeds 1 %" in w for w in doc["weak"])
    # the plane pose, re-fitted to the plane image, takes up most of a focal error
    assert 0.005 < doc["components"]["camera_intrinsics"]["mm"] < 0.1  # under 1.5 % of ~15 mm
    text = cli("evaluate", frames, "--pixel-size-mm", "0.064", "--needle-length-mm", "35")
    assert "mm +- " in text.out and "pixel_size" in text.out and "expanded U (k = 2)" in text.out


@pytest.mark.slow
def test_at_coarse_pixels_the_prediction_and_the_budget_agree_and_cover_the_truth(cli, tmp_path):
    """640 x 480 px at 0.1 mm/px: the hub face is too small for rows clear of the blur; the
    banner's prediction and each verified reading's budget both carry the wider shoulder term,
    and the reading's U covers its true error (0.074 mm beyond a U of 0.020 before)."""
    coarse = ["--width", "640", "--height", "480", "--pixel-size-mm", "0.1"]
    res = cli("calibrate", "eye5dof", "--assembly-seed", "2", *coarse, "-o", tmp_path / "a.urdf",
              "--json")  # fmt: skip
    assert res.code == 0, res.err
    doc = json.loads(res.out)
    for plane, final in doc["final"].items():
        u, predicted = final["uncertainty"], doc["prediction"][plane]
        assert "small hub face" in u["components"]["segmentation"]["basis"]
        assert "small hub face" in predicted["components"]["segmentation"]["basis"]
        assert predicted["U_mm"] == pytest.approx(u["U_mm"], rel=0.25)
        true = doc["simulation"]["true_final"][plane]
        assert abs(final["position_error_mm"] - true["position_error_mm"]) <= u["U_mm"]
