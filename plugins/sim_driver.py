"""The simulated driver ``sim``: a perturbed physical robot watched by simulated cameras.

Options (from ``rcmcal calibrate``): ``perturb`` (``NAME=VALUE,...`` mm or deg; without it a
random instrument assembly within +-3 mm is drawn from ``seed``), ``seed``, ``width``,
``height``, ``pixel_size_mm`` (the cameras).
"""

from __future__ import annotations

from typing import Any

import rcmcal
from rcmcal.descriptors import DriverSpec


def make_session(
    setup: Any,
    perturb: str | None = None,
    seed: int = 0,
    width: int = 4024,
    height: int = 3036,
    pixel_size_mm: float = 0.016,
    **_: Any,
):  # noqa: ANN201
    from rcmcal.simulation import (
        CameraSettings,
        SimulatedSession,
        parse_perturbation,
        random_assembly,
    )

    deltas = parse_perturbation(setup, perturb) if perturb else random_assembly(setup, seed)
    cameras = CameraSettings(
        width=width, height=height, pixel_size_mm=pixel_size_mm, look_seed=seed
    )
    return SimulatedSession(setup, deltas, cameras)


@rcmcal.hookimpl
def rcmcal_drivers() -> list[DriverSpec]:
    return [
        DriverSpec(
            name="sim",
            description="simulated robot (nominal + --perturb, or a random instrument assembly "
            "from --seed) and cameras",
            factory=make_session,
        )
    ]
