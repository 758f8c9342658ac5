"""The measured JSON of ``rcmcal update``: ``rcmcal evaluate`` results, validated.

Each item is ``PLANE=FILE`` (one ``evaluate`` result) or ``FILE`` holding ``{PLANE: result}``.
A result needs ``rcm_to_tip_mm`` (mm) and ``deviation_deg`` (degrees), real finite numbers.
Errors name the file, the key and the value.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rcmcal.calibration.update import PlaneResidual
from rcmcal.errors import RcmcalError

#: A measured file larger than this is not an evaluate result.
MAX_BYTES = 10_000_000
KEYS = ("rcm_to_tip_mm", "deviation_deg")


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows")


def _read_json(file: Path) -> Any:
    if not file.is_file():
        raise RcmcalError(f"measurement file not found: {file}")
    if file.stat().st_size > MAX_BYTES:
        raise RcmcalError(
            f"{file}: larger than {MAX_BYTES // 1_000_000} MB, not an evaluate result"
        )
    try:
        return json.loads(file.read_text(encoding="utf-8"), parse_constant=_refuse_constant)
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        first = (str(exc).splitlines() or [type(exc).__name__])[0]
        raise RcmcalError(f"{file}: not JSON ({first})") from None


def _value(file: Path, plane: str, result: Any, key: str) -> float:
    if not isinstance(result, dict):
        raise RcmcalError(
            f"{file}: plane {plane}: expected an `rcmcal evaluate` result (a mapping), "
            f"got {type(result).__name__}"
        )
    if key not in result:
        raise RcmcalError(
            f"{file}: plane {plane}: {key} missing (needs rcm_to_tip_mm and deviation_deg, "
            "the JSON of `rcmcal evaluate`)"
        )
    value = result[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise RcmcalError(f"{file}: plane {plane}: {key}: expected a finite number, got {value!r}")
    return float(value)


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
                    f"{file}: unknown plane {str(name)[:40]!r} (protocol planes: {', '.join(planes)})"
                )
            if name in errors:
                raise RcmcalError(f"{file}: plane {name} is measured twice")
            rcm, deviation = (_value(file, name, result, k) for k in KEYS)
            errors[name] = PlaneResidual(rcm - rcm_distance_mm, deviation)
    return errors
