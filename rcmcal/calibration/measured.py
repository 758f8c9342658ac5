"""The measured JSON of ``rcmcal update``: ``rcmcal evaluate`` results, validated.

Each item is ``PLANE=FILE`` (one ``evaluate`` result) or ``FILE`` holding ``{PLANE: result}``.
A result needs ``rcm_to_tip_mm`` (mm) and ``deviation_deg`` (degrees), real finite numbers.
Errors name the file, the key and the value.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rcmcal.calibration.update import PlaneResidual
from rcmcal.documents import At, Field, Schema, quote, read_json_file
from rcmcal.errors import RcmcalError

#: A measured file larger than this is not an evaluate result.
MAX_BYTES = 10_000_000
#: Plausible magnitudes (high, unit) of a measured result: beyond them, not a measurement.
RANGES = {"rcm_to_tip_mm": (10_000.0, "mm"), "deviation_deg": (180.0, "deg")}
_HINT = "(needs rcm_to_tip_mm and deviation_deg, the JSON of `rcmcal evaluate`)"
#: The two keys of an ``rcmcal evaluate`` result that an update reads (the rest is left).
RESULT = Schema(
    tuple(Field(k, "number", unit, -high, high, hint=_HINT) for k, (high, unit) in RANGES.items()),
    what="an `rcmcal evaluate` result",
    others=True,
)
KEYS = RESULT.keys


def _read_json(file: Path) -> Any:
    return read_json_file(file, "measurement file", RcmcalError, limit=MAX_BYTES)


def read_measured(
    items: Sequence[str], planes: Sequence[str], rcm_distance_mm: float
) -> dict[str, PlaneResidual]:
    """``{plane: PlaneResidual}`` from ``PLANE=FILE`` or ``FILE`` items (``rcm_distance_mm``: the
    target RCM distance from the tip). Raises RcmcalError naming the file, key and value."""
    errors: dict[str, PlaneResidual] = {}
    for item in items:
        plane, _, path = item.partition("=") if "=" in item else ("", "", item)
        file = Path(path)
        doc = _read_json(file)
        entries = {plane: doc} if plane else doc
        if not isinstance(entries, dict):
            raise RcmcalError(f"{file}: expected an `rcmcal evaluate` result or {{PLANE: result}}")
        for name, result in entries.items():
            if name not in planes:
                raise RcmcalError(
                    f"{file}: unknown plane {quote(str(name)[:40])} (protocol planes: {', '.join(planes)})"
                )
            if name in errors:
                raise RcmcalError(f"{file}: plane {name} is measured twice")
            values = RESULT.read(result, At(f"{file}: plane {name}", RcmcalError))
            rcm, deviation = (values[k] for k in KEYS)
            errors[name] = PlaneResidual(rcm - rcm_distance_mm, deviation)
    return errors
