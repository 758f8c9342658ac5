"""Peak memory of two calibrations, counting the whole process tree (issue 23's targets).

    python benchmarks/memory.py [--only manual|simulated] [--frames 30] [--hold-s 8]
                                [--root DIR]

Prints one JSON document. Each run is ``rcmcal calibrate`` in a child process; a thread reads
the resident set size (``/proc/PID/statm``) of the child and of all its descendants every
50 ms and keeps the largest sum (``peak_tree_rss_mib``); ``peak_single_rss_mib`` is the
kernel's own high-water mark of the largest process (``RUSAGE_CHILDREN``). Memory is MiB.

- ``manual``: eye5dof under the ``manual`` robot driver, watched by two emulated 12-MP Basler
  cameras (pylon's camera emulation, ``PYLON_CAMEMU=2``, 4024 x 3036 Mono8, free-running), which
  replay ``--frames`` simulated frames of a maneuver (stored as BMP so that the emulation
  delivers them fast). The benchmark is the operator: it presses Enter ``--hold-s`` s after
  each maneuver's paragraph (the cameras capture all that time). Needs the basler extra.
- ``simulated``: ``rcmcal calibrate eye5dof -o ... --report ...`` as the README runs it (the
  ``sim`` robot and 12-MP ``sim`` cameras).

``--root``: the checkout whose rcmcal runs (default: this one), to compare with another.
Timings on a shared machine are noisy; the memory figures are not.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WIDTH, HEIGHT = 4024, 3036
PFS_HEADER = "# {05D8C294-F295-4dfb-9D01-096BD04049F4}\n# GenApi persistence file (version 3.5.0)\n"
MIB = 2**20


def tree_rss(root: int) -> int:
    """Resident bytes of ``root`` and every descendant (0 for those already gone)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        parent = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(parent, []).append(int(entry))
    total, todo, page = 0, [root], os.sysconf("SC_PAGE_SIZE")
    while todo:
        pid = todo.pop()
        try:
            total += int(Path(f"/proc/{pid}/statm").read_text().split()[1]) * page
        except OSError:
            pass
        todo += children.get(pid, [])
    return total


class PeakWatcher:
    """Polls :func:`tree_rss` of a process until it ends; :attr:`peak` in bytes."""

    def __init__(self, process: subprocess.Popen, every_s: float = 0.05) -> None:
        self.process, self.every_s, self.peak = process, every_s, 0
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while self.process.poll() is None:
            self.peak = max(self.peak, tree_rss(self.process.pid))
            time.sleep(self.every_s)

    def join(self) -> None:
        self._thread.join()


def _rcmcal(root: Path, argv: list[str], cwd: Path, **env: str) -> subprocess.Popen:
    environment = {**os.environ, "PYTHONPATH": str(root), **env}
    return subprocess.Popen(
        [sys.executable, "-m", "rcmcal", *argv],
        cwd=cwd,
        env=environment,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _finish(process: subprocess.Popen, watcher: PeakWatcher, started: float) -> dict:
    process.wait()
    watcher.join()
    if process.returncode not in (0, 1):
        raise SystemExit(f"rcmcal failed ({process.returncode})")
    return {
        "exit_code": process.returncode,
        "peak_tree_rss_mib": round(watcher.peak / MIB, 1),
        "wall_s": round(time.monotonic() - started, 1),
    }


def _replay_folder(root: Path, work: Path, frames: int) -> Path:
    """``frames`` simulated 12-MP frames of eye5dof, as BMP, and a pylon feature file."""
    import cv2

    rendered = work / "rendered"
    done = subprocess.run(
        [sys.executable, "-m", "rcmcal", "simulate", "eye5dof", "--plane", "xz", "--frames",
         str(frames), "-o", str(rendered), "--json"],
        env={**os.environ, "PYTHONPATH": str(root)}, capture_output=True, text=True,
    )  # fmt: skip
    if done.returncode:
        raise SystemExit(done.stderr)
    images = work / "images"
    images.mkdir()
    for png in sorted(rendered.glob("frame_*.png")):
        cv2.imwrite(str(images / f"{png.stem}.bmp"), cv2.imread(str(png), cv2.IMREAD_GRAYSCALE))
    pfs = work / "replay.pfs"
    pfs.write_text(
        PFS_HEADER + f"Width\t{WIDTH}\nHeight\t{HEIGHT}\nPixelFormat\tMono8\n"
        f"TestImageSelector\tOff\nImageFileMode\tOn\nImageFilename\t{images}\n"
    )
    return rendered / "camera.yaml"


def manual(root: Path, frames: int, hold_s: float) -> dict:
    """Two emulated 12-MP cameras under the manual driver (see the module docstring)."""
    with tempfile.TemporaryDirectory(prefix="rcmcal-memory-") as folder:
        work = Path(folder)
        camera_file = _replay_folder(root, work, frames)
        cameras = "".join(
            f"  {plane}: {{driver: basler, options: {{serial: '0815-000{i}', pfs: replay.pfs}}, "
            f"camera_file: {camera_file}}}\n"
            for i, plane in enumerate(("xz", "xy"))
        )
        (work / "rig.yaml").write_text(
            "robot: {driver: manual, options: {folder: maneuvers, wait: enter}}\n"
            f"cameras:\n{cameras}max_iterations: 1\n"
        )
        argv = ["calibrate", "eye5dof", "--rig", "rig.yaml", "-o", "out.urdf"]
        started = time.monotonic()
        process = _rcmcal(root, argv, work, PYLON_CAMEMU="2")
        watcher = PeakWatcher(process)
        measured = []
        for line in process.stderr:
            if "Press Enter" in line:
                time.sleep(hold_s)  # the operator runs the trajectory; the camera captures
                process.stdin.write("\n")
                process.stdin.flush()
            if "frames)" in line:
                measured.append(line.rsplit("(", 1)[1].split()[0])
        result = _finish(process, watcher, started)
    return {**result, "frames_measured_per_maneuver": measured, "hold_s": hold_s}


def simulated(root: Path) -> dict:
    """``rcmcal calibrate eye5dof`` with its report, as the README runs it."""
    with tempfile.TemporaryDirectory(prefix="rcmcal-memory-") as folder:
        work = Path(folder)
        argv = ["calibrate", "eye5dof", "-o", "out.urdf", "--report", "report.html"]
        started = time.monotonic()
        process = _rcmcal(root, argv, work)
        watcher = PeakWatcher(process)
        process.communicate()
        return _finish(process, watcher, started)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=("manual", "simulated"))
    parser.add_argument("--frames", type=int, default=30, help="replayed frames (manual)")
    parser.add_argument("--hold-s", type=float, default=8.0, help="s before Enter (manual)")
    parser.add_argument("--root", type=Path, default=ROOT, help="the rcmcal checkout to run")
    args = parser.parse_args()
    out: dict = {"root": str(args.root), "width": WIDTH, "height": HEIGHT}
    if args.only in (None, "manual"):
        out["manual_two_12mp_cameras"] = manual(args.root, args.frames, args.hold_s)
    if args.only in (None, "simulated"):
        out["simulated_calibrate"] = simulated(args.root)
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    out["peak_single_rss_mib"] = round(usage.ru_maxrss / 1024, 1)  # ru_maxrss: KiB on Linux
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
