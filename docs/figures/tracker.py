"""Draw docs/figures/tracker.png: a tracked maneuver's needle lines in the sweep plane.

    python docs/figures/tracker.py

eye5dof with the paper's physical errors (d5 = 2.65 mm, o2 = -1.8 mm, l2 = -1.42 mm) pivots
+-6 degrees in its xz plane under the nominal software model; the sim tracker (0.1 mm,
0.05 deg) tracks the marker mounted on the needle. Left: the needle lines, the shoulder's and
the tip's paths and the RCM found by the shared estimator, in the sweep plane found from the
tracked rotations alone. Right: the marker's positions and the needle in the tracker frame,
seen along the sweep axis.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from rcmcal.cli.commands.robot_args import robot_setup  # noqa: E402
from rcmcal.sim.drivers import SimRobotDriver  # noqa: E402
from rcmcal.sim.tracker import SimTracker  # noqa: E402
from rcmcal.tracking.sweep import evaluate_poses, plane_frame  # noqa: E402

setup = robot_setup("eye5dof")
robot = SimRobotDriver(setup, "d5=2.65,o2=-1.8,l2=-1.42")
tracker = SimTracker(setup, robot, oversample=1, drop_fraction=0.0)
spec = setup.plane_spec("xz")
maneuver = setup.controller().maneuver("xz", np.array(spec.normal))
tracker.start()
robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
poses = tracker.poses()
tool = tracker.tool
result = evaluate_poses(poses, tool, "xz", include_observations=True)
normal = np.array(result["plane_normal_in_tracker"])
tips, directions = tool.lines(poses.matrices)
basis = plane_frame(normal, directions)
shoulders = tips - tool.needle_length_mm * directions
origin = shoulders.mean(axis=0)


def flat(points: np.ndarray) -> np.ndarray:
    return (points - origin) @ basis.T


fig, (left, right) = plt.subplots(1, 2, figsize=(10.0, 4.2), dpi=110)
s2, t2 = flat(shoulders), flat(tips)
for k in range(0, len(s2), 6):
    far = s2[k] + 1.6 * (t2[k] - s2[k])
    left.plot([s2[k, 0], far[0]], [s2[k, 1], far[1]], color="0.75", lw=0.6)
left.plot(*s2.T, ".", ms=2, color="tab:orange", label="shoulder (hub face)")
left.plot(*t2.T, ".", ms=2, color="tab:blue", label="tip")
rcm = flat(np.array([result["rcm_point_mm"]]))[0]
left.plot(*rcm, "k+", ms=12, mew=1.5, label="RCM (least squares)")
left.set_xlabel("along the needle (mm)")
left.set_ylabel("across, in the sweep plane (mm; stretched)")
left.set_title(
    f"sweep plane: RCM {result['rcm_to_tip_mm']:.2f} mm from the tip, "
    f"deviation {result['deviation_deg']:+.2f} deg",
    fontsize=9,
)
left.legend(fontsize=7, loc="lower left")

side = np.vstack([basis[0], normal])  # along the needle, along the sweep axis


def edge(points: np.ndarray) -> np.ndarray:
    return (points - origin) @ side.T


markers, s3, t3 = edge(poses.translations), edge(shoulders), edge(tips)
right.plot(*markers.T, ".", ms=3, color="tab:green", label="marker origin (every pose)")
for k in (0, len(s3) // 4, 3 * len(s3) // 4):
    right.plot([markers[k, 0], s3[k, 0]], [markers[k, 1], s3[k, 1]], color="tab:green", lw=0.6)
    right.plot([s3[k, 0], t3[k, 0]], [s3[k, 1], t3[k, 1]], color="k", lw=1.5)
right.annotate("needle", (t3[0, 0], t3[0, 1]), (t3[0, 0] - 12, t3[0, 1] + 8), fontsize=8)
right.axhline(0.0, color="0.6", lw=0.8, ls="--")
right.text(-60, 1.5, "sweep plane (edge on)", fontsize=7, color="0.4")
right.set_aspect("equal")
right.set_xlabel("along the needle (mm)")
right.set_ylabel("along the sweep axis (mm)")
right.set_title("the marker's mount, seen edge-on to the sweep plane", fontsize=9)
right.legend(fontsize=7, loc="upper right")
fig.tight_layout()
fig.savefig(Path(__file__).with_suffix(".png"))
print(f"wrote {Path(__file__).with_suffix('.png')}")
