"""A bag is read from regular files only, within a size limit, checked before any is opened:
a FIFO given as a bag used to block ``rcmcal evaluate`` forever, a device to feed it without end."""

from __future__ import annotations

import contextlib
import os
import signal
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.ros.conftest import PIXEL_SIZE_MM

pytest.importorskip("rosbags")

LIMIT_S = 5


@contextlib.contextmanager
def within(seconds: int) -> Iterator[None]:
    """Fail (instead of hanging) when the block is still running after ``seconds``."""

    def fail(*_args: object) -> None:
        raise TimeoutError(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, fail)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def _link(path: Path, target: str) -> Path:
    path.symlink_to(target)
    return path


def _folder(path: Path) -> Path:
    path.mkdir()
    return path


def _folder_with_fifo_metadata(path: Path) -> Path:
    path.mkdir()
    os.mkfifo(path / "metadata.yaml")
    return path


def _folder_naming_a_device(path: Path) -> Path:
    path.mkdir()
    (path / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  relative_file_paths: [/dev/zero]\n"
    )
    return path


def _folder_with_fifo_storage(path: Path) -> Path:
    path.mkdir()
    (path / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    os.mkfifo(path / "bag_0.mcap")
    return path


CASES = {
    "fifo .bag": (lambda p: _fifo(p / "x.bag"), "is a FIFO"),
    "fifo .mcap": (lambda p: _fifo(p / "x.mcap"), "is a FIFO"),
    "/dev/zero as .mcap": (lambda p: _link(p / "zero.mcap", "/dev/zero"), "character device"),
    "/dev/zero": (lambda p: Path("/dev/zero"), "not a bag"),
    "directory .bag": (lambda p: _folder(p / "x.bag"), "is not a bag"),
    "fifo metadata.yaml": (lambda p: _folder_with_fifo_metadata(p / "b"), "is not a bag"),
    "metadata naming /dev/zero": (lambda p: _folder_naming_a_device(p / "b"), "/dev/zero"),
    "fifo storage file": (lambda p: _folder_with_fifo_storage(p / "b"), "bag_0.mcap is a FIFO"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_bag_that_is_no_regular_file_is_one_line(cli, tmp_path, case):
    make, message = CASES[case]
    bag = make(tmp_path)
    with within(LIMIT_S):
        result = cli("evaluate", bag, "--image-topic", "/x", "--pixel-size-mm", PIXEL_SIZE_MM,
                     "--needle-length-mm", "35")  # fmt: skip
    assert result.code == 2 and len(result.err_lines) == 1, result.err
    assert result.err.startswith("rcmcal: error: ") and result.out == ""
    assert message in result.err, result.err


def test_a_bag_over_the_size_limit_is_refused_before_it_is_opened(tmp_path, monkeypatch):
    from rcmcal.ros import bags

    bag = tmp_path / "big.mcap"
    with open(bag, "wb") as handle:
        handle.truncate(5 << 20)  # sparse: 5 MiB of nothing
    monkeypatch.setattr(bags, "MAX_BAG_BYTES", 4 << 20)
    with pytest.raises(bags.BagError, match=r"big.mcap is larger than 4 MiB: not a bag"):
        bags.Bag(bag)
