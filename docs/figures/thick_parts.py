"""Draw docs/figures/thick_parts.png: why an off-axis hub face biases the flat shoulder.

    python docs/figures/thick_parts.py

A side view through the needle's axis (not to scale): the camera sits x off the hub along the
needle and Z above the plane; the ray that grazes the hub's front corner meets the plane
x r / Z in front of the face, where a flat silhouette model puts the shoulder.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

r, r_n = 1.1, 0.32  # hub and needle radius (drawing units)
fig, ax = plt.subplots(figsize=(7.0, 3.6), dpi=110)
ax.axhline(0.0, color="0.6", lw=0.8, ls="--")
ax.text(9.9, 0.45, "measurement plane (through the axis)", ha="right", fontsize=8, color="0.4")
ax.add_patch(Rectangle((-7.0, -r), 7.0, 2 * r, fc="#f4b26b", ec="k", lw=0.8))
ax.add_patch(Rectangle((0.0, -r_n), 10.0, 2 * r_n, fc="0.55", ec="k", lw=0.8))
ax.text(-3.5, 0.0, "hub, radius r", ha="center", va="center", fontsize=8)
ax.text(6.5, -0.75, "needle", ha="center", fontsize=8)
t_hit = 1.5  # where the ray grazing the face's corner meets the plane (exaggerated)
height = 4.2  # the camera is drawn much closer than it is: on the grazing ray
cam = (t_hit * (1.0 - height / r), height)
ax.plot([cam[0], t_hit], [cam[1], 0.0], color="tab:blue", lw=1.0)
ax.plot(*cam, marker="v", ms=10, color="tab:blue")
ax.text(cam[0] + 0.3, cam[1], "camera (x off the hub, Z above; not to scale)", fontsize=8)
ax.plot([0.0, 0.0], [-1.6, 1.6], color="k", lw=1.2)
ax.annotate(
    "true shoulder (face, t = 0)",
    (0.0, -1.6),
    (-6.5, -2.3),
    fontsize=8,
    arrowprops={"arrowstyle": "->", "lw": 0.7},
)
ax.plot([t_hit], [0.0], marker="o", color="tab:red")
ax.annotate(
    "flat silhouette model: shoulder here,\nabout x r / Z in front of the face",
    (t_hit, 0.0),
    (2.0, 1.9),
    fontsize=8,
    color="tab:red",
    arrowprops={"arrowstyle": "->", "lw": 0.7, "color": "tab:red"},
)
ax.set_xlim(-7.5, 10.2)
ax.set_ylim(-2.6, 4.8)
ax.set_aspect("equal")
ax.axis("off")
ax.set_title("The hub's front face seen obliquely (side view through the needle axis)", fontsize=9)
out = Path(__file__).with_suffix(".png")
fig.savefig(out, bbox_inches="tight")
print(out)
