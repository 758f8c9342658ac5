"""Runs to record in the history tests, without running a calibration."""

from __future__ import annotations

from rcmcal.history.provenance import provenance
from rcmcal.history.record import RunRecord, rcm_result


def rcm_record(
    errors_mm: dict[str, float],
    kind: str = "calibrate",
    utc: str = "2026-01-01T00:00:00Z",
    robot: str = "eye5dof",
    instrument: str | None = None,
    verdict: str = "within",
    sigma_mm: float = 0.02,
) -> RunRecord:
    """A run of ``robot`` with position errors ``{plane: mm}`` (deviation = half, in deg)."""
    results = {
        plane: rcm_result(
            value, value / 2, {"rcm_to_tip_std_mm": sigma_mm, "deviation_std_deg": 0.05}, 0.5, 1.0
        )
        for plane, value in errors_mm.items()
    }
    prov = provenance([kind, robot], "simulation", utc=utc)
    return RunRecord(kind, prov, robot, None, instrument, verdict, results)
