"""Fuzz the flow of a command (issue 24): signals from its first line, errors that must be found
before any work (unwritable outputs, missing cameras, camera sizes, a scheduler that answers
HTTP), plugins that fail at import or whose factories misbehave.

Each case asserts one line on stderr, exit code 2 (130 for a signal), a bounded time (and, for
the child processes, memory) and nothing written. ``CASES`` counts them by category.
"""

from __future__ import annotations

import http.server
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from rcmcal.errors import OutputError
from rcmcal.files import OutputTransaction
from rcmcal.plugin.manager import default_registry
from tests.plugin_fixtures import activate, make_distribution
from tests.signals import default_signals

ROOT = Path(__file__).resolve().parents[2]
#: Bounds of every refusal: seconds and bytes of the largest child process. In-process cases
#: are timed in CPU seconds (:func:`time.process_time`): the machine is shared, and a
#: ``calibrate`` case analyses the robot (seconds) before its cameras are made.
MOST_S = 10.0
MOST_BYTES = 1 << 30


def _snapshot(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def _refused(done, folder: Path, before: set[str], started: float) -> None:  # noqa: ANN001
    assert done.code == 2, (done.code, done.err)
    assert len(done.err_lines) == 1, done.err
    assert done.err_lines[0].startswith("rcmcal: error: ") and "Traceback" not in done.err
    assert time.process_time() - started < MOST_S
    assert _snapshot(folder) == before, "a file was written"


@pytest.fixture()
def plugin(tmp_path, monkeypatch):
    """Install a throw-away plugin distribution; its root (for child processes' PYTHONPATH)."""
    monkeypatch.delenv("RCMCAL_STRICT_PLUGINS", raising=False)
    count = [0]

    def install(source: str) -> tuple[str, Path]:
        count[0] += 1
        module = f"fake_flow_{count[0]}"
        root = tmp_path / "plugins" / module
        activate(monkeypatch, make_distribution(root, module.replace("_", "-"), module, source))
        default_registry.cache_clear()
        return module, root

    yield install
    default_registry.cache_clear()


# -- early signals ----------------------------------------------------------------------------


def _ready(pid: int) -> bool:
    """Whether process ``pid`` runs rcmcal with its signal handler in place: its command line
    is rcmcal's (after exec: a forked child has its parent's handlers) and it catches SIGTERM
    (SigCgt of /proc/PID/status; Python itself leaves SIGTERM alone)."""
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    mask = next(line.split()[1] for line in status.splitlines() if line.startswith("SigCgt"))
    return b"rcmcal" in argv and bool(int(mask, 16) >> (signal.SIGTERM - 1) & 1)


def _start(argv: list[str], folder: Path, env: dict | None = None) -> tuple[subprocess.Popen, Path]:
    """``python -m rcmcal ARGV`` in ``folder``, its stderr into a file beside it."""
    err = folder.parent / f"{folder.name}.stderr"
    with open(err, "w") as handle:
        process = subprocess.Popen(
            [sys.executable, "-m", "rcmcal", *argv],
            stdout=subprocess.DEVNULL,
            stderr=handle,
            env=env or {**os.environ, "PYTHONPATH": str(ROOT)},
            cwd=folder,
            preexec_fn=default_signals,  # a known disposition, even from a background job
        )
    return process, err


def _finish(process: subprocess.Popen, err: Path, sent: float) -> tuple[int, str, float, int]:
    """(exit code, stderr, seconds since ``sent``, the child's peak memory in bytes)."""
    _, status, usage = os.wait4(process.pid, 0)
    process.returncode = os.waitstatus_to_exitcode(status)
    return process.returncode, err.read_text(), time.monotonic() - sent, usage.ru_maxrss * 1024


def _signalled(argv: list[str], folder: Path, signum: int, delay_s: float):  # noqa: ANN202
    """Start rcmcal, wait until its handler is in place (its first line), ``delay_s`` more,
    send ``signum``: :func:`_finish`'s tuple."""
    process, err = _start(argv, folder)
    deadline = time.monotonic() + 30
    while not _ready(process.pid) and time.monotonic() < deadline:
        time.sleep(0.001)
    time.sleep(delay_s)
    process.send_signal(signum)
    return _finish(process, err, time.monotonic())


def _assert_interrupted(code: int, err: str, seconds: float, peak: int, folder: Path) -> None:
    assert code == 130, (code, err)
    assert err.strip().splitlines() == ["rcmcal: interrupted"], err
    assert seconds < MOST_S and peak < MOST_BYTES
    assert not any(folder.iterdir()), "a file was written"


SIGNALS = {"sigint": signal.SIGINT, "sigterm": signal.SIGTERM}
#: seconds after rcmcal's first line: at once, while the parser is built, while plugins import
EARLY = {"first-line": 0.0, "parser": 0.02}
LATER = {"5ms": 0.005, "50ms": 0.05, "100ms": 0.1, "200ms": 0.2, "400ms": 0.4}
linux = pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc")


def _signal_case(tmp_path: Path, signum: int, delay_s: float) -> None:
    out = tmp_path / "out"
    out.mkdir()
    # a maneuver long enough (1.5 s on an idle CI core) that the last signal, 0.4 s after the
    # first line, still lands before the output is written: a shorter one finished first
    plan = ["--plane", "xz", "--repetitions", "20", "--samples-per-cycle", "2000"]
    argv = ["trajectory", "vs060", *plan, "-o", str(out / "t.csv")]
    _assert_interrupted(*_signalled(argv, out, signum, delay_s), out)


@linux
@pytest.mark.parametrize("delay", EARLY.values(), ids=EARLY.keys())
@pytest.mark.parametrize("signum", SIGNALS.values(), ids=SIGNALS.keys())
def test_an_early_signal_is_exit_130_and_one_line(tmp_path, signum, delay):
    _signal_case(tmp_path, signum, delay)


@linux
@pytest.mark.slow
@pytest.mark.parametrize("delay", LATER.values(), ids=LATER.keys())
@pytest.mark.parametrize("signum", SIGNALS.values(), ids=SIGNALS.keys())
def test_a_signal_in_the_first_half_second_is_exit_130(tmp_path, signum, delay):
    _signal_case(tmp_path, signum, delay)


#: A plugin whose import takes 30 s. In short sleeps: a signal that lands after the import's
#: last bytecode and before ``nanosleep`` begins is handled only when the call returns (CPython
#: checks for signals after an interrupted call, not before it starts), so one 30 s sleep made
#: the test wait 30 s once in a CI run. Every other moment ends the import at once.
SLOW_IMPORT = (
    "import time\nopen({started!r}, 'w').close()\nfor _ in range(3000):\n    time.sleep(0.01)\n"
)


@linux
@pytest.mark.parametrize(
    "signum", [pytest.param(signal.SIGINT, id="sigint", marks=pytest.mark.slow), signal.SIGTERM]
)
def test_a_signal_while_a_plugin_imports_is_exit_130(tmp_path, signum):
    """A real Ctrl-C or SIGTERM while plugins import ends the command (it is not taken for
    the plugin's own failure and skipped)."""
    started = tmp_path / "import-started"
    root = make_distribution(
        tmp_path / "plugins", "fake-slow", "fake_slow", SLOW_IMPORT.format(started=str(started))
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), str(ROOT)])}
    out = tmp_path / "out"
    out.mkdir()
    process, err = _start(["robots"], out, env)
    deadline = time.monotonic() + 30
    while not started.exists() and time.monotonic() < deadline:
        time.sleep(0.005)
    process.send_signal(signum)
    _assert_interrupted(*_finish(process, err, time.monotonic()), out)


