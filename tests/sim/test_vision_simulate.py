"""``rcmcal simulate`` -> ``rcmcal evaluate``: frames of a perturbed robot, truth from geometry;
and the output folder's safety (no mixed maneuvers, nothing deleted unasked, nothing partial)."""

from __future__ import annotations

import json

import pytest

SMALL = ["--frames", "41", "--width", "400", "--height", "300", "--pixel-size-mm", "0.2"]


@pytest.mark.slow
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
        (["--noise-seed", "-1"], "--noise-seed"),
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


@pytest.mark.slow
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


@pytest.mark.slow
def test_a_tilted_distorted_pinhole_is_measured_through_its_camera_file(cli, tmp_path):
    """simulate writes the true camera file beside the frames; evaluate through it removes the
    perspective and lens errors that the single pixel size leaves."""
    import json

    out = tmp_path / "pinhole"
    result = cli("simulate", "eye5dof", "--plane", "xz", "--perturb", "d5=1", "--frames", "40",
                 "--width", "2000", "--height", "1500", "--pixel-size-mm", "0.032",
                 "--tilt-deg", "10,5", "--k1", "-0.05", "-o", out)  # fmt: skip
    assert result.code == 0, result.err
    truth = json.loads((out / "truth.json").read_text())
    assert truth["camera_file"] == "camera.yaml" and (out / "camera.yaml").is_file()
    errors = {}
    for name, scale in (("pixel", ["--pixel-size-mm", "0.032"]),
                        ("camera", ["--camera", out / "camera.yaml"])):  # fmt: skip
        r = cli("evaluate", out, *scale, "--needle-length-mm", "35", "--json")
        assert r.code == 0, r.err
        doc = json.loads(r.out)
        errors[name] = (doc["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"],
                        doc["deviation_deg"] - truth["deviation_deg"])  # fmt: skip
    assert abs(errors["camera"][0]) < 0.01 and abs(errors["camera"][1]) < 0.01
    assert abs(errors["pixel"][0]) > 0.05 or abs(errors["pixel"][1]) > 0.05


@pytest.mark.parametrize("flag, value, message", [
    ("--tilt-deg", "10", "AX,AY"), ("--tilt-deg", "90,0", "within"), ("--k1", "nan", "finite"),
    ("--working-distance-mm", "0", "greater than 0"),
])  # fmt: skip
def test_bad_lens_flags_are_one_line(cli, tmp_path, flag, value, message):
    out = tmp_path / "o"
    result = cli("simulate", "eye5dof", "--plane", "xz", flag, value, "-o", out)
    assert result.code == 2 and message in result.err and len(result.err_lines) == 1
    assert not out.exists()
