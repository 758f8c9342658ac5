"""Which parameter outside the instrument looks like the error a calibration cannot explain."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from rcmcal.analysis.protocol import Protocol
from rcmcal.calibration.diagnosis_groups import equivalents, plausible_size
from rcmcal.calibration.update import PlaneResidual
from rcmcal.robot.model import RobotModel
from rcmcal.robot.spec import ArmAccuracy

#: A non-instrument parameter "looks like" the remaining error when its sensitivity column,
#: outside the instrument parameters' span, is this parallel to it (cosine).
SUSPECT_COSINE = 0.95


def _scaled_system(
    protocol: Protocol, errors: Mapping[str, PlaneResidual]
) -> tuple[list[tuple[str, str]], np.ndarray, np.ndarray, np.ndarray]:
    """The sensitivity rows of the planes in ``errors``, their tolerance scale, and the
    sensitivity matrix and the errors divided by it (tolerance units)."""
    sens = protocol.sensitivity
    keep = [i for i, (plane, _) in enumerate(sens.rows) if plane in errors]
    rows = [sens.rows[i] for i in keep]
    scale = protocol.tolerance.scale(rows)
    matrix = sens.array()[keep] / scale[:, None]
    residual = np.array([errors[p].of(q) for p, q in rows]) / scale
    return rows, scale, matrix, residual


def likely_causes(
    protocol: Protocol, errors: Mapping[str, PlaneResidual], most: int = 3
) -> list[str]:
    """Display names of non-instrument parameters whose effect (from the protocol's sensitivity
    matrix, outside the span of the instrument parameters) matches the remaining error's
    pattern; named (aliased) parameters first, then by cosine."""
    sens = protocol.sensitivity
    rows, _, matrix, residual = _scaled_system(protocol, errors)
    instrument = set(protocol.instrument_parameters)
    inst_cols = matrix[:, [j for j, n in enumerate(sens.parameters) if n in instrument]]
    basis = (
        np.linalg.svd(inst_cols, full_matrices=False)[0]
        if inst_cols.size
        else np.zeros((len(rows), 0))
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
    protocol: Protocol,
    errors: Mapping[str, PlaneResidual],
    most: int = 5,
    model: RobotModel | None = None,
    accuracy: ArmAccuracy | None = None,
) -> list[dict]:
    """``diagnosis``: non-instrument parameters, alone or in pairs, ranked by how well they
    explain every plane's error together with the instrument parameters (a least-squares fit
    over the protocol's sensitivity matrix, rows scaled by the tolerance), best first.

    Each entry: ``parameters`` (display names); ``equivalent`` (``{parameter: [the origin
    rotations that are the same error]}``, :func:`~.diagnosis_groups.equivalents`, given
    ``model``); ``sizes`` (``{parameter: the error the fit needs}``, in ``units``: mm or deg);
    ``class_multiple`` (those sizes in units of each one's plausible size,
    :func:`~.diagnosis_groups.plausible_size`, root-sum-square; the plausible size is 1 mm or
    1 degree without ``model``); ``residual_mm``, ``residual_deg`` (the largest the fit leaves
    in any plane); ``tied`` (the measurements cannot tell it from the best: within
    :data:`TIED` tolerance units). Tied candidates come first: single parameters, then the
    smallest ``class_multiple`` (the most plausible), then the robot's named (aliased) ones;
    the rest by residual. A pair's fit is the one of smallest ``class_multiple``."""
    sens = protocol.sensitivity
    rows, scale, matrix, residual = _scaled_system(protocol, errors)
    if not np.all(np.isfinite(residual)):
        return []
    names = sens.parameters
    instrument = set(protocol.instrument_parameters)
    groups = equivalents(model, names) if model is not None else {}
    merged = {name for same in groups.values() for name in same}
    inst = [j for j, n in enumerate(names) if n in instrument]
    others = [
        j
        for j, n in enumerate(names)
        if n not in instrument and n not in merged and np.linalg.norm(matrix[:, j]) > 1e-9
    ]
    accuracy = accuracy or ArmAccuracy()
    plausible = {
        j: plausible_size(model, names[j], accuracy) if model is not None else 1.0 for j in others
    }
    sets = [(j,) for j in others] + [(a, b) for i, a in enumerate(others) for b in others[i + 1 :]]
    fits = [_fit(matrix, residual, scale, rows, inst, combo, plausible) for combo in sets]
    if not fits:
        return []
    best = min(f["norm"] for f in fits)
    for f in fits:
        f["tied"] = f["norm"] - best <= TIED
        f["unnamed"] = sum(protocol.display(names[j]) == names[j] for j in f["combo"])
    fits.sort(
        key=lambda f: (
            (0, 0.0, len(f["combo"]), round(f["multiple"], 6), f["unnamed"])
            if f["tied"]
            else (1, f["norm"], len(f["combo"]), round(f["multiple"], 6), f["unnamed"])
        )
    )
    return [_entry(protocol, names, groups, f) for f in fits[:most]]


def _fit(matrix, residual, scale, rows, inst, combo, plausible) -> dict:
    """The instrument parameters and ``combo`` fitted to ``residual`` (tolerance units), the
    candidates' columns in units of their plausible size (so a pair's minimum-norm fit is its
    most plausible one)."""
    sizes = np.array([plausible[j] for j in combo])
    cols = np.hstack([matrix[:, inst], matrix[:, list(combo)] * sizes])
    x = np.linalg.lstsq(cols, residual, rcond=None)[0]
    left = (residual - cols @ x) * scale
    mm = max((abs(v) for v, (_, q) in zip(left, rows) if q == "position_mm"), default=0.0)
    deg = max((abs(v) for v, (_, q) in zip(left, rows) if q != "position_mm"), default=0.0)
    multiples = x[len(inst) :]
    return {
        "combo": combo,
        "norm": float(np.linalg.norm(left / scale)),
        "mm": float(mm),
        "deg": float(deg),
        "values": (multiples * sizes).tolist(),
        "multiple": float(np.linalg.norm(multiples)),
    }


def _entry(protocol: Protocol, names, groups, fit: dict) -> dict:
    shown = [protocol.display(names[j]) for j in fit["combo"]]
    entry = {
        "parameters": shown,
        "sizes": {s: round(v, 6) for s, v in zip(shown, fit["values"])},
        "units": {s: protocol.parameter(names[j]).unit for s, j in zip(shown, fit["combo"])},
        "class_multiple": round(fit["multiple"], 6),
        "residual_mm": fit["mm"],
        "residual_deg": fit["deg"],
        "tied": fit["tied"],
    }
    same = {
        protocol.display(names[j]): [protocol.display(n) for n in groups[names[j]]]
        for j in fit["combo"]
        if names[j] in groups
    }
    if same:
        entry["equivalent"] = same
    return entry
