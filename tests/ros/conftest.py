"""Fixtures of the ROS tests: one small simulated maneuver's frames, rendered once."""

from __future__ import annotations

from pathlib import Path

import pytest

#: A reduced camera: the tests stay fast, the needle stays in view.
WIDTH, HEIGHT, PIXEL_SIZE_MM = 640, 480, 0.1
NEEDLE_LENGTH_MM = 35.0


@pytest.fixture(scope="session")
def maneuver_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``frame_0000.png ...`` of one eye5dof maneuver in plane xz at 640 x 480 px."""
    from rcmcal.cli.main import main

    out = tmp_path_factory.mktemp("frames") / "xz"
    argv = ["simulate", "eye5dof", "--plane", "xz", "--frames", "40", "--width", str(WIDTH)]
    argv += ["--height", str(HEIGHT), "--pixel-size-mm", str(PIXEL_SIZE_MM), "-o", str(out)]
    assert main(argv) == 0
    return out
