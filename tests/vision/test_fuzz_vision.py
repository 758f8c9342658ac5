"""Fuzz the vision edges through the CLI, in this process: malformed images, camera files, numbers.

Every case must give exit 2, exactly one line on stderr (no traceback, no libpng/libjpeg/OpenCV
or NumPy warnings: stderr is captured at the file-descriptor level, where C libraries write),
nothing on stdout, and no file written.
"""

from __future__ import annotations

import json
import struct
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from rcmcal.cli.main import main
from tests.conftest import CliResult


@pytest.fixture()
def cli(capfd):
    """The shared runner (tests/conftest.py), capturing at the descriptor level."""

    def run(*argv: str) -> CliResult:
        capfd.readouterr()
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 2
        out, err = capfd.readouterr()
        return CliResult(code, out, err)

    return run


def _assert_one_line(r: CliResult, folder: Path | None = None, before: set | None = None) -> None:
    assert r.code == 2, (r.code, r.err)
    assert len(r.err_lines) == 1, r.err
    assert "Traceback" not in r.err and "Warning" not in r.err, r.err
    assert r.out == ""
    if folder is not None:
        assert set(folder.iterdir()) == before, "a file was written"


# ---- images -------------------------------------------------------------------------------------


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def _png_header_only(w: int, h: int) -> bytes:
    ihdr = struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)
    body = _png_chunk(b"IDAT", zlib.compress(b"\0" * 1000))
    return b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", ihdr) + body + _png_chunk(b"IEND", b"")


def _encoded(ext: str, shape=(48, 64), dtype=np.uint8) -> bytes:
    rng = np.random.default_rng(0)
    top = 65535 if dtype == np.uint16 else 255
    img = rng.integers(0, top, shape).astype(dtype)
    ok, buf = cv2.imencode(ext, img)
    assert ok
    return buf.tobytes()


def _jpeg_with_size(w: int, h: int) -> bytes:
    data = bytearray(_encoded(".jpg"))
    i = data.find(b"\xff\xc0")  # SOF0: length(2) precision(1) height(2) width(2)
    assert i > 0
    data[i + 5 : i + 9] = struct.pack(">HH", h, w)
    return bytes(data)


def _bmp_with_size(w: int, h: int) -> bytes:
    data = bytearray(_encoded(".bmp"))
    data[18:26] = struct.pack("<ii", w, h)
    return bytes(data)


def _float_tiff(value: float) -> bytes:
    ok, buf = cv2.imencode(".tiff", np.full((40, 40), value, np.float32))
    assert ok
    return buf.tobytes()


