"""Builtin camera driver ``ros``: a ``sensor_msgs/Image`` (or ``CompressedImage``) topic through
rosbridge, with ``CameraInfo`` for K and the distortion (docs/ros.md). See
:mod:`rcmcal.ros.camera`.
"""

from __future__ import annotations

from typing import Any

from rcmcal.plugin import CameraDriver, CameraDriverSpec, DriverOption, hookimpl

DEFAULT_TOPIC = "/cam_{plane}/image_raw"

OPTIONS = (
    DriverOption("url", "str", "ws://localhost:9090", help="rosbridge WebSocket, ws://HOST:PORT"),
    DriverOption("topic", "str", DEFAULT_TOPIC, help="image topic ({plane}: the plane's name)"),
    DriverOption(
        "camera_info_topic",
        "str",
        "auto",
        help="CameraInfo topic (auto: camera_info beside the image topic; empty: none)",
    ),
    DriverOption(
        "pixel_size_mm", "float", None, "mm", "mm per pixel at the plane", minimum=1e-6, maximum=1e3
    ),
    DriverOption(
        "timeout_s",
        "float",
        5.0,
        "s",
        "longest wait to connect and for a frame",
        minimum=0.1,
        maximum=600.0,
    ),
    DriverOption(
        "settle_s",
        "float",
        0.5,
        "s",
        "the capture ends after this long without a frame",
        minimum=0.0,
        maximum=600.0,
    ),
)


def _ros_camera(plane: str, **options: Any) -> CameraDriver:
    from rcmcal.ros.camera import RosCamera

    return RosCamera(plane, **options)


@hookimpl
def rcmcal_camera_drivers() -> list[CameraDriverSpec]:
    return [
        CameraDriverSpec(
            name="ros",
            description="ROS 2 image topic through rosbridge (Image, CompressedImage, CameraInfo)",
            factory=_ros_camera,
            options=OPTIONS,
            requires=("roslibpy",),
            install_hint="pip install 'rcmcal[ros]'",
            context=("plane",),
        )
    ]
