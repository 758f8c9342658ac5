"""The timing of a symmetric pivot maneuver and its defaults (no kinematics: cheap to import).

Units: seconds and radians.
"""

from __future__ import annotations

import math

import numpy as np

from rcmcal.errors import ManeuverError

#: Maneuver defaults (the paper's: +-6 degrees, two times; a 15 fps camera).
DEFAULT_AMPLITUDE_RAD = math.radians(6.0)
DEFAULT_REPETITIONS = 2
DEFAULT_PERIOD_S = 4.0
DEFAULT_FRAME_RATE_HZ = 15.0


def pivot_angles(
    amplitude_rad: float = DEFAULT_AMPLITUDE_RAD,
    repetitions: int = DEFAULT_REPETITIONS,
    samples_per_cycle: int = int(DEFAULT_PERIOD_S * DEFAULT_FRAME_RATE_HZ),
    period_s: float = DEFAULT_PERIOD_S,
) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and angles (rad) of a symmetric pivot 0 -> +A -> -A -> 0, ``repetitions`` times.

    The angle follows a sine, as a smooth motion does; each sweep from -A to +A holds
    ``samples_per_cycle / 2`` samples.
    """
    if amplitude_rad <= 0 or repetitions < 1 or samples_per_cycle < 8:
        raise ManeuverError(
            "a maneuver needs a positive amplitude, at least one repetition and 8 samples per cycle"
        )
    count = repetitions * samples_per_cycle + 1
    phase = np.arange(count) / samples_per_cycle
    return phase * period_s, amplitude_rad * np.sin(2 * np.pi * phase)
