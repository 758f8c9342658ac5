"""Outputs that are not files (issue 36, item 1): a character device is written in place and
never replaced, a FIFO, socket or block device is refused before any work and left as it was.

The device nodes are made in a temporary folder (``mknod``; a FIFO stands in where that is not
allowed), so no test touches a real ``/dev`` entry: ``/dev/null`` itself is only classified.
"""

from __future__ import annotations

import json
import os
import socket
import stat
from collections.abc import Callable
from pathlib import Path

import pytest

from rcmcal.errors import OutputError
from rcmcal.files import atomic_write_text, output_target
from tests.cli.test_fuzz_files import cli  # noqa: F401 - the in-process CLI, bounded
from tests.tracking.synthetic import pivot_poses, write_matrix_folder

NULL, FULL = os.makedev(1, 3), os.makedev(1, 7)
VS060_URDF = Path(__file__).parents[2] / "robots" / "urdf" / "vs060.urdf"


def _node(path: Path, device: int) -> Path | None:
    """A character device node at ``path`` (None where this process may not make one)."""
    try:
        os.mknod(path, 0o666 | stat.S_IFCHR, device)
    except (PermissionError, OSError):
        return None
    return path


def _identity(path: Path) -> tuple[int, int, int]:
    info = os.lstat(path)
    return (stat.S_IFMT(info.st_mode), info.st_ino, info.st_rdev)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, Path]:
    from rcmcal.cli.main import main

    folder = tmp_path_factory.mktemp("inputs")
    protocol = folder / "p.yaml"
    assert main(["protocol", "eye5dof", "-o", str(protocol)]) == 0
    measured = folder / "m.json"
    measured.write_text(json.dumps({"rcm_to_tip_mm": 20.1, "deviation_deg": 0.2}))
    poses = write_matrix_folder(folder / "poses", pivot_poses(60, noise_mm=0.05))
    return {"protocol": protocol, "measured": measured, "poses": poses}


#: command -> argv builder (its inputs, the output path)
COMMANDS: dict[str, Callable[[dict, Path], list[object]]] = {
    "protocol": lambda i, o: ["protocol", "eye5dof", "-o", o],
    "trajectory": lambda i, o: ["trajectory", "eye5dof", "--plane", "xz", "-o", o],
    "pivot": lambda i, o: ["pivot", i["poses"], "--axis", "0,0,1", "--needle-length-mm", "30",
                          "-o", o],
    "update": lambda i, o: ["update", "--protocol", i["protocol"], "--measured",
                            f"xz={i['measured']}", "-o", o],
    "mount": lambda i, o: ["mount", VS060_URDF, "--link", "link_6", "--tip-frame", "tip2", "-o", o],
}  # fmt: skip


def test_dev_null_and_streams_are_written_in_place():
    assert output_target("/dev/null").in_place
    assert output_target("/dev/stdout").in_place
    assert output_target("/dev/fd/1").in_place
    assert not output_target("/tmp/rcmcal-absent/x.yaml").in_place


@pytest.mark.parametrize("kind", ["fifo", "socket", "directory"])
def test_the_writer_refuses_what_no_file_may_replace(tmp_path, kind):
    path = tmp_path / "out"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "socket":
        server = socket.socket(socket.AF_UNIX)
        server.bind(str(path))
    else:
        path.mkdir()
    before = _identity(path)
    with pytest.raises(OutputError, match="left as it is|directory"):
        atomic_write_text(path, "x")
    assert _identity(path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no staging file left


def test_a_symlink_is_followed_and_stays_a_link(tmp_path):
    real = tmp_path / "real.txt"
    real.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    atomic_write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_a_fifo_output_is_refused_before_work(cli, tmp_path, inputs, command):  # noqa: F811
    fifo = tmp_path / "out"
    os.mkfifo(fifo)
    before = _identity(fifo)
    result = cli(*COMMANDS[command](inputs, fifo))
    assert result.code == 2, result.err
    assert len(result.err_lines) == 1 and "FIFO" in result.err, result.err
    assert _identity(fifo) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_a_null_device_discards_and_stays_a_device(cli, tmp_path, inputs, command):  # noqa: F811
    node = _node(tmp_path / "null", NULL)
    if node is None:
        pytest.skip("this process may not make device nodes")
    before = _identity(node)
    result = cli(*COMMANDS[command](inputs, node))
    if result.code != 0:  # a file system mounted nodev refuses to open the node
        assert result.code == 2 and len(result.err_lines) == 1, result.err
        assert "Permission denied" in result.err or "Operation not permitted" in result.err
    assert _identity(node) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["null"]


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_a_full_device_fails_in_one_line(cli, tmp_path, inputs, command):  # noqa: F811
    node = _node(tmp_path / "full", FULL)
    if node is None:
        pytest.skip("this process may not make device nodes")
    before = _identity(node)
    result = cli(*COMMANDS[command](inputs, node))
    assert result.code == 2, result.err
    assert len(result.err_lines) == 1 and "Traceback" not in result.err, result.err
    assert _identity(node) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full"]


def test_dev_stdout_prints(cli, inputs):  # noqa: F811
    result = cli("trajectory", "eye5dof", "--plane", "xz", "-o", "/dev/stdout")
    assert result.code == 0, result.err
    assert result.out.count("\n") > 10


@pytest.mark.slow
@pytest.mark.parametrize("flag", ["-o", "--report", "--log"])
def test_calibrate_outputs_onto_devices(cli, capfd, tmp_path, flag):  # noqa: F811
    from rcmcal.cli.main import main

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    small = ["--width", "503", "--height", "380", "--pixel-size-mm", "0.128"]
    result = cli("calibrate", "eye5dof", *small, flag, fifo)  # refused within the fuzz bound
    assert result.code == 2 and len(result.err_lines) == 1, result.err
    assert "FIFO" in result.err and _identity(fifo)[0] == stat.S_IFIFO
    node = _node(tmp_path / "null", NULL)
    if node is None:
        return
    # a whole calibration: longer than the fuzz cases' bound on a loaded machine
    code = main(["calibrate", "eye5dof", *small, "--max-iterations", "1", flag, str(node)])
    assert code in (0, 1), capfd.readouterr().err
    assert _identity(node)[0] == stat.S_IFCHR
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fifo", "null"]
