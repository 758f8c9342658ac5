"""The simulated optical tracker (``--tracker-driver sim``): the marker poses of the ``sim`` (or
``pybullet``) robot's needle with a real tracker's noise (``noise_mm``, ``noise_deg``, default
0.1 mm / 0.05 deg), dropped frames (``drop_fraction``) and ``oversample`` poses per commanded
sample. Its true tool definition is used when no ``--tool`` file is given.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rcmcal.plugin import DriverOption, TrackerDriver, TrackerDriverSpec, hookimpl

if TYPE_CHECKING:
    from rcmcal.plugin import RobotSetup


def _sim_tracker(setup: RobotSetup, robot: Any, **options: Any) -> TrackerDriver:
    from rcmcal.sim.tracker import SimTracker

    return SimTracker(setup, robot, **options)


OPTIONS = (
    DriverOption("noise_mm", "float", 0.1, "mm", "position noise per axis", minimum=0, maximum=10),
    DriverOption(
        "noise_deg", "float", 0.05, "deg", "orientation noise per axis", minimum=0, maximum=10
    ),
    DriverOption(
        "drop_fraction", "float", 0.02, help="fraction of frames dropped", minimum=0, maximum=0.5
    ),
    DriverOption("oversample", "int", 4, help="poses per commanded sample", minimum=1, maximum=32),
    DriverOption("seed", "int", 0, help="noise seed", minimum=0),
)


@hookimpl
def rcmcal_tracker_drivers() -> list[TrackerDriverSpec]:
    return [
        TrackerDriverSpec(
            name="sim",
            description="simulated optical tracker of the sim or pybullet robot's needle marker",
            factory=_sim_tracker,
            options=OPTIONS,
            context=("setup", "robot"),
        )
    ]
