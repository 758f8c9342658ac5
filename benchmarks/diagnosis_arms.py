"""The diagnosis on vendor arms (issue 32): a hidden 0.2 deg joint offset plus 1 mm on the
needle, in simulation. Prints JSON.

    python benchmarks/diagnosis_arms.py [--width 1006 --height 759 --pixel-size-mm 0.064]
        [--samples-per-cycle 60] [--roll-deg 30] [--only-absorbed]

Two parts:

- ``absorbed``: for each arm (the UR5e, Kinova Gen3 6-DoF and Franka FR3 of
  ``tests/data/vendor_arms/`` with a needle mounted by ``rcmcal mount`` on the link the README
  there names, and the shipped VS060) at the default tolerance (0.5 mm, 1 deg): for every
  movable joint, the largest error per plane (mm, deg) that the instrument parameters' best fit
  leaves of a 0.2 deg offset of that joint, from the protocol's sensitivity matrix (linear).
  Below the tolerance, the loop absorbs the offset into the instrument and converges.
- ``cases``: ``rcmcal calibrate`` with the simulated robot and cameras (``--perturb JOINT=0.2,
  NEEDLE=1``, at the given resolution, noise seed 0) for the joint of each arm with the
  largest unabsorbed error, at a tolerance below it: the exit code, whether a URDF was written,
  the first two candidates of ``diagnosis`` and the rank of the true joint (or its equivalent);
  the wall time of each run.
- ``rolled`` (exact geometry, no cameras; a look at what more readings would give, not part of
  ``calibrate``): the same hidden errors measured also with the tool rolled about the needle
  by +-``--roll-deg`` at the same RCM (three arm configurations, 12 readings); every
  non-instrument parameter alone fitted with the instrument parameters to all of them; the
  rank of the true joint by residual, and the first three (residual in tolerance units, size
  in units of its class).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from rcmcal.analysis.analyzer import AnalysisSettings, PlaneAnalyzer, Tolerance, analyse
from rcmcal.analysis.protocol import build_protocol
from rcmcal.analysis.protocol_io import dump_yaml
from rcmcal.calibration.diagnosis_groups import equivalents, plausible_size
from rcmcal.cli.main import main
from rcmcal.plugin.manager import default_registry
from rcmcal.robot.rcm import rotation_about, solve_needle_pose
from rcmcal.robot.resolve import resolve_robot
from rcmcal.sim.world import parse_perturbation

ARMS = Path(__file__).parents[1] / "tests" / "data" / "vendor_arms"
#: (name, folder, URDF, needle link, needle parameter, joint, tolerance mm); folder None: the
#: shipped robot ``name``
CASES = [
    ("ur5e", "ur5e", "ur5e.urdf", "wrist_3_link", "needle_tip_needle_joint.x",
     "shoulder_lift_joint.offset", 0.2),
    ("gen3", "kinova_gen3_6dof", "gen3_6dof.urdf", "end_effector_link",
     "needle_tip_needle_joint.x", "joint_5.offset", 0.2),
    ("fr3", "franka_fr3", "fr3.urdf", "fr3_link8", "needle_tip_needle_joint.x",
     "fr3_joint3.offset", 0.2),
    ("vs060", None, None, None, "d4", "joint_5.offset", 0.1),
]  # fmt: skip
OFFSET_DEG = 0.2


def _quiet(*argv: str) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = main([str(a) for a in argv])
    return code, out.getvalue()


def _robot(case: tuple, where: Path) -> str:
    name, folder, urdf, link = case[:4]
    if folder is None:
        return name
    target = where / f"{name}.urdf"
    code, _ = _quiet("mount", ARMS / folder / urdf, "--link", link, "-o", target)
    assert code == 0, f"mount {name}: exit {code}"
    return str(target.with_suffix(".yaml"))


def _setup(robot: str):
    return resolve_robot(robot, default_registry().robots)


def absorbed(robot: str) -> dict:
    """Every movable joint's 0.2 deg offset: what the instrument's fit leaves, mm and deg."""
    setup = _setup(robot)
    protocol = build_protocol(analyse(setup))
    sens = protocol.sensitivity
    matrix, rows = sens.array(), sens.rows
    scale = protocol.tolerance.scale(rows)
    inst = [sens.parameters.index(n) for n in protocol.instrument_parameters]
    basis = matrix[:, inst] / scale[:, None]
    left = {}
    for joint in setup.model.joint_names:
        name = f"{joint}.offset"
        if name not in sens.parameters or setup.model.parameter(name).unit != "rad":
            continue
        v = OFFSET_DEG * matrix[:, sens.parameters.index(name)] / scale
        r = (v - basis @ np.linalg.lstsq(basis, v, rcond=None)[0]) * scale
        left[name] = {
            "mm": round(max(abs(x) for x, (_, q) in zip(r, rows) if q == "position_mm"), 4),
            "deg": round(max(abs(x) for x, (_, q) in zip(r, rows) if q != "position_mm"), 4),
        }
    worst = max(left, key=lambda n: left[n]["mm"] / protocol.tolerance.position_mm)
    return {"largest": worst, **left[worst], "joints": left}


def case(robot: str, needle: str, joint: str, tolerance: float, args, where: Path) -> dict:
    setup = _setup(robot)
    t = Tolerance(tolerance, 1.0)
    settings = AnalysisSettings(samples_per_cycle=args.samples_per_cycle)
    protocol_file = where / f"{Path(robot).stem}.protocol.yaml"
    protocol_file.write_text(dump_yaml(build_protocol(analyse(setup, settings, t), t)))
    target = where / f"{Path(robot).stem}.calibrated.urdf"
    start = time.perf_counter()
    code, out = _quiet(
        "calibrate", robot, "--protocol", protocol_file,
        "--perturb", f"{joint}={OFFSET_DEG},{needle}=1",
        "--width", args.width, "--height", args.height, "--pixel-size-mm", args.pixel_size_mm,
        "--no-history", "-o", target, "--json",
    )  # fmt: skip
    wall = time.perf_counter() - start
    doc = json.loads(out)
    ranked = doc.get("diagnosis", [])
    rank = next(
        (
            i + 1
            for i, c in enumerate(ranked)
            if joint in c["parameters"]
            or any(joint in same for same in c.get("equivalent", {}).values())
        ),
        None,
    )
    return {
        "perturb": f"{joint}={OFFSET_DEG},{needle}=1",
        "tolerance_mm": tolerance,
        "exit": code,
        "urdf_written": target.exists(),
        "stop_reason": doc.get("stop_reason"),
        "first_two": ranked[:2],
        "rank_of_truth": rank,
        "wall_s": round(wall, 1),
    }


def rolled(robot: str, needle: str, joint: str, tolerance: float, roll_deg: float) -> dict:
    """The hidden errors seen at home and with the tool rolled by +-roll_deg about the needle."""
    setup = _setup(robot)
    model, names = setup.model, [p.name for p in setup.model.parameters]
    physical = model.with_deltas(parse_perturbation(setup, f"{joint}={OFFSET_DEG},{needle}=1"))
    pose = model.frame_pose(setup.home, setup.needle.frame_id)
    direction = pose.rotation @ setup.needle.axis
    blocks, readings = [], []
    for roll in (0.0, roll_deg, -roll_deg):
        rotation = pose.rotation @ rotation_about(setup.needle.axis, np.radians(roll))
        home = solve_needle_pose(
            setup.needle, pose.translation, direction, setup.home, target_rotation=rotation
        )
        analyzer = PlaneAnalyzer(replace(setup, home=home), AnalysisSettings(samples_per_cycle=24))
        blocks.append(analyzer.sensitivity(names))
        seen = analyzer.measure(physical)
        readings += [
            v
            for p in analyzer.planes
            for v in (seen[p.name].position_mm, seen[p.name].deviation_deg)
        ]
    scale = np.tile([tolerance, 1.0], len(readings) // 2)
    matrix, r = np.vstack(blocks) / scale[:, None], np.array(readings) / scale
    inst = [names.index(n) for n in setup.instrument_parameters]
    merged = {n for same in equivalents(model, names).values() for n in same}
    fits = []
    for j, name in enumerate(names):
        if j in inst or name in merged or np.linalg.norm(matrix[:, j]) < 1e-9:
            continue
        cols = matrix[:, inst + [j]]
        x = np.linalg.lstsq(cols, r, rcond=None)[0]
        size = x[-1] / plausible_size(model, name, setup.spec.arm_accuracy)
        fits.append((float(np.linalg.norm(r - cols @ x)), round(float(size), 1), name))
    fits.sort()
    return {
        "roll_deg": roll_deg,
        "rank_of_truth": [n for _, _, n in fits].index(joint) + 1,
        "first_three": [
            {"parameter": n, "residual": round(a, 3), "x_class": b} for a, b, n in fits[:3]
        ],
    }


def run(args: argparse.Namespace) -> dict:
    result: dict = {
        "resolution": f"{args.width} x {args.height} px at {args.pixel_size_mm} mm/px",
        "samples_per_cycle": args.samples_per_cycle,
        "absorbed": {},
        "cases": {},
        "rolled": {},
    }
    with tempfile.TemporaryDirectory() as tmp:
        where = Path(tmp)
        for entry in CASES:
            robot = _robot(entry, where)
            result["absorbed"][entry[0]] = absorbed(robot)
            result["rolled"][entry[0]] = rolled(robot, *entry[4:], args.roll_deg)
            if not args.only_absorbed:
                result["cases"][entry[0]] = case(robot, *entry[4:], args, where)
    return result


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--width", type=int, default=4024)
    parser.add_argument("--height", type=int, default=3036)
    parser.add_argument("--pixel-size-mm", type=float, default=0.016)
    parser.add_argument("--samples-per-cycle", type=int, default=60)
    parser.add_argument("--roll-deg", type=float, default=30.0)
    parser.add_argument("--only-absorbed", action="store_true", help="no calibrate runs")
    return parser.parse_args(argv)


if __name__ == "__main__":
    print(json.dumps(run(parse_args()), indent=2))
