"""check_plugin checks every kind: rcmcal's own drivers and segmenter pass it, and each way a
driver or segmenter can break its contract is one named problem."""

from __future__ import annotations

import types

import numpy as np
import pytest
import rcmcal_plugins.opencv_segmenter
import rcmcal_plugins.sim_driver
import rcmcal_plugins.sim_tracker

from rcmcal.plugin import (
    CameraDriverSpec,
    PoseSeries,
    Segmentation,
    SegmenterSpec,
    TrackerDriverSpec,
    hookimpl,
)
from rcmcal.testing import ContractError, check_plugin, synthetic_frame

#: The sim camera at a small size: its cycle renders a few frames.
SMALL_CAMERA = {"camera driver sim": {"width": "320", "height": "240"}}


@pytest.mark.parametrize(
    "plugin, keys, options",
    [
        (rcmcal_plugins.sim_driver, {"robot driver sim", "camera driver sim"}, SMALL_CAMERA),
        (rcmcal_plugins.sim_tracker, {"tracker driver sim"}, None),
        (rcmcal_plugins.opencv_segmenter, {"segmenter opencv"}, None),
    ],
    ids=["sim-drivers", "sim-tracker", "opencv-segmenter"],
)
def test_the_builtin_drivers_and_segmenter_meet_their_contracts(plugin, keys, options):
    reports = check_plugin(plugin, options=options)
    assert set(reports) == keys
    for report in reports.values():
        assert report.ok and len(report.passed) >= 2, report.summary()
    assert not reports.get("segmenter opencv", reports[next(iter(keys))]).warnings


def _plugin(**hooks) -> types.SimpleNamespace:
    return types.SimpleNamespace(
        __name__="kit_broken", **{k: hookimpl(f) for k, f in hooks.items()}
    )


class _Tracker:
    matrices = np.tile(np.eye(4), (3, 1, 1))

    def open(self): ...
    def close(self): ...
    def start(self): ...
    def stop(self): ...

    def poses(self):
        return PoseSeries(self.matrices, np.zeros(len(self.matrices)), ("a", "b", "c"))


class _FlatTracker(_Tracker):
    matrices = np.zeros((3, 3, 3))


class _SkewedTracker(_Tracker):
    matrices = np.tile(np.diag([2.0, 1.0, 1.0, 1.0]), (3, 1, 1))  # a scale, not a rotation


class _FailingStart(_Tracker):
    def start(self):
        raise OSError("the tracker is unplugged")


@pytest.mark.parametrize(
    "factory, problem",
    [
        (_FlatTracker, "not (N, 4, 4)"),
        (_SkewedTracker, "not a rigid transform"),
        (_FailingStart, "start: OSError: the tracker is unplugged"),
        (lambda: 42, "not a tracker driver"),
    ],
)
def test_a_broken_tracker_is_one_named_problem(factory, problem):
    def rcmcal_tracker_drivers():
        return [TrackerDriverSpec("kit-tracker", "d", factory=factory)]

    plugin = _plugin(rcmcal_tracker_drivers=rcmcal_tracker_drivers)
    report = check_plugin(plugin, raise_on_failure=False)["tracker driver kit-tracker"]
    assert len(report.problems) == 1 and problem in report.problems[0], report.summary()
    with pytest.raises(ContractError, match="tracker driver kit-tracker: contract broken"):
        check_plugin(plugin)
    assert _Tracker().poses().matrices.shape == (3, 4, 4)  # the good one, for comparison


class _EndlessCamera:
    def open(self): ...
    def close(self): ...
    def start(self): ...
    def stop(self): ...

    def frames(self):
        while True:
            yield "not a frame"


@pytest.mark.parametrize(
    "segment, problem",
    [
        (lambda image: "masks", "not a Segmentation"),
        (lambda image: Segmentation(image, image), "2-D boolean arrays"),  # uint8, not bool
        (lambda image: 1 / 0, "ZeroDivisionError"),
    ],
)
def test_a_broken_segmenter_and_camera_are_named_problems(segment, problem):
    segmenter = type("Seg", (), {"segment": lambda self, image: segment(image)})

    def rcmcal_segmenters():
        return [SegmenterSpec("kit-seg", "d", factory=segmenter)]

    def rcmcal_camera_drivers():
        return [CameraDriverSpec("kit-cam", "d", factory=_EndlessCamera)]

    plugin = _plugin(
        rcmcal_segmenters=rcmcal_segmenters, rcmcal_camera_drivers=rcmcal_camera_drivers
    )
    reports = check_plugin(plugin, raise_on_failure=False)
    (seg_problem,) = reports["segmenter kit-seg"].problems
    assert problem in seg_problem
    (camera_problem,) = reports["camera driver kit-cam"].problems
    assert "not a Frame" in camera_problem


def test_the_synthetic_frame_shows_a_needle_below_a_hub():
    grey, colour = synthetic_frame(), synthetic_frame(colour=True)
    assert grey.shape == (240, 320) and colour.shape == (240, 320, 3) and grey.dtype == np.uint8
    column = grey[:, grey.shape[1] // 2]
    assert column[100] < column[10] and (grey[50] < 100).sum() > (grey[150] < 100).sum()
