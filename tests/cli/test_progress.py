"""One progress module for every slow command: tqdm bars on a terminal, quiet otherwise."""

from __future__ import annotations

import argparse
import io

from rcmcal.cli.progress import Progress


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_bar_counts_frames_with_rate_and_time_left_on_a_terminal():
    stream = _Terminal()
    progress = Progress.of(argparse.Namespace(json=False), stream)
    tick = progress.counter("rendering")
    for done in range(1, 11):
        tick(done, 10)
    text = stream.getvalue()
    assert "rendering" in text and "10/10" in text and "frames/s" in text


def test_a_counter_without_total_and_a_note():
    stream = _Terminal()
    progress = Progress(bars=True, stream=stream)
    tick = progress.counter("frames measured")
    tick(3, None, "plane xz")
    progress.close()
    assert "frames measured: 3" in stream.getvalue() and "plane xz" in stream.getvalue()


def test_a_line_closes_the_bar_and_the_next_ticks_start_a_new_one():
    stream = _Terminal()
    progress = Progress(bars=True, stream=stream)
    tick = progress.counter("frames measured")
    tick(5, None)
    progress.line("plane xz maneuver 1: position error +0.8 mm")
    tick(1, None)
    progress.close()
    text = stream.getvalue()
    assert "plane xz maneuver 1: position error +0.8 mm\n" in text
    assert text.count("frames measured: ") >= 2


def test_quiet_under_json_and_off_a_terminal():
    for args, stream in (
        (argparse.Namespace(json=True), _Terminal()),
        (argparse.Namespace(), io.StringIO()),
    ):
        progress = Progress.of(args, stream)
        progress.counter("recording")(1, 2)
        progress.close()
        assert stream.getvalue() == ""
    json_lines = _Terminal()
    Progress.of(argparse.Namespace(json=True), json_lines).line("calibrating ...")
    plain = io.StringIO()
    Progress.of(argparse.Namespace(), plain).line("calibrating ...")
    assert json_lines.getvalue() == "" and plain.getvalue() == "calibrating ...\n"


def test_the_hand_written_bars_are_gone():
    import importlib.util

    for name in ("rcmcal.study.progress", "rcmcal.unet.progress"):
        assert importlib.util.find_spec(name) is None
