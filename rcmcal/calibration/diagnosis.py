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
