"""What a failed study sample's error comes from: the largest contributor among its drawn
parameters, an instrument's or the arm's (issue 32).

After the loop, an instrument parameter's remaining error is the physical value less the
calibrated software value; an arm parameter's is its whole drawn error (the loop never moves
it). Each one's contribution is its remaining error times its column of the protocol's
sensitivity (mm of RCM position and degrees of deviation per mm or degree), over the tolerance,
the largest over the planes; the sample's cause is the largest. The row names it
``instrument:NAME`` or ``arm:NAME`` (NAME: the alias, as the tolerances name it).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from rcmcal.robot.model import RobotModel
from rcmcal.study.tolerances import ParameterTolerance

SOURCES = ("instrument", "arm")


def largest_contributor(
    protocol: Any,
    tolerances: Sequence[ParameterTolerance],
    software: RobotModel,
    physical: RobotModel,
    tolerance_mm: float,
    tolerance_deg: float,
) -> str:
    """``instrument:NAME`` or ``arm:NAME`` of the drawn parameter that contributes most to
    the remaining error of ``software`` against ``physical`` (``""`` when none does)."""
    sensitivity = protocol.sensitivity
    matrix = np.abs(sensitivity.array())
    scale = np.array(
        [
            tolerance_mm if quantity == "position_mm" else tolerance_deg
            for _, quantity in sensitivity.rows
        ]
    )
    instrument = set(protocol.instrument_parameters)
    best, best_size = "", 0.0
    for t in tolerances:
        if t.parameter not in sensitivity.parameters:
            continue
        remaining = (physical.values[t.parameter] - software.values[t.parameter]) / t.scale
        column = matrix[:, sensitivity.parameters.index(t.parameter)]
        size = float(np.max(column * abs(remaining) / scale))
        if size > best_size:
            source = "instrument" if t.parameter in instrument else "arm"
            best, best_size = f"{source}:{t.name}", size
    return best


def failure_causes(labels: Sequence[str], samples: int) -> dict[str, Any]:
    """The failures by source and parameter from their ``cause_parameter`` labels:
    ``{instrument: {samples, share, parameters: {NAME: count}}, arm: {...}}``; ``share`` is of
    all ``samples`` (a fraction)."""
    out: dict[str, Any] = {s: {"samples": 0, "share": 0.0, "parameters": {}} for s in SOURCES}
    for label in labels:
        source, _, name = str(label).partition(":")
        if source not in out or not name:
            continue
        entry = out[source]
        entry["samples"] += 1
        entry["parameters"][name] = entry["parameters"].get(name, 0) + 1
    for entry in out.values():
        entry["share"] = entry["samples"] / samples if samples else 0.0
        entry["parameters"] = dict(sorted(entry["parameters"].items(), key=lambda kv: -kv[1]))
    return out