def test_a_plugin_raising_the_signal_exception_ends_the_command(plugin, cli, tmp_path):
    """In-process: what the signal handler raises (errors.Interrupted) is never swallowed as a
    broken plugin, unlike a plugin's own KeyboardInterrupt (tests/plugin/test_fuzz_plugins)."""
    plugin("from rcmcal.errors import Interrupted\nraise Interrupted\n")
    before = _snapshot(tmp_path)
    done = cli("robots", "--json")
    assert done.code == 130 and done.err_lines == ["rcmcal: interrupted"], done.err
    assert _snapshot(tmp_path) == before


# -- late-found errors: outputs that cannot be written ----------------------------------------


def _unwritable_cases() -> dict[str, list[str]]:
    """Command lines whose output (``{bad}``: under a regular file) cannot be written; the
    other outputs (``{out}``) could. Each must be refused before any work."""
    return {
        "calibrate -o": ["calibrate", "eye5dof", "-o", "{bad}/arm.urdf"],
        "calibrate --report": [
            "calibrate", "eye5dof", "-o", "{out}/arm.urdf", "--report", "{bad}/r.html",
        ],
        "calibrate --keep-frames": [
            "calibrate", "eye5dof", "-o", "{out}/arm.urdf", "--keep-frames", "{bad}/k",
        ],
        "calibrate --json --report": [
            "calibrate", "eye5dof", "--json", "--report", "{bad}/deep/er/r.html",
        ],
        "record -o": [
            "record", "--camera-driver", "opencv", "--camera-option", "source={frames}",
            "--frames", "1", "-o", "{bad}/rec",
        ],
        "simulate -o": ["simulate", "eye5dof", "--plane", "xz", "-o", "{bad}/sim"],
        "study -o": ["study", "eye5dof", "--samples", "1", "-o", "{bad}/study"],
        "calibrate -o /proc": ["calibrate", "eye5dof", "-o", "/proc/rcmcal-arm.urdf"],
        "camera-calibrate -o": ["camera-calibrate", "{frame}", "-o", "{bad}/cam.yaml"],
    }  # fmt: skip


