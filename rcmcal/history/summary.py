"""What ``rcmcal history`` says about each robot: its runs, the days since its last good
calibration, and the drift warnings of its control charts (:mod:`rcmcal.history.charts`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from datetime import datetime, timezone
from typing import Any

from rcmcal.history.charts import robot_series


def by_robot(runs: Sequence[Mapping[str, Any]]) -> dict[str, list[Mapping[str, Any]]]:
    """The runs of each robot (its name, and serial when given: ``vs060 #S123``), in order."""
    groups: dict[str, list[Mapping[str, Any]]] = {}
    for run in runs:
        if run["robot"] is None:
            continue
        key = run["robot"] + (f" #{run['robot_serial']}" if run["robot_serial"] else "")
        groups.setdefault(key, []).append(run)
    return groups


def days_since_calibration(
    runs: Sequence[Mapping[str, Any]], now: datetime | None = None
) -> float | None:
    """Days since the newest ``calibrate`` run that ended within tolerance; None if none."""
    good = [r["utc"] for r in runs if r["kind"] == "calibrate" and r["verdict"] == "within"]
    if not good:
        return None
    last = datetime.strptime(max(good), "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=timezone.utc)
    return ((now or datetime.now(timezone.utc)) - last).total_seconds() / 86400.0


def summary(runs: Sequence[Mapping[str, Any]], now: datetime | None = None) -> dict[str, Any]:
    """``{robots: {ROBOT: {runs, days_since_calibration, warnings}}}`` for ``history --json``."""
    robots = {}
    for robot, mine in by_robot(runs).items():
        warnings = [w for s in robot_series(mine) if (w := s.warning())]
        robots[robot] = {
            "runs": len(mine),
            "days_since_calibration": days_since_calibration(mine, now),
            "warnings": warnings,
        }
    return {"robots": robots}
