"""The robot-driver protocol, kept importable here: it lives in :mod:`rcmcal.contracts`.

A :class:`~rcmcal.plugin.specs.RobotDriverSpec` factory is called as
``factory(setup=RobotSetup, **options)`` (plus what the spec's ``context`` asks for) and
returns a :class:`RobotDriver`; its optional members and their defaults are
``rcmcal.contracts.OPTIONAL["robot driver"]`` (:class:`RobotDriverBase` gives them all).
"""

from __future__ import annotations

from rcmcal.contracts import RobotDriver, RobotDriverBase

__all__ = ["RobotDriver", "RobotDriverBase"]
