"""The home pose on the shipped robots and the vendor arms: its figures (clearance, the
singularity measure, each plane's largest joint travel over the pivot's) and what it costs.
Prints one JSON document.

Run: ``python benchmarks/home_pose.py [--repeats N]``. The vendor arms
(``tests/data/vendor_arms``) get their needle from ``rcmcal mount`` in a temporary folder.
Times are medians over ``--repeats`` runs, in ms (``time.perf_counter``):

- ``choose_ms``: :func:`rcmcal.robot.home.well_conditioned_home` (the automatic home's search,
  its memory emptied first; eye5dof and vs060 declare their homes and never run it: timed for
  comparison); ``remembered_ms``: the same call answered from its memory;
- ``report_ms``: :meth:`RobotSetup.home_report` (what protocol and calibrate print);
- ``resolve_ms``: resolving the robot as the commands do (a vendor arm's bare mounted URDF:
  the search included, its memory emptied first; a registered robot: its declared home).

The figures are those of the home in use: the declared one for eye5dof and vs060, the mounted
spec's (the automatic one) for the vendor arms.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import platform
import statistics
import tempfile
import time
from pathlib import Path

from rcmcal.cli.main import main
from rcmcal.plugin.manager import default_registry
from rcmcal.robot.home import forget_homes, well_conditioned_home
from rcmcal.robot.resolve import resolve_robot
from rcmcal.units import joint_scale

VENDOR = Path(__file__).resolve().parents[1] / "tests" / "data" / "vendor_arms"
ARMS = {
    "ur5e": ("ur5e/ur5e.urdf", "wrist_3_link"),
    "kinova_gen3_6dof": ("kinova_gen3_6dof/gen3_6dof.urdf", "end_effector_link"),
    "franka_fr3": ("franka_fr3/fr3.urdf", "fr3_link8"),
}


def median_ms(fn, repeats: int) -> float:  # noqa: ANN001
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e3


def resolve(robot: str, registry) -> None:  # noqa: ANN001
    forget_homes()
    resolve_robot(robot, registry)


def figures(setup) -> dict:  # noqa: ANN001
    report = setup.home_report()
    return {
        "home_deg_or_mm": {  # degrees (revolute), mm (prismatic)
            j: round(float(v) / joint_scale(setup.model.movable_joint(j).type), 3)
            for j, v in zip(setup.model.joint_names, setup.home)
        },
        "needle_tip_mm": [round(v * 1e3, 1) for v in report.tip_m],
        "rcm_mm": [round(v * 1e3, 1) for v in report.rcm_m],
        "clearance_mm": round(report.clearance.clearance_m * 1e3, 1),
        "clearance_to": report.clearance.to,
        "base_plane_mm": round(report.clearance.base_plane_m * 1e3, 1),
        "sigma_min_mm_per_rad": round(report.sigma_min_m * 1e3, 1),
        "condition_number": round(report.condition_number, 1),
        "travel": {
            p: {
                "max_ratio": round(t.worst_ratio, 2),
                "joint": t.worst_joint,
                "largest_step_over_limit": round(t.step_ratio, 2),
            }
            for p, t in report.travel.items()
        },
    }


def run(repeats: int) -> dict:
    registry = default_registry().robots
    out: dict = {"machine": platform.processor() or platform.machine(), "repeats": repeats}
    robots = {}
    with tempfile.TemporaryDirectory() as folder:
        for name, (urdf, link) in ARMS.items():
            with contextlib.redirect_stdout(io.StringIO()):
                code = main(
                    ["mount", str(VENDOR / urdf), "--link", link, "-o", f"{folder}/{name}.urdf"]
                )
            assert code == 0, name
        targets = {"eye5dof": "eye5dof", "vs060": "vs060"}
        targets |= {name: f"{folder}/{name}.urdf" for name in ARMS}
        for name, robot in targets.items():
            setup = resolve_robot(robot if name in ARMS else name, registry)
            if name in ARMS:  # the spec `mount` wrote: its home is the automatic one
                setup = resolve_robot(f"{folder}/{name}.yaml", registry)
            spec = setup.spec

            def choose(setup=setup, spec=spec, forget=True) -> None:  # noqa: ANN001
                if forget:
                    forget_homes()
                well_conditioned_home(
                    setup.model,
                    setup.needle,
                    rcm_distance_m=spec.rcm_distance_m,
                    needle_length_m=spec.needle_length_m,
                )

            robots[name] = {
                "dof": setup.model.dof,
                "choose_ms": round(median_ms(choose, repeats), 1),
                "remembered_ms": round(median_ms(lambda c=choose: c(forget=False), repeats), 2),
                "report_ms": round(median_ms(setup.home_report, repeats), 1),
                "resolve_ms": round(median_ms(lambda r=robot: resolve(r, registry), repeats), 1),
                **figures(setup),
            }
    out["robots"] = robots
    return out


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    print(json.dumps(run(parser.parse_args().repeats), indent=2))
