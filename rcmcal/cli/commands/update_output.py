"""What ``rcmcal update`` reports beside the next URDF: each parameter's nominal, current and
next value, and whether the measurements were already within the protocol's tolerance."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rcmcal.analysis.protocol import Protocol
    from rcmcal.robot.model import RobotModel
    from rcmcal.robot.setup import RobotSetup


def update_parameters(
    setup: RobotSetup, software: RobotModel, names: Sequence[str], current_urdf: str | None
) -> dict[str, dict[str, Any]]:
    """``{display name: {nominal, current, calibrated, unit}}`` (mm or degrees): ``nominal``
    the robot's own URDF, ``current`` the values the maneuvers used (``--urdf``; only when
    given), ``calibrated`` the next ones."""
    from rcmcal.calibration.loop import parameter_table
    from rcmcal.robot.model import RobotModel
    from rcmcal.units import user_scale

    table = parameter_table(setup, software, list(names))
    if not current_urdf:
        return table
    model = setup.model
    nominal = RobotModel.load(setup.spec.urdf, model.tip_frame, model.description)
    for name in names:
        row = table[setup.display(name)]
        row["current"] = row["nominal"]
        row["nominal"] = nominal.values[name] / user_scale(software, name)
    return table


def tolerance_verdict(protocol: Protocol, errors: Mapping[str, Any]) -> dict[str, Any]:
    """Whether each plane's measured errors were within the protocol's tolerance."""
    t = protocol.tolerance
    planes = {
        plane: abs(e.position_error_mm) <= t.position_mm and abs(e.deviation_deg) <= t.deviation_deg
        for plane, e in errors.items()
    }
    return {
        "within_tolerance": all(planes.values()),
        "within_tolerance_planes": planes,
        "tolerance": {"position_mm": t.position_mm, "deviation_deg": t.deviation_deg},
    }