UNWRITABLE = _unwritable_cases()


@pytest.fixture()
def frames(tmp_path):
    """Three 64x48 gray frames (a pattern the opencv camera reads), outside the output."""
    folder = tmp_path / "inputs" / "frames"
    folder.mkdir(parents=True)
    for k in range(3):
        cv2.imwrite(str(folder / f"frame_{k:04d}.png"), np.full((48, 64), 200, np.uint8))
    return folder


@pytest.mark.parametrize("argv", UNWRITABLE.values(), ids=UNWRITABLE.keys())
def test_an_output_that_cannot_be_written_is_refused_before_work(cli, tmp_path, frames, argv):
    out = tmp_path / "out"
    out.mkdir()
    (out / "file").write_text("a file, not a folder")
    given = {"bad": str(out / "file"), "out": str(out), "frames": str(frames / "frame_%04d.png")}
    given["frame"] = str(frames / "frame_0000.png")
    before = _snapshot(out)
    started = time.process_time()
    done = cli(*(a.format(**given) for a in argv))
    _refused(done, out, before, started)
    assert "calibrating" not in done.err and "maneuver" not in done.err  # no banner, no move
    assert given["bad"] in done.err or "/proc" in done.err, done.err  # the output is named


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_report_folder_leaves_no_urdf(cli, tmp_path):
    out, locked = tmp_path / "out", tmp_path / "locked"
    out.mkdir()
    locked.mkdir(mode=0o555)
    started = time.process_time()
    done = cli("calibrate", "eye5dof", "-o", out / "arm.urdf", "--report", locked / "r.html")
    _refused(done, out, set(), started)
    assert not any(locked.iterdir())


# -- all or nothing ---------------------------------------------------------------------------


