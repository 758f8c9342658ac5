"""Regenerate the committed physically based test renders (``tests/data/pbr/*``).

    python tests/data/pbr/make_renders.py [NAME ...]

Each set is a two-camera maneuver of :class:`rcmcal.sim.pbr.rig.RigScene` (a 12 mm needle
pivoting about a point 7 mm from its tip, 12 frames, windows of a 2012 x 1518 sensor at
0.032 mm/px, 16 samples per pixel; in camera A's plane, or with ``planeB`` in camera B's),
noise-free as 16-bit PNG; tests add the noise
(:func:`rcmcal.sim.pbr.sets.expose_set`). Needs ``pip install 'rcmcal[pbr]'``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from rcmcal.sim.pbr.rig import RigScene
from rcmcal.sim.pbr.sets import write_set

HERE = Path(__file__).resolve().parent
SMALL = {"needle_length_mm": 12.0, "rcm_to_tip_mm": 7.0, "frames": 12}
SETS = {
    "polished_p2": RigScene(**SMALL, depth_mm=2.0, polished=True),
    "polished_m2": RigScene(**SMALL, depth_mm=-2.0, polished=True),
    "matte_p2": RigScene(**SMALL, depth_mm=2.0, polished=False),
    "polished_k1_0": RigScene(**SMALL, depth_mm=0.0, polished=True, k1=-0.5),
    # the stage turned to the other plane: the needle pivots in camera B's board plane
    "polished_planeB_0": RigScene(**SMALL, polished=True, maneuver_plane="B"),
}


def main(names: list[str]) -> None:
    for name in names or list(SETS):
        t0 = time.perf_counter()
        truth = write_set(SETS[name], HERE / name, spp=16, noise_seed=None)
        print(name, f"{time.perf_counter() - t0:.1f} s", truth["render"], flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
