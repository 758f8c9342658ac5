"""Builtin camera driver ``ros``: a ``sensor_msgs/Image`` (or ``CompressedImage``) topic through
rosbridge, with ``CameraInfo`` for K and the distortion (docs/ros.md). See
:mod:`rcmcal.ros.camera`.
"""

from __future__ import annotations

from typing import Any

from rcmcal.plugin import CameraDriver, CameraDriverSpec, hookimpl


def _ros_camera(plane: str, **options: Any) -> CameraDriver:
    from rcmcal.ros.camera import RosCamera

    return RosCamera(plane, **options)


@hookimpl
def rcmcal_camera_drivers() -> list[CameraDriverSpec]:
    from rcmcal.ros import INSTALL_HINT
    from rcmcal.ros.camera import OPTIONS

    return [
        CameraDriverSpec(
            name="ros",
            description="ROS 2 image topic through rosbridge (Image, CompressedImage, CameraInfo)",
            factory=_ros_camera,
            options=OPTIONS,
            requires=("roslibpy",),
            install_hint=INSTALL_HINT,
            context=("plane",),
        )
    ]
