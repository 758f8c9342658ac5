"""``sensor_msgs/CameraInfo`` as a :class:`~rcmcal.vision.camera_model.CameraModel`: K and the
distortion, following REP 104.

``distortion_model`` ``plumb_bob`` carries 5 coefficients ``(k1, k2, t1, t2, k3)`` and
``rational_polynomial`` 8 ``(k1, k2, t1, t2, k3, k4, k5, k6)``, both OpenCV's order; an empty
``D`` with an all-zero model means an undistorted image. Binning or a region of interest
(the camera publishing a part of its sensor) is refused: K would describe another image. A
``CameraInfo`` carries no plane pose, so the millimetre scale still comes from ``pixel_size_mm``
or a camera file. Fields are read from a rosbridge mapping (``k``/``d`` of ROS 2, ``K``/``D`` of
ROS 1) or a bag's message object.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from rcmcal.ros.images import RosMessageError

if TYPE_CHECKING:
    from rcmcal.vision.camera_model import CameraModel

#: REP 104's coefficient count of each distortion model rcmcal reads.
DISTORTION_COUNTS = {"plumb_bob": 5, "rational_polynomial": 8}


def _field(msg: Any, *names: str) -> Any:
    for name in names:
        value = msg.get(name) if isinstance(msg, Mapping) else getattr(msg, name, None)
        if value is not None:
            return value
    return None


def _roi_used(msg: Any) -> bool:
    roi = _field(msg, "roi")
    if roi is None:
        return False
    return any(int(_field(roi, key) or 0) for key in ("x_offset", "y_offset", "height", "width"))


def camera_model_from_info(msg: Any, where: str, pixel_size_mm: float | None = None) -> CameraModel:
    """The camera of a ``CameraInfo`` (``where``: its topic, for messages); ``pixel_size_mm``
    is the scale at the needle's plane (the message has no plane pose).

    Raises:
        RosMessageError: an unknown distortion model, a coefficient count REP 104 does not
            give it, binning or a region of interest, a K or size the camera cannot have.
    """
    from rcmcal.vision.camera import CameraModelError
    from rcmcal.vision.camera_model import CameraModel

    model = str(_field(msg, "distortion_model") or "plumb_bob")
    d = np.asarray(_field(msg, "d", "D") if _field(msg, "d", "D") is not None else [], float)
    k = np.asarray(_field(msg, "k", "K") if _field(msg, "k", "K") is not None else [], float)
    if model not in DISTORTION_COUNTS:
        raise RosMessageError(
            f"{where}: distortion_model {model!r} is not plumb_bob or rational_polynomial"
        )
    count = DISTORTION_COUNTS[model]
    if d.size == 0:
        d = np.zeros(count)
    if d.size != count:
        raise RosMessageError(
            f"{where}: {model} takes {count} distortion coefficients (REP 104), got {d.size}"
        )
    if k.size != 9 or not np.isfinite(k).all() or not np.isfinite(d).all():
        raise RosMessageError(f"{where}: K must be 9 finite numbers, got {k.size}")
    binning = [int(_field(msg, key) or 0) for key in ("binning_x", "binning_y")]
    if any(b > 1 for b in binning) or _roi_used(msg):
        raise RosMessageError(
            f"{where}: binning or a region of interest is not supported; publish the full image"
        )
    try:
        return CameraModel(
            width=int(_field(msg, "width") or 0),
            height=int(_field(msg, "height") or 0),
            K=k.reshape(3, 3),
            dist=d,
            pixel_size_mm=pixel_size_mm,
            source=where,
        )
    except CameraModelError as exc:
        raise RosMessageError(f"{where}: {exc}") from None
