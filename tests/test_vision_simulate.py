"""``rcmcal simulate`` -> ``rcmcal evaluate``: frames of a perturbed robot, truth from geometry;
and the output folder's safety (no mixed maneuvers, nothing deleted unasked, nothing partial)."""

from __future__ import annotations

import json

import pytest

SMALL = ["--frames", "41", "--width", "400", "--height", "300", "--pixel-size-mm", "0.2"]


@pytest.mark.parametrize(
    "plane, perturb",
    [("xz", "d5=2,o2=1")],
)
def test_simulate_then_evaluate(tmp_path, cli, plane, perturb):
    out = tmp_path / plane
    res = cli("simulate", "eye5dof", "--plane", plane, "--perturb", perturb,
              "--frames", "41", "--width", "1006", "--height", "759", "--pixel-size-mm", "0.064",
              "-o", out, "--json")  # fmt: skip
    assert res.code == 0, res.err
    truth = json.loads(res.out)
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
    assert [p.name for p in tmp_path.iterdir()] == [plane]  # no staging folder left
    res = cli("evaluate", out, "--pixel-size-mm", "0.064", "--needle-length-mm", "35", "--json")
    assert res.code == 0, res.err
    measured = json.loads(res.out)
    assert measured["frames_used"] == 41
    assert abs(measured["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"]) < 0.05
    assert abs(measured["deviation_deg"] - truth["deviation_deg"]) < 0.1


def test_simulate_bad_plane(tmp_path, cli):
    res = cli("simulate", "eye5dof", "--plane", "yz", "-o", tmp_path / "x")
    assert res.code == 2 and "unknown plane" in res.err and len(res.err_lines) == 1
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--seed", "-1"], "--seed"),
        (["--perturb", "d5=nan"], "d5=nan is not a finite number"),
        (["--perturb", "d5=inf"], "d5=inf is not a finite number"),
        (["--perturb", "d5=1e9"], "within +-100 mm"),
        (["--frames", "15"], "--frames"),
        (["--frames", "2.5"], "--frames"),
        (["--pixel-size-mm", "nan"], "--pixel-size-mm"),
        (["--width", "100000"], "--width"),
        (["--amplitude-deg", "-3"], "--amplitude-deg"),
    ],
)
def test_simulate_bad_numbers(tmp_path, cli, flags, message):
    res = cli("simulate", "eye5dof", "--plane", "xz", *SMALL, *flags, "-o", tmp_path / "x")
    assert res.code == 2 and message in res.err and len(res.err_lines) == 1, res.err
    assert list(tmp_path.iterdir()) == []


def test_simulate_refuses_a_folder_with_other_images(tmp_path, cli):
    out = tmp_path / "frames"
    out.mkdir()
    (out / "IMG_0001.jpg").write_bytes(b"not really")
    res = cli("simulate", "eye5dof", "--plane", "xz", *SMALL, "-o", out)
    assert res.code == 2 and len(res.err_lines) == 1 and "other images" in res.err
    assert [p.name for p in out.iterdir()] == ["IMG_0001.jpg"]


def test_simulate_never_deletes_frames_unasked(tmp_path, cli):
    out = tmp_path / "frames"
    assert cli("simulate", "eye5dof", "--plane", "xz", *SMALL, "-o", out).code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    res = cli("simulate", "eye5dof", "--plane", "xz", *SMALL, "--frames", "40", "-o", out)
    assert res.code == 2 and len(res.err_lines) == 1 and "--overwrite" in res.err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    res = cli("simulate", "eye5dof", "--plane", "xz", *SMALL, "--frames", "40", "--overwrite",
              "-o", out)  # fmt: skip
    assert res.code == 0, res.err
    assert len(list(out.glob("frame_*.png"))) == 40
    assert json.loads((out / "truth.json").read_text())["frames"] == 40


def test_simulate_onto_a_file_is_refused(tmp_path, cli):
    target = tmp_path / "frames"
    target.write_text("keep me")
    res = cli("simulate", "eye5dof", "--plane", "xz", *SMALL, "-o", target)
    assert res.code == 2 and len(res.err_lines) == 1 and "not a folder" in res.err
    assert target.read_text() == "keep me"


def test_a_disk_that_fills_mid_simulate_leaves_nothing(tmp_path, cli, monkeypatch):
    import cv2

    real, written = cv2.imwrite, []

    def full_disk(path, image, params=()):
        if len(written) >= 4:
            raise OSError(28, "No space left on device")
        written.append(path)
        return real(path, image, params)

    monkeypatch.setattr(cv2, "imwrite", full_disk)
    res = cli("simulate", "eye5dof", "--plane", "xz", *SMALL, "-o", tmp_path / "frames")
    assert res.code == 2 and len(res.err_lines) == 1 and "No space left" in res.err, res.err
    assert len(written) == 4 and list(tmp_path.iterdir()) == []
