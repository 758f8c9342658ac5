"""Public robot descriptions for tests, from the ``example-robot-data`` wheel on PyPI.

Not a runtime dependency: the wheel is downloaded once (pip, no install) into a cache folder
(``$RCMCAL_TEST_CACHE`` or ``~/.cache/rcmcal-tests``) and single URDFs are extracted from it.
Tests skip with the reason when the registry cannot be reached.
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

PACKAGE = "example-robot-data==6.0.0"
PREFIX = "cmeel.prefix/share/example-robot-data/robots/"


def cache_dir() -> Path:
    root = Path(os.environ.get("RCMCAL_TEST_CACHE", Path.home() / ".cache" / "rcmcal-tests"))
    root.mkdir(parents=True, exist_ok=True)
    return root


def wheel() -> Path:
    found = sorted(cache_dir().glob("example_robot_data-*.whl"))
    if found:
        return found[-1]
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "download",
            "--no-deps",
            "-q",
            "-d",
            str(cache_dir()),
            PACKAGE,
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    found = sorted(cache_dir().glob("example_robot_data-*.whl"))
    if done.returncode != 0 or not found:
        pytest.skip(f"cannot download {PACKAGE}: {done.stderr.strip().splitlines()[-1:]}")
    return found[-1]


def public_urdf(relative: str) -> Path:
    """Extract ``robots/<relative>`` from the wheel; returns the URDF's path."""
    target = cache_dir() / "urdf" / relative
    if not target.exists():
        target.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(wheel()) as archive:
            target.write_bytes(archive.read(PREFIX + relative))
    return target
