"""ROS in the lab without ROS installed: rosbridge drivers, bags in and out, the session log.

- :mod:`rcmcal.ros.robot`: the ``ros`` robot driver (a ``FollowJointTrajectory`` goal through
  rosbridge, or the controller's ``joint_trajectory`` topic; ``/joint_states`` read back);
- :mod:`rcmcal.ros.camera`: the ``ros`` camera driver (``sensor_msgs/Image`` or
  ``CompressedImage`` through rosbridge, K and distortion from ``CameraInfo``);
- :mod:`rcmcal.ros.bags`: ROS 1 ``.bag``, ROS 2 sqlite3 and MCAP read (``rcmcal evaluate BAG``);
- :mod:`rcmcal.ros.bag_write`: ROS 2 MCAP and ROS 1 bags written (``record --format mcap``,
  ``trajectory --format mcap|bag``);
- :mod:`rcmcal.ros.session_log`: ``calibrate --log session.mcap``.

Everything here needs the ``ros`` extra (``roslibpy``, ``rosbags``), imported inside the
functions that use it: :func:`require` names the extra when it is missing. Units: SI in messages
(rad, m, s), as ROS; mm and degrees where rcmcal's results are.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from rcmcal.errors import RcmcalError

INSTALL_HINT = "pip install 'rcmcal[ros]'"


def require(module: str, what: str = "ROS support") -> ModuleType:
    """Import ``module`` of the ``ros`` extra, or raise one line naming the extra."""
    try:
        return importlib.import_module(module)
    except ImportError:
        top = module.split(".")[0]
        raise RcmcalError(f"{what} needs {top}, which is not installed; {INSTALL_HINT}") from None
