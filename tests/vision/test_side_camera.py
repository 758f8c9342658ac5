"""Frame pairs of the two cameras (rcmcal.vision.side_camera): by time stamp within half a
frame interval, else by order as the loop pairs them."""

from __future__ import annotations

import json

import pytest

from rcmcal.vision.needle_offset import pair_indices
from rcmcal.vision.side_camera import SideCameraError, folder_stamps, match_frames


def test_time_stamps_pair_the_nearest_frame_and_leave_a_dropped_one_unmatched():
    plane = [0.0, 0.1, 0.2, 0.3, 0.4]
    side = [0.004, 0.104, 0.304, 0.404]  # the frame at 0.2 s was dropped by the side camera
    pairs, how, unmatched = match_frames(plane, side, 5, 4)
    assert how == "time_stamp" and unmatched == 1
    assert pairs == [(0, 0), (1, 1), (3, 2), (4, 3)]


def test_side_stamps_out_of_order_still_pair_by_time():
    pairs, _, _ = match_frames([0.0, 0.1, 0.2], [0.201, 0.001, 0.101], 3, 3)
    assert pairs == [(0, 1), (1, 2), (2, 0)]


def test_without_stamps_frames_pair_by_order_as_the_loop_does():
    pairs, how, unmatched = match_frames(None, [0.0, 0.1], 5, 3)
    assert how == "order" and unmatched == 0 and pairs == pair_indices(5, 3)


def test_frames_json_stamps(tmp_path):
    rows = [{"file": f"frame_{i:04d}.png", "host_time_s": 0.5 * i} for i in range(3)]
    (tmp_path / "frames.json").write_text(json.dumps({"frames": rows}))
    names = [r["file"] for r in rows]
    assert folder_stamps(tmp_path, names) == [0.0, 0.5, 1.0]
    assert folder_stamps(tmp_path, [*names, "frame_0009.png"]) is None  # one without a stamp
    assert folder_stamps(tmp_path / "none", names) is None
    (tmp_path / "frames.json").write_text("[1, 2")
    with pytest.raises(SideCameraError, match="frames.json"):
        folder_stamps(tmp_path, names)
