"""``package.xml`` is read from a regular file only, within a size limit: a FIFO or a device
met while looking for ``$(find PKG)`` is never opened (it would block or feed the search)."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from rcmcal.robot import packages
from rcmcal.robot.packages import find_package, package_name


@pytest.fixture()
def alarm():
    """Fail instead of hanging: a blocked open of a FIFO is interrupted after 5 s."""

    def fail(*_args: object) -> None:
        raise TimeoutError("still running after 5 s")

    previous = signal.signal(signal.SIGALRM, fail)
    signal.alarm(5)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


def _package(folder: Path, manifest: str | None = None) -> Path:
    folder.mkdir(parents=True)
    if manifest is not None:
        (folder / "package.xml").write_text(manifest)
    return folder


def test_a_fifo_manifest_is_no_package_and_never_opened(tmp_path, alarm):
    fifo_pkg = _package(tmp_path / "root" / "a")
    os.mkfifo(fifo_pkg / "package.xml")
    real = _package(tmp_path / "root" / "b", "<package><name>arm</name></package>")
    assert package_name(fifo_pkg) is None
    assert find_package("arm", [str(tmp_path / "root")]) == real


def test_a_device_or_oversized_manifest_is_no_package(tmp_path, alarm, monkeypatch):
    device = _package(tmp_path / "dev")
    (device / "package.xml").symlink_to("/dev/zero")
    big = _package(tmp_path / "big", "<package><name>big</name>" + " " * 2000 + "</package>")
    assert package_name(device) is None
    assert package_name(big) == "big"
    monkeypatch.setattr(packages, "MANIFEST_BYTES", 1000)
    assert package_name(big) is None


@pytest.mark.skipif(
    __import__("importlib").util.find_spec("xacro") is None, reason="needs rcmcal[xacro]"
)
def test_a_fifo_package_xml_beside_a_xacro_is_one_line(tmp_path, cli, alarm):
    """The xacro's own folder holds a FIFO named package.xml; $(find) of a package that is not
    there is refused in one line, at once."""
    package = _package(tmp_path / "pkg")
    os.mkfifo(package / "package.xml")
    path = package / "r.urdf.xacro"
    path.write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r"><link name="base"/>'
        '<xacro:include filename="$(find nowhere)/x.xacro"/></robot>'
    )
    result = cli("protocol", path, "--package-path", tmp_path, "-o", tmp_path / "p.yaml")
    assert result.code == 2 and len(result.err_lines) == 1, result.err
    assert "nowhere" in result.err and not (tmp_path / "p.yaml").exists()