def test_a_transaction_writes_all_its_files(tmp_path):
    (tmp_path / "b.txt").write_text("old")
    with OutputTransaction() as outputs:
        outputs.write_text(tmp_path / "a.txt", "a")
        outputs.stage(tmp_path / "b.txt").write_text("new")
        assert _snapshot(tmp_path) - {"a.txt", "b.txt"}, "staged beside the targets"
    assert (tmp_path / "a.txt").read_text() == "a" and (tmp_path / "b.txt").read_text() == "new"
    assert _snapshot(tmp_path) == {"a.txt", "b.txt"}


def test_a_transaction_whose_later_output_fails_writes_none(tmp_path):
    (tmp_path / "file").write_text("x")
    before = _snapshot(tmp_path)
    with pytest.raises(OutputError), OutputTransaction() as outputs:
        outputs.write_text(tmp_path / "arm.urdf", "<robot/>")
        outputs.write_text(tmp_path / "file" / "report.html", "<html/>")
    assert _snapshot(tmp_path) == before


def test_a_transaction_that_fails_to_publish_restores_the_old_files(tmp_path, monkeypatch):
    (tmp_path / "a.txt").write_text("old a")
    real = os.replace
    calls = []

    def failing(source, target):  # noqa: ANN001, ANN202 - the third move fails
        calls.append(target)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        return real(source, target)

    monkeypatch.setattr(os, "replace", failing)
    with pytest.raises(OutputError), OutputTransaction() as outputs:
        outputs.write_text(tmp_path / "a.txt", "new a")
        outputs.write_text(tmp_path / "b.txt", "new b")
    monkeypatch.undo()
    assert (tmp_path / "a.txt").read_text() == "old a" and _snapshot(tmp_path) == {"a.txt"}


# -- late-found errors: cameras ---------------------------------------------------------------


def _camera_file(path: Path, width: int, height: int) -> Path:
    from rcmcal.geometry.plane import Plane
    from rcmcal.vision.camera import plane_camera
    from rcmcal.vision.camera_files import save_camera_model
    from rcmcal.vision.camera_model import CameraModel

    plane = Plane(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    save_camera_model(path, CameraModel.from_camera(plane_camera(plane, 1e-4, width, height, 0.15)))
    return path


def _camera_cases(frames: Path, inputs: Path, write: bool = True) -> dict[str, list[str]]:
    """The cases by name; ``write=False`` only names them (no camera file is written)."""
    pattern = str(frames / "frame_%04d.png")
    wrong, right = str(inputs / "wrong.yaml"), str(inputs / "right.yaml")
    if write:
        _camera_file(inputs / "wrong.yaml", 640, 480)
        _camera_file(inputs / "right.yaml", 64, 48)
    rig = ["calibrate", "eye5dof", "-o", "{out}/arm.urdf", "--camera-driver", "opencv"]
    return {
        "missing source": [*rig, "--camera-option", "source=/nonexistent/video.mp4"],
        "missing device": [*rig, "--camera-option", "source=97"],
        "missing file pattern": [*rig, "--camera-option", f"source={inputs}/none_%04d.png"],
        "size mismatch": [
            *rig, "--camera-option", f"source={pattern}", "--camera", f"xz={wrong}",
            "--camera", f"xy={wrong}",
        ],
        "size mismatch on one plane": [
            *rig, "--camera-option", f"source={pattern}", "--camera", f"xz={right}",
            "--camera", f"xy={wrong}",
        ],
        "evaluate size mismatch": [
            "evaluate", str(frames), "--camera", wrong, "--needle-length-mm", "35",
        ],
        "record missing source": [
            "record", "--camera-driver", "opencv", "--camera-option", "source=/nonexistent.mp4",
            "--frames", "2", "-o", "{out}/rec",
        ],
    }  # fmt: skip


CAMERA_CASES = list(_camera_cases(Path("f"), Path("i"), write=False))
#: ``calibrate`` analyses the robot before it makes the cameras (seconds): these are the fast part
FAST_CAMERA_CASES = ("size mismatch on one plane", "evaluate size mismatch")


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=[] if n in FAST_CAMERA_CASES else [pytest.mark.slow])
        for n in CAMERA_CASES
    ],
)
def test_a_camera_problem_is_found_before_the_banner(cli, tmp_path, frames, name):
    argv = _camera_cases(frames, tmp_path / "inputs")[name]
    out = tmp_path / "out"
    out.mkdir()
    started = time.process_time()
    done = cli(*(a.format(out=out) for a in argv))
    _refused(done, out, set(), started)
    assert "calibrating" not in done.err and "maneuver" not in done.err  # no banner, no move


