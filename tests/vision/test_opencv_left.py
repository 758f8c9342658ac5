"""OpenCV's own chessboard sample (13 views, 9 x 6 corners, 25 mm; Apache-2.0, vendored in
tests/data/opencv_left) against the calibration OpenCV published with it (issue 30)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

DATA = Path(__file__).resolve().parents[1] / "data" / "opencv_left"
IMAGES = sorted(DATA.glob("left[0-9][0-9].jpg"))
BOARD = "chessboard:9x6:25"
ENTRIES = {"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "cy": (1, 2)}


def _published() -> np.ndarray:
    fs = cv2.FileStorage(str(DATA / "left_intrinsics.yml"), cv2.FILE_STORAGE_READ)
    return fs.getNode("camera_matrix").mat()


def _calibrate(cli, *extra, images=IMAGES) -> dict:
    r = cli("camera-calibrate", *images, "--board", BOARD, *extra, "--json")
    assert r.code == 0, r.err
    return json.loads(r.out)


def test_the_default_model_is_valid_and_covers_the_published_centre(cli):
    """The k1-only model folds inside the frame: refused, and the choice falls back to a valid
    one; the published principal point lies within 3 reported sigma."""
    assert len(IMAGES) == 13
    doc = _calibrate(cli)
    k1 = next(c for c in doc["model_candidates"] if c["model"] == "k1")
    assert "not invertible over the frame" in k1["refused"]
    assert doc["lens_model"] not in ("k1", "pinhole")
    K, sd, published = np.array(doc["camera_matrix"]), doc["intrinsics_std"], _published()
    for key in ("cx", "cy"):
        i, j = ENTRIES[key]
        assert abs(K[i, j] - published[i, j]) <= 3 * sd[key], key
    shuffled = _calibrate(cli, images=IMAGES[7:] + IMAGES[:7][::-1])
    assert shuffled["lens_model"] == doc["lens_model"]
    np.testing.assert_allclose(shuffled["camera_matrix"], doc["camera_matrix"], atol=1e-9)


def test_opencv_settings_reproduce_the_published_calibration(cli):
    """OpenCV's settings (calibration.cpp: cornerSubPix winSize Size(11, 11), a 23 x 23 window;
    CALIB_FIX_ASPECT_RATIO; five coefficients): fx, fy within 0.5 %, cx, cy within 2 px, the RMS
    within 0.03 px of the published 0.393."""
    doc = _calibrate(cli, "--model", "opencv5", "--fix-aspect-ratio", "--subpix-window", "23")
    K, published = np.array(doc["camera_matrix"]), _published()
    assert doc["lens_model"] == "opencv5" and len(doc["dist_coeffs"]) == 5
    for key, (i, j) in ENTRIES.items():
        tolerance = 0.005 * published[i, j] if key.startswith("f") else 2.0
        assert abs(K[i, j] - published[i, j]) <= tolerance, (key, K[i, j], published[i, j])
    fs = cv2.FileStorage(str(DATA / "left_intrinsics.yml"), cv2.FILE_STORAGE_READ)
    assert abs(doc["rms_px"] - fs.getNode("avg_reprojection_error").real()) < 0.03
