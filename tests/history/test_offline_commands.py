"""``pivot`` and ``camera-calibrate`` carry provenance and are recorded, labelled."""

from __future__ import annotations

import hashlib
import json

import cv2
import numpy as np
import pytest

from tests.tracking.synthetic import TIP_MM, pivot_poses, write_matrix_folder


def test_a_pivot_is_recorded_with_its_tool_and_provenance(cli, tmp_path):
    folder = write_matrix_folder(tmp_path / "pivot", pivot_poses(40, noise_mm=0.05))
    store = tmp_path / "h.sqlite"
    argv = ["--history", store, "--instrument-id", "needle-7", "--tracker-serial", "P9-123"]
    done = cli("pivot", folder, "--method", "ransac", "--seed", "4", *argv, "--json")
    assert done.code == 0, done.err
    doc = json.loads(done.out)
    prov = doc["provenance"]
    assert prov["mode"] == "hardware" and prov["seeds"] == {"seed": 4}
    assert (
        prov["command"].startswith("rcmcal pivot ") and "--tracker-serial P9-123" in prov["command"]
    )
    (inputs,) = prov["checksums"]["inputs"]
    assert inputs["path"] == str(folder) and len(inputs["sha256"]) == 64
    runs = json.loads(cli("history", "--history", store, "--json").out)["runs"]
    (run,) = runs
    assert run["kind"] == "pivot" and run["instrument_id"] == "needle-7" and run["verdict"] is None
    assert np.allclose(run["results"]["tool"]["tip_in_marker_mm"], TIP_MM, atol=0.1)
    assert run["devices"] == [
        {"role": "tracker", "driver": "pose files", "label": "pose files", "serial": "P9-123"}
    ]
    assert doc["history"] == {"store": str(store), "run_id": run["id"]}


def test_the_inputs_checksum_changes_with_a_file(tmp_path):
    from rcmcal.history.provenance import inputs_checksum

    folder = tmp_path / "poses"
    folder.mkdir()
    (folder / "a.txt").write_text("1")
    first = inputs_checksum([folder])[0]["sha256"]
    (folder / "a.txt").write_text("2")
    assert inputs_checksum([folder])[0]["sha256"] != first
    single = inputs_checksum([folder / "a.txt"])[0]["sha256"]
    assert single == hashlib.sha256(b"2").hexdigest()


@pytest.mark.slow
def test_a_camera_calibration_is_recorded_with_its_camera_serial(cli, tmp_path):
    from tests.vision.test_vision_camera import _boards

    _, images, _ = _boards(np.zeros(5), n=4, seed=3)
    paths = []
    for i, image in enumerate(images):
        paths.append(tmp_path / f"board_{i}.png")
        cv2.imwrite(str(paths[-1]), image)
    store = tmp_path / "h.sqlite"
    done = cli("camera-calibrate", *paths, "--history", store, "--camera-serial", "40012345",
               "--json")  # fmt: skip
    assert done.code == 0, done.err
    doc = json.loads(done.out)
    assert len(doc["provenance"]["checksums"]["inputs"]) == 4
    (run,) = json.loads(cli("history", "--history", store, "--json").out)["runs"]
    assert run["kind"] == "camera-calibrate" and run["devices"][0]["serial"] == "40012345"
    assert run["results"]["camera"]["rms_px"] == pytest.approx(doc["rms_px"])
