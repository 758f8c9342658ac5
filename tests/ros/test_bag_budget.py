"""A bag and a folder of the same frames give the same uncertainty budget, the hand-given
pixel size's component included (the folder's rule: counted only for a hand-given size)."""

from __future__ import annotations

import json

import pytest

from tests.ros.conftest import NEEDLE_LENGTH_MM, PIXEL_SIZE_MM

pytest.importorskip("rosbags")

from tests.ros.test_bags import TOPIC, _frames, write_mcap_ros2  # noqa: E402


def _budget(cli, source, *extra) -> dict:
    args = ["evaluate", source, "--pixel-size-mm", PIXEL_SIZE_MM]
    done = cli(*args, "--needle-length-mm", NEEDLE_LENGTH_MM, *extra, "--json")
    assert done.code == 0, done.err
    doc = json.loads(done.out)
    return {**doc["uncertainty"], "shoulder_to_rcm_mm": doc["shoulder_to_rcm_mm"]}


@pytest.mark.slow
def test_a_bag_counts_the_hand_given_pixel_size_as_the_folder_does(cli, tmp_path, maneuver_folder):
    bag = tmp_path / "maneuver.mcap"
    write_mcap_ros2(bag, _frames(maneuver_folder))
    folder = _budget(cli, maneuver_folder, "--pixel-size-std-pct", "2")
    from_bag = _budget(cli, bag, "--image-topic", TOPIC, "--pixel-size-std-pct", "2")
    assert set(from_bag["components"]) == set(folder["components"])
    for name, c in folder["components"].items():
        assert from_bag["components"][name]["mm"] == pytest.approx(c["mm"], rel=1e-9), name
        assert from_bag["components"][name]["deg"] == pytest.approx(c["deg"], abs=1e-12)
    assert from_bag["U_mm"] == pytest.approx(folder["U_mm"], rel=1e-9)
    pixel = from_bag["components"]["pixel_size"]["mm"]
    assert pixel == pytest.approx(0.02 * abs(from_bag["shoulder_to_rcm_mm"]))