# -- late-found errors: a scheduler address that answers HTTP ---------------------------------


@pytest.fixture()
def http_server():
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


def test_the_probe_wants_a_dask_handshake(http_server):
    from rcmcal.errors import RcmcalError
    from rcmcal.study.executor import probe_scheduler

    started = time.monotonic()
    with pytest.raises(RcmcalError, match="not as a Dask scheduler"):
        probe_scheduler(http_server, timeout_s=0.3)
    assert time.monotonic() - started < 2


@pytest.mark.slow  # the probe's 5 s
def test_a_scheduler_address_that_answers_http_is_one_line(cli, tmp_path, http_server):
    before = _snapshot(tmp_path)
    started, wall = time.process_time(), time.monotonic()
    done = cli(
        "study", "eye5dof", "--samples", "1", "-o", tmp_path / "s", "--scheduler", http_server
    )
    _refused(done, tmp_path, before, started)
    assert http_server in done.err and time.monotonic() - wall < MOST_S  # no hang


# -- plugins that fail at import, or whose factories misbehave --------------------------------

CAMERA_PLUGIN = """
from rcmcal.plugin import CameraDriverSpec, hookimpl

def factory(**options):
    {body}

@hookimpl
def rcmcal_camera_drivers():
    return [CameraDriverSpec(name="junk", description="d", factory=factory)]
"""
FACTORIES = {
    "raises": "raise RuntimeError('no device\\nsecond line')",
    "raises-base-exception": "class Boom(BaseException): pass\n    raise Boom('boom')",
    "exits": "raise SystemExit(3)",
    "returns-none": "return None",
    "returns-str": "return 'camera'",
    "returns-object": "return object()",
    "returns-half-a-camera": "class Half:\n        def open(self): pass\n    return Half()",
    "keyboard-interrupt": "raise KeyboardInterrupt",
}


@pytest.mark.parametrize("body", FACTORIES.values(), ids=FACTORIES.keys())
@pytest.mark.parametrize("command", ["record", pytest.param("calibrate", marks=pytest.mark.slow)])
def test_a_camera_factory_that_misbehaves_is_one_line(plugin, cli, tmp_path, body, command):
    plugin(CAMERA_PLUGIN.format(body=body))
    out = tmp_path / "out"
    out.mkdir()
    started = time.process_time()
    if command == "record":
        done = cli("record", "--camera-driver", "junk", "--frames", "1", "-o", out / "rec")
    else:
        done = cli("calibrate", "eye5dof", "--camera-driver", "junk", "-o", out / "arm.urdf")
    _refused(done, out, set(), started)
    assert "'junk'" in done.err


IMPORT_FAILURES = {
    "base-exception": "class Boom(BaseException): pass\nraise Boom('at import')",
    "generator-exit": "raise GeneratorExit",
    "os-exit": "import os\nos._exit(3)",
    "os-exit-imported-name": "from os import _exit\n_exit(0)",
    "os-exit-in-hook": "import os\nfrom rcmcal.plugin import hookimpl\n@hookimpl\n"
    "def rcmcal_robots():\n    os._exit(4)\n",
}


