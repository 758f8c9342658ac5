"""Recorded tracker files (``--tracker-driver recorded``): each maneuver replays the next
recording of ``source`` (a folder of 4x4 matrix files, an NDI Track CSV, a PLUS ``.mha``, or a
folder of them, in name order).
"""

from __future__ import annotations

from typing import Any

from rcmcal.plugin import DriverOption, TrackerDriver, TrackerDriverSpec, hookimpl


def _recorded_tracker(**options: Any) -> TrackerDriver:
    from rcmcal.tracking.driver import RecordedTracker

    return RecordedTracker(**options)


@hookimpl
def rcmcal_tracker_drivers() -> list[TrackerDriverSpec]:
    return [
        TrackerDriverSpec(
            name="recorded",
            description="recorded pose files, one recording per maneuver",
            factory=_recorded_tracker,
            options=(
                DriverOption("source", "str", None, help="pose file, or a folder of recordings"),
                DriverOption(
                    "tool_name", "str", None, help="the PLUS tool, when there are several"
                ),
            ),
        )
    ]
