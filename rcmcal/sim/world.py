"""The simulated world: the default driver of ``rcmcal calibrate`` and the source of
``rcmcal simulate``.

The physical robot is the nominal one plus a perturbation (``--perturb``) or a random
instrument assembly drawn from a seed. It executes the commanded joints; one simulated camera
per working plane (:mod:`rcmcal.sim.scene`) renders the frames. Whoever drives it sees only
frames; :meth:`SimulatedSession.truth` exists for reports and tests, never for the loop. Units:
SI inside, mm/deg at the interface. ``rcmcal simulate``'s folder of frames is
:mod:`rcmcal.sim.maneuver_frames`'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from rcmcal.errors import RcmcalError
from rcmcal.robot.model import RobotModel
from rcmcal.robot.setup import RobotSetup
from rcmcal.sim.scene import CameraSettings, SimulatedCamera, SimulatedCameras, SimulatedRobot
from rcmcal.units import user_scale, user_unit

if TYPE_CHECKING:
    from rcmcal.analysis.protocol import Protocol

#: A random instrument assembly moves every instrument parameter by a uniform draw within
#: +-this many mm (translations) or degrees (rotations).
RANDOM_ASSEMBLY_MM = 3.0
RANDOM_ASSEMBLY_DEG = 3.0


#: A perturbation beyond this many mm (or degrees) is refused: it is a typo, not an assembly.
MAX_PERTURBATION = 100.0


def parse_perturbation(setup: RobotSetup, text: str | None) -> dict[str, float]:
    """``NAME=VALUE,...`` (mm, or degrees for angular parameters) -> ``{URDF name: SI delta}``.

    Raises:
        RcmcalError: naming the ``perturbation`` item: not NAME=VALUE, an unknown parameter,
            a value that is not a finite number or beyond +-:data:`MAX_PERTURBATION`.
    """
    deltas: dict[str, float] = {}
    for item in (text or "").split(","):
        item = item.strip()
        if not item:
            continue
        if "=" not in item:
            raise RcmcalError(f"perturbation: {item!r} is not NAME=VALUE (mm or deg)")
        name, value = (part.strip() for part in item.split("=", 1))
        canonical = setup.canonical(name)
        try:
            number = float(value)
        except ValueError:
            raise RcmcalError(f"perturbation: {name}={value!r} is not a number") from None
        unit = user_unit(setup.model, canonical)
        if not math.isfinite(number) or abs(number) > MAX_PERTURBATION:
            raise RcmcalError(
                f"perturbation: {name}={value} is not a finite number within "
                f"+-{MAX_PERTURBATION:g} {unit}"
            )
        deltas[canonical] = deltas.get(canonical, 0.0) + number * user_scale(setup.model, canonical)
    return deltas


def random_assembly(setup: RobotSetup, seed: int) -> dict[str, float]:
    """A random instrument assembly: each instrument parameter off by a uniform draw within
    +-:data:`RANDOM_ASSEMBLY_MM` mm (or deg), seeded. ``{URDF name: SI delta}``."""
    rng = np.random.default_rng(seed)
    deltas = {}
    for name in setup.instrument_parameters:
        size = RANDOM_ASSEMBLY_DEG if setup.model.parameter(name).is_angular else RANDOM_ASSEMBLY_MM
        deltas[name] = float(rng.uniform(-size, size)) * user_scale(setup.model, name)
    return deltas


@dataclass
class SimulatedSession:
    """The simulated driver: a physical robot and its cameras, behind the driver interface."""

    setup: RobotSetup
    physical_deltas: dict[str, float]
    camera_settings: CameraSettings = field(default_factory=CameraSettings)

    def __post_init__(self) -> None:
        self.robot = SimulatedRobot(self.setup.model.with_deltas(self.physical_deltas))
        nominal = self.setup.controller()
        self.planes = {p.name: p for p in self.setup.planes(nominal)}
        self.scene = SimulatedCameras(self.setup, self.robot, self.planes, self.camera_settings)
        #: one camera per plane (the camera contract)
        self.cameras = {name: SimulatedCamera(self.scene, name) for name in self.planes}

    def truth(self) -> RobotModel:
        """The hidden physical robot (for reports and tests only)."""
        return self.robot.model


def simulation_truth(
    setup: RobotSetup,
    protocol: Protocol,
    physical: RobotModel,
    software: RobotModel,
) -> dict[str, Any]:
    """What the hidden physical robot says (reports only): its instrument parameter values,
    the true remaining errors of ``software`` and its parameter errors (mm, degrees)."""
    from rcmcal.analysis.analyzer import PlaneAnalyzer

    true_errors = PlaneAnalyzer(setup, protocol.maneuver, software=software).measure(physical)
    instrument = protocol.instrument_parameters
    return {
        "physical_parameters": {
            setup.display(n): physical.values[n] / user_scale(physical, n) for n in instrument
        },
        "true_final": {
            p: {"position_error_mm": m.position_mm, "deviation_deg": m.deviation_deg}
            for p, m in true_errors.items()
        },
        "parameter_error": {
            setup.display(n): (software.values[n] - physical.values[n]) / user_scale(physical, n)
            for n in instrument
        },
    }