@pytest.mark.parametrize("source", IMPORT_FAILURES.values(), ids=IMPORT_FAILURES.keys())
def test_a_plugin_failing_at_import_is_skipped_and_named(plugin, cli, tmp_path, source):
    module, _ = plugin(source)
    done = cli("robots", "--json")
    assert done.code == 0, done.err
    assert {"eye5dof", "vs060"} <= {row["name"] for row in json.loads(done.out)}
    assert len(done.err_lines) == 1 and module in done.err and "skipped" in done.err, done.err


@pytest.mark.parametrize("source", IMPORT_FAILURES.values(), ids=IMPORT_FAILURES.keys())
def test_a_plugin_failing_at_import_in_strict_mode_is_exit_2(
    plugin, cli, tmp_path, source, monkeypatch
):
    module, _ = plugin(source)
    monkeypatch.setenv("RCMCAL_STRICT_PLUGINS", "1")
    out = tmp_path / "out"
    out.mkdir()
    started = time.process_time()
    done = cli("trajectory", "eye5dof", "--plane", "xz", "-o", out / "t.csv")
    _refused(done, out, set(), started)
    assert module in done.err


ENDS_THE_PROCESS = {
    "os-exit": "import os\nos._exit(3)",
    "ctypes-exit": "import ctypes, ctypes.util\nctypes.CDLL(ctypes.util.find_library('c')).exit(5)",
    "kill-self": "import os, signal\nos.kill(os.getpid(), signal.SIGKILL)",
    "hangs": "import time\ntime.sleep(60)",
}
ENDS = [
    pytest.param(source, id=name, marks=[] if name == "os-exit" else [pytest.mark.slow])
    for name, source in ENDS_THE_PROCESS.items()
]


@pytest.mark.parametrize("source", ENDS)
def test_plugins_isolate_names_a_plugin_that_ends_the_process(plugin, cli, source, monkeypatch):
    """``rcmcal plugins --isolate`` imports each plugin in a child process: the one whose
    import ends (or hangs) the process is named, with how it ended."""
    from rcmcal.plugin import isolate

    monkeypatch.setattr(isolate, "ISOLATE_TIMEOUT_S", 5.0 if "sleep" in source else 60.0)
    module, _ = plugin(source)
    hangs = "sleep" in source  # the control, eye5dof, would compete for the 5 s
    done = cli("plugins", "--isolate", module, *([] if hangs else ["eye5dof"]), "--json")
    assert done.code == 0, done.err
    rows = {row["name"]: row for row in json.loads(done.out)}
    if not hangs:
        assert rows["eye5dof"]["status"] == "loaded", rows["eye5dof"]
        assert rows["eye5dof"]["provides"] == ["robot:eye5dof"]
    assert rows[module]["status"] == "failed", rows
    assert len(done.err_lines) == 1 and module in done.err, done.err


@pytest.mark.slow  # two whole programs (the in-process case above is the fast one)
def test_plugins_isolate_in_a_child_process(tmp_path):
    """The whole program in a child process: a plugin that calls ``os._exit`` at import ends
    plain ``rcmcal robots`` no more (skipped), and ``--isolate`` names it."""
    root = make_distribution(tmp_path / "p", "fake-exit", "fake_exit", "import os\nos._exit(7)\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), str(ROOT)])}
    argv = [sys.executable, "-m", "rcmcal", "plugins", "--isolate", "fake_exit"]
    done = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=tmp_path, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "fake_exit" in done.stdout and "exit code 7" in done.stdout
    assert "fake_exit" in done.stderr and "Traceback" not in done.stderr
    done = subprocess.run(
        [sys.executable, "-m", "rcmcal", "robots"], capture_output=True, text=True, env=env,
        cwd=tmp_path, timeout=60,
    )  # fmt: skip
    assert done.returncode == 0 and "eye5dof" in done.stdout
    assert "fake_exit" in done.stderr and "os._exit(7)" in done.stderr


def test_plugins_isolate_refuses_an_unknown_name(cli):
    done = cli("plugins", "--isolate", "no-such-plugin")
    assert done.code == 2 and len(done.err_lines) == 1 and "no-such-plugin" in done.err


# -- native chatter ---------------------------------------------------------------------------

CHATTER = """
import os, sys, warnings
from rcmcal.cli.chatter import held_chatter
with held_chatter() as chatter:
    os.write(2, b"libpng warning: iCCP: known incorrect sRGB profile\\n")
    warnings.warn("invalid value encountered in divide", RuntimeWarning)
    print("progress", file=sys.stderr)
    {end}
"""


def _chatter(end: str) -> str:
    code = CHATTER.format(end=end)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=60)  # fmt: skip
    assert done.returncode == 0, done.stderr
    return done.stderr


