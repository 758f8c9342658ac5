"""The simulator as the two driver kinds: the ``sim`` robot driver and the ``sim`` camera.

The ``sim`` robot is the nominal one plus ``perturb`` (``NAME=VALUE,...`` mm or deg), or a random
instrument assembly (within +-3 mm or deg) drawn from ``seed``; a ``sim`` camera renders it on
one plane (``width``, ``height``, ``pixel_size_mm``, ...). ``rcmcal calibrate`` runs them when no
rig is given; ``--perturb``, ``--assembly-seed`` (``seed``), ``--noise-seed`` (``look_seed``),
``--width``, ``--height`` and ``--pixel-size-mm`` are their options.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rcmcal.plugin import (
    CameraDriver,
    CameraDriverSpec,
    DriverOption,
    RobotDriver,
    RobotDriverSpec,
    hookimpl,
)

if TYPE_CHECKING:
    from rcmcal.plugin import RobotSetup


def _sim_robot(setup: RobotSetup, **options: Any) -> RobotDriver:
    from rcmcal.sim.drivers import SimRobotDriver

    return SimRobotDriver(setup, **options)


def _sim_camera(**options: Any) -> CameraDriver:
    from rcmcal.sim.drivers import SimCamera

    return SimCamera(**options)


def _options(kind: str) -> tuple[DriverOption, ...]:
    """The options, without importing the simulator when the module is."""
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
