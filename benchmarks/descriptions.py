"""Start-up time, and analysis time against the size of the chain to the tip.

- ``startup``: wall time of ``rcmcal --help`` and ``rcmcal robots`` in fresh processes (best of
  ``--repeats``), the cost every command pays before it starts working.
- ``chains``: ``rcmcal protocol`` analysis (resolve + analyse) on synthetic serial chains of N
  joints, and on a humanoid (34 joints in the file, 8 on the chain to its right tool), with the
  number of analysed parameters.

Prints one JSON document. Run: ``python benchmarks/descriptions.py [--sizes 10,25,50,100]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

AXES = ("0 0 1", "0 1 0", "0 1 0", "0 0 1", "0 1 0", "1 0 0")


def serial_chain(joints: int, prefix: str = "j", parent: str = "base") -> list[str]:
    """``joints`` revolute joints, 30 mm apart, axes cycling z y y z y x."""
    parts, previous = [], parent
    for i in range(joints):
        link = f"{prefix}link{i}"
        parts.append(f'<link name="{link}"/>')
        parts.append(
            f'<joint name="{prefix}{i}" type="revolute"><parent link="{previous}"/>'
            f'<child link="{link}"/><origin xyz="0 0 0.03"/><axis xyz="{AXES[i % 6]}"/>'
            '<limit lower="-2.5" upper="2.5" effort="1" velocity="2"/></joint>'
        )
        previous = link
    return parts


def chain_urdf(joints: int) -> str:
    tool = (
        '<link name="tool"/><joint name="tool_joint" type="fixed">'
        f'<parent link="jlink{joints - 1}"/><child link="tool"/><origin xyz="0 0 0.05"/></joint>'
    )
    return f'<robot name="chain{joints}"><link name="base"/>{"".join(serial_chain(joints))}{tool}</robot>'


def humanoid_urdf() -> str:
    parts = ['<link name="base"/>']
    parts += serial_chain(1, "waist", "base")  # waist0 -> waistlink0: the torso
    for limb, count, parent in (
        ("larm", 7, "waistlink0"),
        ("rarm", 7, "waistlink0"),
        ("head", 2, "waistlink0"),
        ("lleg", 6, "base"),
        ("rleg", 6, "base"),
        ("lhand", 5, "larmlink6"),
    ):
        parts += serial_chain(count, limb, parent)
    parts.append(
        '<link name="r_tool"/><joint name="r_tool_joint" type="fixed"><parent link="rarmlink6"/>'
        '<child link="r_tool"/><origin xyz="0 0 0.05"/></joint>'
    )
    return f'<robot name="humanoid">{"".join(parts)}</robot>'


def startup(repeats: int) -> dict[str, float]:
    results = {}
    for argv in (["--help"], ["robots"]):
        best = float("inf")
        for _ in range(repeats):
            start = time.perf_counter()
            subprocess.run([sys.executable, "-m", "rcmcal", *argv], capture_output=True, check=True)
            best = min(best, time.perf_counter() - start)
        results[f"rcmcal {' '.join(argv)}"] = round(best, 3)
    return results


def analyse(path: str) -> dict[str, float]:
    from rcmcal.analysis.analyzer import analyse
    from rcmcal.robot.resolve import resolve_robot

    start = time.perf_counter()
    setup = resolve_robot(path, {})
    resolved = time.perf_counter()
    analysis = analyse(setup)
    done = time.perf_counter()
    return {
        "file_joints": len(setup.model.all_joints),
        "chain_dof": setup.model.dof,
        "parameters": len(setup.model.parameters),
        "analysed": len(analysis.parameters),
        "resolve_s": round(resolved - start, 3),
        "analysis_s": round(done - resolved, 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--sizes", default="10,25,50,100")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    results = {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "startup_s": startup(args.repeats),
        "chains": {},
    }
    with tempfile.TemporaryDirectory() as folder:
        for size in (int(s) for s in args.sizes.split(",")):
            path = Path(folder) / f"chain{size}.urdf"
            path.write_text(chain_urdf(size))
            results["chains"][f"serial {size}"] = analyse(str(path))
        path = Path(folder) / "humanoid.urdf"
        path.write_text(humanoid_urdf())
        results["chains"]["humanoid right arm"] = analyse(str(path))
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
