"""Pose files at scale: ``rcmcal pivot`` (least squares and RANSAC) and ``rcmcal evaluate
--poses`` on NDI Track CSV exports of 10^6 poses, and the refusal of a file over the limit.
Prints one JSON document: per case the wall time (s), the CPU time (s, user + system: the
figure a loaded machine distorts least) and the peak RSS (MB) of the ``rcmcal``
child process (``os.wait4``'s resource usage of that child alone). The files are written by
another child: Linux carries a parent's peak RSS over into its children (``fork``, ``exec``),
so this process stays small (no numpy) to keep the figures the commands' own.

Run: ``python benchmarks/pose_files.py [--poses 1000000] [--folder DIR]``. The target
(issue 36): each case within 10 s and 1 GB.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TIP_MM = (12.0, -35.0, 148.0)
PIVOT_MM = (80.0, 40.0, -1400.0)


def rotations(turns):  # noqa: ANN001, ANN201
    """(N, 3, 3) rotations of rotation vectors (rad), Rodrigues' formula."""
    import numpy as np

    angle = np.linalg.norm(turns, axis=1)[:, None, None]
    axis = turns / np.maximum(angle[:, :, 0], 1e-300)
    k = np.zeros((len(turns), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    k -= np.transpose(k, (0, 2, 1))
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


def quaternions(r):  # noqa: ANN001, ANN201
    """(N, 4) ``w, x, y, z`` of rotations whose angle stays below 180 degrees."""
    import numpy as np

    w = 0.5 * np.sqrt(np.maximum(1.0 + np.trace(r, axis1=1, axis2=2), 0.0))
    x = (r[:, 2, 1] - r[:, 1, 2]) / (4 * w)
    y = (r[:, 0, 2] - r[:, 2, 0]) / (4 * w)
    z = (r[:, 1, 0] - r[:, 0, 1]) / (4 * w)
    return np.stack([w, x, y, z], axis=1)


def write_csv(path: Path, r, t) -> None:  # noqa: ANN001
    """An NDI Track export of the poses (one ``Missing`` row in every 1000)."""
    q = quaternions(r)
    with path.open("w") as out:
        out.write("Tool,Frame,Time,State,Q0,Qx,Qy,Qz,Tx,Ty,Tz,Error\n")
        block = 100_000
        for start in range(0, len(r), block):
            rows = []
            for k in range(start, min(start + block, len(r))):
                if k % 1000 == 999:
                    rows.append(f"needle,{k},{k / 60:.4f},Missing,,,,,,,,\n")
                    continue
                qk, tk = q[k], t[k]
                rows.append(
                    f"needle,{k},{k / 60:.4f},OK,{qk[0]:.7f},{qk[1]:.7f},{qk[2]:.7f},{qk[3]:.7f},"
                    f"{tk[0]:.4f},{tk[1]:.4f},{tk[2]:.4f},0.1\n"
                )
            out.write("".join(rows))


def pivot_file(path: Path, count: int, rng) -> None:  # noqa: ANN001
    import numpy as np

    r = rotations(rng.normal(0.0, 0.35, (count, 3)))
    t = np.array(PIVOT_MM) - r @ np.array(TIP_MM) + rng.normal(0.0, 0.1, (count, 3))
    t[::50] += rng.normal(0.0, 20.0, (len(t[::50]), 3))  # 2 % outliers for RANSAC
    write_csv(path, r, t)


def maneuver_files(folder: Path, count: int, rng) -> None:  # noqa: ANN001
    """A needle (tip at the marker, along its +x) pivoting +-6 deg about z through an RCM
    20 mm behind the tip (``maneuver.csv``); the tool file beside it (``tool.yaml``)."""
    import numpy as np

    from rcmcal.tracking.tool import ToolDefinition, save_tool

    angles = np.radians(6.0) * np.sin(2 * np.pi * 4 * np.arange(count) / count)
    turns = np.zeros((count, 3))
    turns[:, 2] = angles
    turns[:, 0] = 0.002 * rng.normal(size=count)  # a little out of plane
    r = rotations(turns)
    rcm_in_marker = np.array([-20.0, 0.0, 0.0])
    t = np.array([100.0, 50.0, -1000.0]) - r @ rcm_in_marker
    t += rng.normal(0.0, 0.05, (count, 3))
    poses = folder / "maneuver.csv"
    write_csv(poses, r, t)
    tool = folder / "tool.yaml"
    save_tool(tool, ToolDefinition(np.zeros(3), np.array([1.0, 0.0, 0.0]), 35.0, "needle"))


def write_files(folder: Path, count: int) -> None:
    """``pivot.csv``, ``maneuver.csv``, ``tool.yaml`` and ``over.csv`` (one line over the limit:
    refused from its line count) in ``folder``."""
    import numpy as np

    from rcmcal.tracking.poses import MAX_POSES

    rng = np.random.default_rng(0)
    pivot_file(folder / "pivot.csv", count, rng)
    maneuver_files(folder, count, rng)
    with (folder / "over.csv").open("w") as out:
        out.write("0,1,2,3,1,0,0,0\n" * (MAX_POSES + 2))


def measure(argv: list[str]) -> dict:
    """Wall time and peak RSS of one ``rcmcal`` run (its JSON on stdout is dropped)."""
    started = time.perf_counter()
    process = subprocess.Popen(
        [sys.executable, "-m", "rcmcal", *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    _, status, usage = os.wait4(process.pid, 0)
    seconds = time.perf_counter() - started
    error = process.stderr.read().decode(errors="replace").strip() if process.stderr else ""
    return {
        "seconds": round(seconds, 2),
        "cpu_s": round(usage.ru_utime + usage.ru_stime, 2),
        "peak_rss_mb": round(usage.ru_maxrss / 1024, 1),
        "exit_code": os.waitstatus_to_exitcode(status),
        "stderr": error[-300:],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--poses", type=int, default=1_000_000)
    parser.add_argument("--folder", help="where the files go (default: a temporary folder)")
    parser.add_argument("--write-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.write_only:
        write_files(Path(args.folder), args.poses)
        return
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(args.folder or scratch)
        folder.mkdir(parents=True, exist_ok=True)
        made = time.perf_counter()
        subprocess.run(
            [
                sys.executable,
                __file__,
                "--write-only",
                "--folder",
                str(folder),
                "--poses",
                str(args.poses),
            ],
            check=True,
        )
        pivot, poses, tool, over = (
            folder / name for name in ("pivot.csv", "maneuver.csv", "tool.yaml", "over.csv")
        )
        results = {
            "poses": args.poses,
            "file_mb": round(pivot.stat().st_size / 2**20, 1),
            "writing_s": round(time.perf_counter() - made, 1),
            "pivot_lsq": measure(["pivot", str(pivot), "--json"]),
            "pivot_ransac": measure(["pivot", str(pivot), "--method", "ransac", "--json"]),
            "evaluate_poses": measure(
                ["evaluate", "--poses", str(poses), "--tool", str(tool), "--json"]
            ),
            "over_the_limit": measure(["pivot", str(over), "--json"]),
        }
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
