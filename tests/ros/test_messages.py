"""Image encodings and CameraInfo (REP 104) as rcmcal reads them."""

from __future__ import annotations

import base64

import cv2
import numpy as np
import pytest

from rcmcal.ros.camera_info import camera_model_from_info
from rcmcal.ros.images import RosMessageError, decode_compressed, decode_raw_image, image_fields

K = [800.0, 0, 320, 0, 800.0, 240, 0, 0, 1]
BGR = np.random.default_rng(1).integers(0, 255, (48, 64, 3), dtype=np.uint8)


def _msg(image: np.ndarray, encoding: str, **extra) -> dict:
    image = np.ascontiguousarray(image)
    h, w = image.shape[:2]
    data = base64.b64encode(image.tobytes()).decode()
    step = image.strides[0]
    return {
        "height": h,
        "width": w,
        "encoding": encoding,
        "is_bigendian": 0,
        "step": step,
        "data": data,
        **extra,
    }


@pytest.mark.parametrize(
    "encoding, source",
    [
        ("bgr8", BGR),
        ("rgb8", BGR[:, :, ::-1]),
        ("mono8", BGR[:, :, 0]),
        ("bgra8", np.dstack([BGR, np.full(BGR.shape[:2], 255, np.uint8)])),
    ],
)
def test_colour_and_mono_encodings(encoding, source):
    expected = BGR[:, :, 0] if encoding == "mono8" else BGR
    assert np.array_equal(decode_raw_image(_msg(source, encoding), "t"), expected)


def test_mono16_big_endian_and_padded_rows():
    image = np.arange(48 * 64, dtype=np.uint16).reshape(48, 64) * 13
    padded = np.zeros((48, 80), np.dtype(">u2"))
    padded[:, :64] = image
    msg = _msg(padded, "mono16", is_bigendian=1)
    msg["width"] = 64
    assert np.array_equal(decode_raw_image(msg, "t"), image)


def test_bayer_is_demosaiced_as_cv_bridge_does():
    raw = BGR[:, :, 1].copy()
    got = decode_raw_image(_msg(raw, "bayer_rggb8"), "t")
    assert got.shape == (48, 64, 3)
    assert np.array_equal(got, cv2.cvtColor(raw, cv2.COLOR_BayerBG2BGR))


def test_round_trip_and_png():
    fields = image_fields(BGR)
    fields["data"] = fields["data"].tobytes()
    assert np.array_equal(decode_raw_image(fields, "t"), BGR)
    png = cv2.imencode(".png", BGR)[1].tobytes()
    assert np.array_equal(decode_compressed({"format": "png", "data": png}, "t"), BGR)


@pytest.mark.parametrize(
    "msg, message",
    [
        (_msg(BGR, "yuv422"), "image encoding 'yuv422' is not one rcmcal reads"),
        ({**_msg(BGR, "bgr8"), "height": 100}, "image data holds"),
    ],
)
def test_bad_images_are_one_line(msg, message):
    with pytest.raises(RosMessageError, match=message):
        decode_raw_image(msg, "/cam/image_raw")


def test_camera_info_rep104():
    d8 = [0.1, -0.05, 0.001, 0.002, 0.01, 0.05, -0.02, 0.003]
    info = {
        "width": 640,
        "height": 480,
        "distortion_model": "rational_polynomial",
        "d": d8,
        "k": K,
        "binning_x": 0,
        "binning_y": 0,
    }
    model = camera_model_from_info(info, "topic /ci", pixel_size_mm=0.05)
    assert model.dist.tolist() == d8 and model.K[0, 0] == 800 and model.pixel_size_mm == 0.05
    ros1 = {"width": 640, "height": 480, "distortion_model": "plumb_bob", "D": [0.0] * 5, "K": K}
    assert camera_model_from_info(ros1, "bag").dist.tolist() == [0.0] * 5
    for bad, message in [
        ({**info, "d": d8[:5]}, "rational_polynomial takes 8 distortion coefficients"),
        ({**info, "distortion_model": "equidistant"}, "is not plumb_bob or rational_polynomial"),
        ({**info, "binning_x": 2}, "binning or a region of interest"),
    ]:
        with pytest.raises(RosMessageError, match=message):
            camera_model_from_info(bad, "topic /ci")
