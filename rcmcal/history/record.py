"""One run as the history keeps it: :class:`RunRecord`, and the RCM results of a run.

An RCM result (``calibrate``'s verifying maneuver, ``verify``) is, per plane::

    {position_error_mm, deviation_deg,
     uncertainty: {position_mm, deviation_deg, kind}, tolerance: {position_mm, deviation_deg}}

``uncertainty.kind`` says what the bars are: ``expanded`` (U = k·u, when the measurement
carries an ``uncertainty`` budget) or ``bootstrap_sigma`` (one standard deviation of the
bootstrap over the maneuver's frames, ``rcm_to_tip_std_mm`` and ``deviation_std_deg``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

#: The commands whose runs are recorded.
KINDS = ("calibrate", "verify", "pivot", "camera-calibrate")
VERDICTS = ("within", "out", "undecided")


@dataclass(frozen=True)
class RunRecord:
    """One recorded run.

    Attributes:
        kind: the command (:data:`KINDS`).
        provenance: its provenance document (:mod:`rcmcal.history.provenance`).
        robot: the robot's name (None: a pivot or camera calibration without one).
        robot_serial, instrument_id: the run's labels (``--robot-serial``, ``--instrument-id``).
        verdict: ``within``, ``out``, ``undecided`` or None (no tolerance to judge by).
        results: by plane (or ``tool``, ``camera``): the result's numbers (mm, degrees).
        exit_code: the command's exit code.
    """

    kind: str
    provenance: Mapping[str, Any]
    robot: str | None = None
    robot_serial: str | None = None
    instrument_id: str | None = None
    verdict: str | None = None
    results: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    exit_code: int = 0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind {self.kind!r} is not one of {', '.join(KINDS)}")
        if self.verdict is not None and self.verdict not in VERDICTS:
            raise ValueError(f"verdict {self.verdict!r} is not one of {', '.join(VERDICTS)}")

    def run_row(self) -> dict[str, Any]:
        p = self.provenance
        return {
            "utc": p["utc"],
            "kind": self.kind,
            "command": p["command"],
            "robot": self.robot,
            "robot_serial": self.robot_serial,
            "instrument_id": self.instrument_id,
            "mode": p["mode"],
            "verdict": self.verdict,
            "exit_code": self.exit_code,
            "rcmcal_version": p["rcmcal_version"],
            "provenance": dict(p),
        }

    def result_rows(self) -> list[dict[str, Any]]:
        rows = []
        for name, result in self.results.items():
            u = result.get("uncertainty") or {}
            t = result.get("tolerance") or {}
            typed = ("position_error_mm", "deviation_deg", "uncertainty", "tolerance")
            rows.append(
                {
                    "plane": name,
                    "position_error_mm": result.get("position_error_mm"),
                    "deviation_deg": result.get("deviation_deg"),
                    "position_uncertainty_mm": u.get("position_mm"),
                    "deviation_uncertainty_deg": u.get("deviation_deg"),
                    "uncertainty_kind": u.get("kind"),
                    "tolerance_mm": t.get("position_mm"),
                    "tolerance_deg": t.get("deviation_deg"),
                    "quantities": {k: v for k, v in result.items() if k not in typed},
                }
            )
        return rows

    def device_rows(self) -> list[dict[str, Any]]:
        rows = []
        for d in self.provenance.get("drivers", []):
            serial = d.get("serial")
            if d.get("role") == "robot" and self.robot_serial:
                serial = self.robot_serial
            rows.append(
                {
                    "role": d["role"],
                    "driver": d.get("driver"),
                    "label": d.get("label"),
                    "serial": serial,
                }
            )
        return rows


def measurement_uncertainty(details: Mapping[str, Any]) -> dict[str, Any]:
    """The error bars of one maneuver's measurement (see the module docstring)."""
    budget = details.get("uncertainty")
    if isinstance(budget, Mapping) and budget.get("U_mm") is not None:
        return {
            "position_mm": budget.get("U_mm"),
            "deviation_deg": budget.get("U_deg"),
            "kind": "expanded",
        }
    if details.get("rcm_to_tip_std_mm") is not None:
        return {
            "position_mm": details.get("rcm_to_tip_std_mm"),
            "deviation_deg": details.get("deviation_std_deg"),
            "kind": "bootstrap_sigma",
        }
    return {"position_mm": None, "deviation_deg": None, "kind": None}


def rcm_result(
    position_error_mm: float,
    deviation_deg: float,
    details: Mapping[str, Any],
    tolerance_mm: float,
    tolerance_deg: float,
) -> dict[str, Any]:
    """One plane's RCM result as recorded (see the module docstring)."""
    return {
        "position_error_mm": float(position_error_mm),
        "deviation_deg": float(deviation_deg),
        "uncertainty": measurement_uncertainty(details),
        "tolerance": {"position_mm": float(tolerance_mm), "deviation_deg": float(tolerance_deg)},
    }
