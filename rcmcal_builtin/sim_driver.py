"""The simulated driver ``sim``: a perturbed physical robot watched by simulated cameras.

Options (from ``rcmcal calibrate``): ``perturb`` (``NAME=VALUE,...`` mm or deg; without it a
random instrument assembly within +-3 mm is drawn from ``seed``), ``seed``, ``width``,
``height``, ``pixel_size_mm`` (the cameras).
"""

from __future__ import annotations

from typing import Any

from rcmcal.plugin import CameraDriverSpec, RobotDriverSpec, hookimpl
from rcmcal.plugin.specs import DriverSpec  # the legacy rcmcal_drivers hook (not in rcmcal.plugin)


def make_session(
    setup: Any,
    perturb: str | None = None,
    seed: int = 0,
    width: int | None = None,
    height: int | None = None,
    pixel_size_mm: float | None = None,
    **_: Any,
):  # noqa: ANN201
    from rcmcal.sim.world import (
        CameraSettings,
        SimulatedSession,
        parse_perturbation,
        random_assembly,
    )

    default = CameraSettings()  # the paper's camera: the one place of its defaults
    width = default.width if width is None else width
    height = default.height if height is None else height
    pixel_size_mm = default.pixel_size_mm if pixel_size_mm is None else pixel_size_mm

    deltas = parse_perturbation(setup, perturb) if perturb else random_assembly(setup, seed)
    cameras = CameraSettings(
        width=width, height=height, pixel_size_mm=pixel_size_mm, look_seed=seed
    )
    return SimulatedSession(setup, deltas, cameras)


@hookimpl
def rcmcal_drivers() -> list[DriverSpec]:
    return [
        DriverSpec(
            name="sim",
            description="simulated robot (nominal + --perturb, or a random instrument assembly "
            "from --seed) and cameras",
            factory=make_session,
        )
    ]


def _sim_robot(setup: Any, **options: Any):  # noqa: ANN202
    from rcmcal.sim.drivers import SimRobotDriver

    return SimRobotDriver(setup, **options)


def _sim_camera(**options: Any):  # noqa: ANN202
    from rcmcal.sim.drivers import SimCamera

    return SimCamera(**options)


def _options(kind: str):  # noqa: ANN202 - the options, without importing the simulator early
    from rcmcal.sim import drivers as sim

    return sim.ROBOT_OPTIONS if kind == "robot" else sim.CAMERA_OPTIONS


@hookimpl
def rcmcal_robot_drivers() -> list[RobotDriverSpec]:
    return [
        RobotDriverSpec(
            name="sim",
            description="simulated physical robot: nominal + perturb, or a random instrument "
            "assembly from seed",
            factory=_sim_robot,
            options=_options("robot"),
            context=("joint_limits",),
        )
    ]


@hookimpl
def rcmcal_camera_drivers() -> list[CameraDriverSpec]:
    return [
        CameraDriverSpec(
            name="sim",
            description="simulated camera on one plane, rendering the sim or pybullet robot",
            factory=_sim_camera,
            options=_options("camera"),
            context=("setup", "plane", "robot"),
        )
    ]
