"""Provenance on the other commands' outputs: ``protocol``, ``update`` (its URDF too) and
``evaluate`` (simulated frames say so)."""

from __future__ import annotations

import json

import pytest

from rcmcal.history.provenance import from_urdf


@pytest.fixture(scope="module")
def protocol_run(tmp_path_factory):
    from tests.history.test_cli import _run

    folder = tmp_path_factory.mktemp("protocol")
    code, out, err = _run("protocol", "eye5dof", "-o", folder / "p.yaml", "--json")
    assert code == 0, err
    return folder, json.loads(out)


def test_the_protocol_names_its_description(protocol_run):
    _, doc = protocol_run
    prov = doc["provenance"]
    assert prov["mode"] == "simulation" and prov["command"].startswith("rcmcal protocol eye5dof")
    assert prov["checksums"]["description"]["path"].endswith("eye5dof.urdf")


def test_the_updated_urdf_names_its_protocol_and_measurements(protocol_run, cli, tmp_path):
    folder, _ = protocol_run
    measured = tmp_path / "m.json"
    measured.write_text(json.dumps({"xz": {"rcm_to_tip_mm": 21.0, "deviation_deg": 0.0},
                                    "xy": {"rcm_to_tip_mm": 21.0, "deviation_deg": 0.0}}))  # fmt: skip
    out = tmp_path / "next.urdf"
    done = cli(
        "update", "--protocol", folder / "p.yaml", "--measured", measured, "-o", out, "--json"
    )
    assert done.code == 0, done.err
    doc = json.loads(done.out)
    assert from_urdf(out.read_text()) == doc["provenance"]
    sums = doc["provenance"]["checksums"]
    assert sums["protocol"]["path"] == str(folder / "p.yaml")
    assert [i["path"] for i in sums["inputs"]] == [str(measured)]


@pytest.mark.slow
def test_evaluating_simulated_frames_says_simulation(cli, tmp_path):
    frames = tmp_path / "frames"
    small = ["--frames", "41", "--width", "400", "--height", "300", "--pixel-size-mm", "0.2"]
    assert cli("simulate", "eye5dof", "--plane", "xz", *small, "-o", frames).code == 0
    done = cli("evaluate", frames, "--pixel-size-mm", "0.2", "--needle-length-mm", "35", "--json")
    assert done.code == 0, done.err
    prov = json.loads(done.out)["provenance"]
    assert prov["mode"] == "simulation"
    assert prov["checksums"]["inputs"][0]["path"] == str(frames)
