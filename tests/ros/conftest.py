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


#: The builtin ROS drivers' entry points (pyproject.toml), for a checkout installed before them.
ENTRY_POINTS = {"ros-robot": "rcmcal_plugins.ros_robot", "ros-camera": "rcmcal_plugins.ros_camera"}


@pytest.fixture(scope="session", autouse=True)
def ros_entry_points(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Make the ``ros`` drivers' entry points visible when the installed metadata predates
    them (an editable install is not re-run for each checkout); nothing when it has them."""
    import importlib.metadata
    import sys

    from rcmcal.plugin.manager import default_registry

    known = {ep.name for ep in importlib.metadata.entry_points(group="rcmcal")}
    missing = {name: module for name, module in ENTRY_POINTS.items() if name not in known}
    if not missing:
        return
    root = tmp_path_factory.mktemp("entry_points")
    info = root / "rcmcal_ros_drivers-0.0.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: rcmcal-ros-drivers\nVersion: 0.0.0\n"
    )
    lines = "".join(f"{name} = {module}\n" for name, module in missing.items())
    (info / "entry_points.txt").write_text(f"[rcmcal]\n{lines}")
    sys.path.insert(0, str(root))
    importlib.invalidate_caches()
    default_registry.cache_clear()