PNG, JPG = _encoded(".png"), _encoded(".jpg")
BAD_IMAGES = {
    "zero-bytes.png": b"",
    "zero-bytes.jpg": b"",
    "text-renamed.png": b"this is not an image\n" * 20,
    "text-renamed.jpg": b"<html>not a jpeg</html>",
    "png-signature-only.png": PNG[:8],
    "png-cut-in-ihdr.png": PNG[:20],
    "png-cut-after-ihdr.png": PNG[:33],
    "png-cut-in-idat.png": PNG[: len(PNG) // 2],
    "png-no-iend.png": PNG[:-12],
    "png-bad-crc.png": PNG[:29] + bytes([PNG[29] ^ 0xFF]) + PNG[30:],
    "jpeg-soi-only.jpg": JPG[:2],
    "jpeg-cut-in-header.jpg": JPG[:100],
    "jpeg-cut-in-scan.jpg": JPG[: len(JPG) // 2],
    "jpeg-no-eoi.jpg": JPG[:-2],
    "jpeg-garbage-scan.jpg": JPG[:400] + bytes(range(256)) * 4,
    "random-bytes.png": np.random.default_rng(1).integers(0, 256, 4096, dtype=np.uint8).tobytes(),
    "one-pixel.png": _encoded(".png", (1, 1)),
    "one-pixel.jpg": _encoded(".jpg", (1, 1)),
    "two-by-two-16bit.png": _encoded(".png", (2, 2), np.uint16),
    "huge-header.png": _png_header_only(30000, 30000),
    "huge-header-wide.png": _png_header_only(200000, 400),
    "huge-header.jpg": _jpeg_with_size(30000, 30000),
    "huge-header.bmp": _bmp_with_size(30000, 30000),
    "noise-no-needle.png": _encoded(".png", (120, 160)),
    "nan-float.tiff": _float_tiff(float("nan")),
    "inf-float.tiff": _float_tiff(float("inf")),
}


@pytest.mark.parametrize("name", sorted(BAD_IMAGES))
def test_bad_image_evaluate(cli, tmp_path, name):
    folder = tmp_path / "frames"
    folder.mkdir()
    (folder / name).write_bytes(BAD_IMAGES[name])
    before = set(folder.iterdir())
    r = cli("evaluate", folder, "--pixel-size-mm", "0.016", "--needle-length-mm", "35")
    _assert_one_line(r, folder, before)


@pytest.mark.parametrize("name", sorted(BAD_IMAGES))
def test_bad_image_camera_calibrate(cli, tmp_path, name):
    path = tmp_path / name
    path.write_bytes(BAD_IMAGES[name])
    before = set(tmp_path.iterdir())
    r = cli("camera-calibrate", path, path, path, "-o", tmp_path / "cam.yaml")
    _assert_one_line(r, tmp_path, before)


def test_huge_header_is_not_decoded(tmp_path):
    """The size comes from the header: a 30000 x 30000 PNG is refused before decoding."""
    from rcmcal.vision.frames import VisionInputError, read_frame

    p = tmp_path / "huge.png"
    p.write_bytes(_png_header_only(30000, 30000))
    with pytest.raises(VisionInputError, match="too large|larger than"):
        read_frame(p)
    p.write_bytes(_png_header_only(9000, 9000))  # below Pillow's own bomb limit, above ours
    with pytest.raises(VisionInputError, match="9000 x 9000"):
        read_frame(p)


# ---- camera files ---------------------------------------------------------------------------------

GOOD = {
    "image_width": 640,
    "image_height": 480,
    "camera_matrix": {"rows": 3, "cols": 3, "data": [800, 0, 320, 0, 800, 240, 0, 0, 1]},
    "distortion_coefficients": {"rows": 1, "cols": 5, "data": [0, 0, 0, 0, 0]},
    "plane_rvec": {"rows": 3, "cols": 1, "data": [0, 0, 0]},
    "plane_tvec": {"rows": 3, "cols": 1, "data": [0, 0, 0.15]},
}


def _with(**changes) -> dict:
    doc = json.loads(json.dumps(GOOD))
    for key, value in changes.items():
        if value is _DROP:
            doc.pop(key)
        else:
            doc[key] = value
    return doc


_DROP = object()


def _mat(*data, rows=None, cols=None) -> dict:
    return {"rows": rows or 1, "cols": cols or len(data), "data": list(data)}


BAD_CAMERA_DOCS = {
    "width-string": _with(image_width="640"),
    "width-bool": _with(image_width=True),
    "width-float": _with(image_width=640.5),
    "width-negative": _with(image_width=-1),
    "width-zero": _with(image_width=0),
    "width-huge": _with(image_width=10**9),
    "height-missing": _with(image_height=_DROP),
    "K-missing": _with(camera_matrix=_DROP),
    "K-string": _with(camera_matrix="eye"),
    "K-2x2": _with(camera_matrix=_mat(1, 0, 0, 1, rows=2, cols=2)),
    "K-10-values": _with(camera_matrix=_mat(*range(10))),
    "K-rows-mismatch": _with(camera_matrix={"rows": 3, "cols": 3, "data": [1, 2, 3]}),
    "K-rows-string": _with(camera_matrix={"rows": "3", "cols": 3, "data": [0] * 9}),
    "K-no-data": _with(camera_matrix={"rows": 3, "cols": 3}),
    "K-strings": _with(camera_matrix=_mat(*(["a"] * 9), rows=3, cols=3)),
    "K-bools": _with(camera_matrix=_mat(*([True] * 9), rows=3, cols=3)),
    "K-zero-focal": _with(camera_matrix=_mat(0, 0, 320, 0, 800, 240, 0, 0, 1, rows=3, cols=3)),
    "K-negative-focal": _with(
        camera_matrix=_mat(-800, 0, 320, 0, 800, 240, 0, 0, 1, rows=3, cols=3)
    ),
    "K-huge-focal": _with(camera_matrix=_mat(1e12, 0, 320, 0, 1e12, 240, 0, 0, 1, rows=3, cols=3)),
    "K-not-triangular": _with(
        camera_matrix=_mat(800, 0, 320, 5, 800, 240, 0, 0, 1, rows=3, cols=3)
    ),
    "K-last-2": _with(camera_matrix=_mat(800, 0, 320, 0, 800, 240, 0, 0, 2, rows=3, cols=3)),
    "K-centre-far": _with(camera_matrix=_mat(800, 0, 1e6, 0, 800, 240, 0, 0, 1, rows=3, cols=3)),
    "dist-3-values": _with(distortion_coefficients=_mat(0.1, 0.0, 0.0)),
    "dist-6-values": _with(distortion_coefficients=_mat(*[0.0] * 6)),
    "dist-k1-1e6": _with(distortion_coefficients=_mat(1e6, 0, 0, 0, 0)),
    "dist-k1-minus-1e3": _with(distortion_coefficients=_mat(-1e3, 0, 0, 0, 0)),
    "dist-k1-minus-5": _with(distortion_coefficients=_mat(-5.0, 0, 0, 0, 0)),
    "dist-tangential-huge": _with(distortion_coefficients=_mat(0, 0, 50.0, -50.0, 0)),
    "dist-string": _with(distortion_coefficients="none"),
    "dist-bool": _with(distortion_coefficients=_mat(True, 0, 0, 0, 0)),
    "dist-model-fisheye": _with(distortion_model="equidistant"),
    "rvec-2-values": _with(plane_rvec=_mat(0, 0)),
    "rvec-huge": _with(plane_rvec=_mat(100.0, 0, 0)),
    "rvec-without-tvec": _with(plane_tvec=_DROP),
    "tvec-behind": _with(plane_tvec=_mat(0, 0, -0.15)),
    "tvec-zero": _with(plane_tvec=_mat(0, 0, 0)),
    "tvec-edge-on": _with(plane_rvec=_mat(np.pi / 2, 0, 0)),
    "rms-negative": _with(rms_px=-1.0),
    "rms-string": _with(rms_px="small"),
    "legacy-version-2": {"format_version": 2, "image_width": 640},
    "legacy-pixel-negative": {
        "format_version": 1,
        "image_width": 640,
        "image_height": 480,
        "camera_matrix": [[800, 0, 320], [0, 800, 240], [0, 0, 1]],
        "pixel_size_mm": -0.016,
    },
    "legacy-pixel-bool": {
        "format_version": 1,
        "image_width": 640,
        "image_height": 480,
        "camera_matrix": [[800, 0, 320], [0, 800, 240], [0, 0, 1]],
        "pixel_size_mm": True,
    },
    "legacy-no-pixel": {
        "format_version": 1,
        "image_width": 640,
        "image_height": 480,
        "camera_matrix": [[800, 0, 320], [0, 800, 240], [0, 0, 1]],
    },
}

BAD_CAMERA_TEXTS = {
    "empty": "",
    "list": "- 1\n- 2\n",
    "scalar": "42\n",
    "invalid-yaml": "camera_matrix: [1, 2\n",
    "nan-focal": "image_width: 640\nimage_height: 480\ncamera_matrix: "
    "{rows: 3, cols: 3, data: [.nan, 0, 320, 0, 800, 240, 0, 0, 1]}\n",
    "inf-dist": "image_width: 640\nimage_height: 480\ncamera_matrix: "
    "{rows: 3, cols: 3, data: [800, 0, 320, 0, 800, 240, 0, 0, 1]}\n"
    "distortion_coefficients: {rows: 1, cols: 5, data: [.inf, 0, 0, 0, 0]}\n",
    "python-object": "!!python/object/apply:os.system ['echo hacked']\n",
    "opencv-matrix-short": "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
    "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0. ]\n",
    "alias-bomb": "a: &a [1,1,1,1,1,1,1,1,1]\nb: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]\n"
    "c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]\nd: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]\n"
    "image_width: 640\nimage_height: 480\ncamera_matrix: [*d, *d, *d]\n",
    "deep-nesting": "camera_matrix: " + "[" * 5000 + "]" * 5000 + "\n",
}

BAD_CAMERA_BYTES = {
    "binary-random": np.random.default_rng(2).integers(0, 256, 2048, dtype=np.uint8).tobytes(),
    "binary-png": PNG,
    "nul-bytes": b"image_width: 640\x00\x00\n",
    "latin1": "image_width: 640 # caf\xe9\n".encode("latin-1"),
    "two-megabytes": b"# " + b"x" * (2 << 20) + b"\n",
}


def _camera_case(tmp_path: Path, cli, content: bytes) -> None:
    import yaml

    frames = tmp_path / "frames"
    frames.mkdir()
    cv2.imwrite(str(frames / "frame_0000.png"), np.full((480, 640), 200, np.uint8))
    cam = tmp_path / "cam.yaml"
    cam.write_bytes(content)
    before = set(tmp_path.iterdir())
    r = cli("evaluate", frames, "--camera", cam, "--needle-length-mm", "35")
    _assert_one_line(r, tmp_path, before)
    assert "hacked" not in r.out + r.err
    assert yaml  # the file names the problem: checked per case below


@pytest.mark.parametrize("name", sorted(BAD_CAMERA_DOCS))
def test_bad_camera_doc(cli, tmp_path, name):
    import yaml

    _camera_case(tmp_path, cli, yaml.safe_dump(BAD_CAMERA_DOCS[name]).encode())
    # the message names the file
    r = cli(
        "evaluate",
        tmp_path / "frames",
        "--camera",
        tmp_path / "cam.yaml",
        "--needle-length-mm",
        "35",
    )
    assert "cam.yaml" in r.err


@pytest.mark.parametrize("name", sorted(BAD_CAMERA_TEXTS))
def test_bad_camera_text(cli, tmp_path, name):
    _camera_case(tmp_path, cli, BAD_CAMERA_TEXTS[name].encode())


@pytest.mark.parametrize("name", sorted(BAD_CAMERA_BYTES))
def test_bad_camera_bytes(cli, tmp_path, name):
    _camera_case(tmp_path, cli, BAD_CAMERA_BYTES[name])


def test_good_camera_doc_is_accepted(tmp_path):
    """The fuzz cases above are mutations of a file that loads."""
    import yaml

    from rcmcal.vision.camera_files import load_camera_model

    p = tmp_path / "cam.yaml"
    p.write_text(yaml.safe_dump(GOOD))
    model = load_camera_model(p)
    assert model.has_plane and model.nominal_pixel_size_mm() == pytest.approx(0.15 / 800 * 1e3)


# ---- numbers ----------------------------------------------------------------------------------------

EVALUATE_NUMBERS = [
    ("--pixel-size-mm", v) for v in ("nan", "inf", "-inf", "-1", "0", "abc", "1e400", "")
] + [("--needle-length-mm", v) for v in ("nan", "inf", "-1", "0", "x", "-0")]

CALIBRATE_NUMBERS = [("--square-mm", v) for v in ("nan", "inf", "-1", "0", "one")] + [
    ("--pattern", v)
    for v in (
        "100000x100000",
        "201x7",
        "9x100000",
        "0x0",
        "1x5",
        "abc",
        "9x",
        "-3x7",
        "9x7x3",
        "9.5x7",
        "1e3x7",
        "",
        "x",
    )
]


@pytest.mark.parametrize("flag, value", EVALUATE_NUMBERS)
def test_bad_evaluate_numbers(cli, tmp_path, flag, value):
    frames = tmp_path / "frames"
    frames.mkdir()
    cv2.imwrite(str(frames / "frame_0000.png"), np.full((48, 64), 200, np.uint8))
    args = {"--pixel-size-mm": "0.016", "--needle-length-mm": "35", flag: value}
    argv = [x for k, v in args.items() for x in (k, v)]
    before = set(tmp_path.iterdir())
    _assert_one_line(cli("evaluate", frames, *argv), tmp_path, before)


@pytest.mark.parametrize("flag, value", CALIBRATE_NUMBERS)
def test_bad_calibrate_numbers(cli, tmp_path, flag, value):
    img = tmp_path / "board.png"
    cv2.imwrite(str(img), np.full((48, 64), 200, np.uint8))
    before = set(tmp_path.iterdir())
    r = cli("camera-calibrate", img, img, img, flag, value, "-o", tmp_path / "cam.yaml")
    _assert_one_line(r, tmp_path, before)
    if flag == "--pattern" and value and "x" in value:
        assert "pattern" in r.err


def test_output_onto_an_input_is_refused(cli, tmp_path):
    img = tmp_path / "board.png"
    cv2.imwrite(str(img), np.full((48, 64), 200, np.uint8))
    data = img.read_bytes()
    r = cli("camera-calibrate", img, img, img, "-o", img)
    _assert_one_line(r)
    assert img.read_bytes() == data


def test_output_into_a_directory_is_refused(cli, tmp_path):
    img = tmp_path / "board.png"
    cv2.imwrite(str(img), np.full((48, 64), 200, np.uint8))
    before = set(tmp_path.iterdir())
    _assert_one_line(cli("camera-calibrate", img, "-o", tmp_path), tmp_path, before)


def fuzz_counts() -> dict:
    """Cases per category (for the record; printed by ``python -m tests.vision.test_fuzz_vision``)."""
    return {
        "images (evaluate)": len(BAD_IMAGES),
        "images (camera-calibrate)": len(BAD_IMAGES),
        "camera files": len(BAD_CAMERA_DOCS) + len(BAD_CAMERA_TEXTS) + len(BAD_CAMERA_BYTES),
        "numbers": len(EVALUATE_NUMBERS) + len(CALIBRATE_NUMBERS),
        "outputs": 2,
    }


if __name__ == "__main__":
    print(json.dumps(fuzz_counts()))


def test_evaluate_json_is_strict(cli, tmp_path, monkeypatch):
    """Non-finite diagnostics (no tip found, a degenerate bootstrap) print as null, not NaN."""
    import rcmcal.vision.evaluate as ev

    def fake(*args, **kwargs):
        return {
            "frames": 3,
            "frames_used": 3,
            "rcm_to_tip_mm": 20.0,
            "deviation_deg": 0.1,
            "rcm_px": [1.0, 2.0],
            "rcm_to_tip_std_mm": float("nan"),
            "deviation_std_deg": float("inf"),
            "needle_length_measured_mm": float("nan"),
            "warnings": [],
            "scale": "pixel_size",
        }

    monkeypatch.setattr(ev, "evaluate_folder", fake)
    (tmp_path / "f").mkdir()
    r = cli(
        "evaluate", tmp_path / "f", "--pixel-size-mm", "0.016", "--needle-length-mm", "35", "--json"
    )
    assert r.code == 0, r.err

    def refuse(name):
        raise AssertionError(f"{name} in --json output")

    doc = json.loads(r.out, parse_constant=refuse)
    assert doc["rcm_to_tip_std_mm"] is None and doc["needle_length_measured_mm"] is None
