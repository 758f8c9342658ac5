"""Which parameter outside the instrument looks like the error a calibration cannot explain."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from rcmcal.analysis.protocol import Protocol
from rcmcal.calibration.update import PlaneResidual

#: A non-instrument parameter "looks like" the remaining error when its sensitivity column,
#: outside the instrument parameters' span, is this parallel to it (cosine).
SUSPECT_COSINE = 0.95


def likely_causes(
    protocol: Protocol, errors: Mapping[str, PlaneResidual], most: int = 3
) -> list[str]:
    """Display names of non-instrument parameters whose effect (from the protocol's sensitivity
    matrix, outside the span of the instrument parameters) matches the remaining error's
    pattern; named (aliased) parameters first, then by cosine."""
    sens = protocol.sensitivity
    keep = [i for i, (plane, _) in enumerate(sens.rows) if plane in errors]
    rows = [sens.rows[i] for i in keep]
    scale = protocol.tolerance.scale(rows)
    matrix = sens.array()[keep] / scale[:, None]
    residual = np.array([errors[p].of(q) for p, q in rows]) / scale
    instrument = set(protocol.instrument_parameters)
    inst_cols = matrix[:, [j for j, n in enumerate(sens.parameters) if n in instrument]]
    basis = (
        np.linalg.svd(inst_cols, full_matrices=False)[0]
        if inst_cols.size
        else np.zeros((len(keep), 0))
    )

    def outside(v: np.ndarray) -> np.ndarray:
        return v - basis @ (basis.T @ v)

    r = outside(residual)
    if not np.all(np.isfinite(r)) or np.linalg.norm(r) < 1e-9:
        return []
    scores = []
    for j, name in enumerate(sens.parameters):
        if name in instrument:
            continue
        c = outside(matrix[:, j])
        norm = np.linalg.norm(c)
        if norm > 1e-9:
            cosine = abs(float(c @ r)) / (norm * np.linalg.norm(r))
            if cosine >= SUSPECT_COSINE:
                shown = protocol.display(name)
                scores.append((shown == name, -cosine, shown))
    return [name for _, _, name in sorted(scores)[:most]]


#: Candidates whose residuals (tolerance units) lie within this of the best cannot be told
#: apart by these measurements.
TIED = 0.05


def rank_candidates(
    protocol: Protocol, errors: Mapping[str, PlaneResidual], most: int = 5
) -> list[dict]:
    """``diagnosis``: non-instrument parameters, alone or in pairs, ranked by how well they
    explain every plane's error together with the instrument parameters (a least-squares fit
    over the protocol's sensitivity matrix, rows scaled by the tolerance), best first:
    ``[{parameters, residual_mm, residual_deg, tied}]``, the residuals the largest that the
    fit leaves in any plane (mm, degrees); ``tied``: it cannot be told apart from the best."""
    sens = protocol.sensitivity
    keep = [i for i, (plane, _) in enumerate(sens.rows) if plane in errors]
    rows = [sens.rows[i] for i in keep]
    scale = protocol.tolerance.scale(rows)
    matrix = sens.array()[keep] / scale[:, None]
    residual = np.array([errors[p].of(q) for p, q in rows]) / scale
    if not np.all(np.isfinite(residual)):
        return []
    instrument = set(protocol.instrument_parameters)
    inst = [j for j, n in enumerate(sens.parameters) if n in instrument]
    others = [
        j
        for j, n in enumerate(sens.parameters)
        if n not in instrument and np.linalg.norm(matrix[:, j]) > 1e-9
    ]
    sets = [(j,) for j in others] + [(a, b) for i, a in enumerate(others) for b in others[i + 1 :]]
    ranked = []
    for combo in sets:
        cols = matrix[:, inst + list(combo)]
        x = np.linalg.lstsq(cols, residual, rcond=None)[0]
        left = (residual - cols @ x) * scale
        mm = max((abs(v) for v, (_, q) in zip(left, rows) if q == "position_mm"), default=0.0)
        deg = max((abs(v) for v, (_, q) in zip(left, rows) if q != "position_mm"), default=0.0)
        norm = float(np.linalg.norm(left / scale))
        named = sum(protocol.display(sens.parameters[j]) == sens.parameters[j] for j in combo)
        ranked.append((round(norm, 6), len(combo), named, combo, float(mm), float(deg)))
    # ties (as good a fit): fewer parameters first, then the robot's named (aliased) ones
    ranked.sort(key=lambda r: (round(r[0] / TIED), r[1], r[2], r[0]))
    if not ranked:
        return []
    best = min(r[0] for r in ranked)
    return [
        {
            "parameters": [protocol.display(sens.parameters[j]) for j in combo],
            "residual_mm": mm,
            "residual_deg": deg,
            "tied": norm - best <= TIED,
        }
        for norm, _, _, combo, mm, deg in ranked[:most]
    ]