def test_native_chatter_and_warnings_are_dropped_from_a_refusal():
    assert _chatter("chatter.fail('bad input')").splitlines() == [
        "progress",
        "rcmcal: error: bad input",
    ]


def test_native_chatter_and_warnings_are_shown_after_work():
    lines = _chatter("chatter.release()").splitlines()
    assert lines == [
        "progress",
        "rcmcal: warning: invalid value encountered in divide",
        "libpng warning: iCCP: known incorrect sRGB profile",
    ]


def test_ffmpegs_chatter_is_not_printed_before_the_one_line(tmp_path):
    """A broken video: FFmpeg writes "moov atom not found" on descriptor 2 before rcmcal's
    refusal; only the refusal is printed."""
    video = tmp_path / "broken.mp4"
    video.write_bytes(np.random.default_rng(0).integers(0, 256, 3000, dtype=np.uint8).tobytes())
    out = tmp_path / "out"
    out.mkdir()
    argv = ["record", "--camera-driver", "opencv", "--camera-option", f"source={video}"]
    process, err = _start([*argv, "--frames", "2", "-o", str(out / "rec")], out)
    code, text, seconds, peak = _finish(process, err, time.monotonic())
    assert code == 2 and text.splitlines() == [
        f"rcmcal: error: opencv camera source '{video}' could not be opened"
    ], text
    assert seconds < MOST_S and peak < MOST_BYTES and not any(out.iterdir())


def test_fuzz_flow_case_counts():
    """The suite's size, by category (reported in the closing note of issue 24)."""
    counts = {
        "early signals": len(SIGNALS) * (len(EARLY) + len(LATER) + 1) + 1,
        "unwritable outputs": len(UNWRITABLE) + 1 + 3,
        "cameras (missing, sizes)": len(CAMERA_CASES),
        "scheduler answering HTTP": 2,
        "plugin factories": 2 * len(FACTORIES),
        "plugin import failures": 2 * len(IMPORT_FAILURES) + len(ENDS_THE_PROCESS) + 2,
        "native chatter": 3,
    }
    assert all(counts.values()) and sum(counts.values()) >= 70, counts
    print(json.dumps(counts, indent=1))


def test_a_signal_that_comes_out_as_another_error_is_still_exit_130(monkeypatch, capsys):
    """A signal inside C code (numpy's extension modules importing) surfaces as an
    ImportError; once a signal was received, any error means the interrupt."""
    from rcmcal.cli import main as program

    def interrupted_import(argv):  # noqa: ANN001, ANN202
        program.RECEIVED.append(signal.SIGINT)
        raise ImportError('PyCapsule_Import could not import module "datetime"')

    monkeypatch.setattr(program, "RECEIVED", [])
    monkeypatch.setattr(program, "_main", interrupted_import)
    assert program.main([]) == 130
    assert capsys.readouterr().err.strip().splitlines() == ["rcmcal: interrupted"]
    monkeypatch.setattr(program, "RECEIVED", [])

    def broken(argv):  # noqa: ANN001, ANN202
        raise ImportError("a real one")

    monkeypatch.setattr(program, "_main", broken)
    with pytest.raises(ImportError, match="a real one"):
        program.main([])
