"""rcmcal robot-driver plugin ``example-tcp``: a robot controller over TCP (third-party example).

This package is the template a lab copies for its own robot: one module with an
``rcmcal_robot_drivers`` hook (this file), the driver (:mod:`.driver`), a fake controller to
test it against (:mod:`.fake_server`), an entry point in ``pyproject.toml``, and tests.

The driver speaks a line protocol: one JSON object per line, each request answered by one
reply (see :mod:`.driver` and the README). Options (``--robot-option K=V``):

================= ===== ====== ================================================================
option            type  unit   meaning
================= ===== ====== ================================================================
host              str          controller address (127.0.0.1)
port              int          controller TCP port (5555)
timeout_s         float s      longest wait to connect, and for a reply beyond the motion's
                               own duration (5)
speed_scale       float        slows the motion down: times are divided by it, 0.01..1 (1)
================= ===== ====== ================================================================
"""

from __future__ import annotations

from rcmcal.plugin import DriverOption, RobotDriverSpec, hookimpl
from rcmcal_example_tcp_robot.driver import PROTOCOL_VERSION, TcpRobot

__version__ = "0.1.0"
__all__ = ["DRIVER_NAME", "OPTIONS", "PROTOCOL_VERSION", "TcpRobot", "rcmcal_robot_drivers"]

DRIVER_NAME = "example-tcp"

OPTIONS = (
    DriverOption("host", "str", "127.0.0.1", help="robot controller address"),
    DriverOption("port", "int", 5555, help="robot controller TCP port", minimum=1, maximum=65535),
    DriverOption(
        "timeout_s",
        "float",
        5.0,
        "s",
        "longest wait to connect, and for a reply beyond the motion's duration",
        minimum=0.001,
    ),
    DriverOption(
        "speed_scale",
        "float",
        1.0,
        help="slow the motion down: trajectory times are divided by it",
        minimum=0.01,
        maximum=1.0,
    ),
)


@hookimpl
def rcmcal_robot_drivers() -> list[RobotDriverSpec]:
    return [
        RobotDriverSpec(
            name=DRIVER_NAME,
            description="a robot controller over TCP, JSON lines (rcmcal example)",
            factory=TcpRobot,
            options=OPTIONS,
        )
    ]
