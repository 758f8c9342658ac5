"""Which lens distortion model the board views support: chosen by held-out evidence.

Fitting OpenCV's full five-coefficient model to views of a lens without distortion gives
spurious k2 and k3 that cancel near the board corners and bend the frame's edges by several
pixels. So each candidate model, from none to the full one, is fitted with views held out
(k-fold over the views); each held-out view is posed with ``solvePnP`` under the fitted
intrinsics and its reprojection error measured. The simplest model whose held-out error is
within :data:`HOLDOUT_TOLERANCE` of the best is chosen.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: A simpler model is kept when its held-out RMS is within this factor (plus 0.005 px) of the best.
HOLDOUT_TOLERANCE = 1.05
#: Folds of the hold-out check (at most one per view).
FOLDS = 5


def _flags() -> dict[str, int]:
    import cv2

    zero_tangent = getattr(cv2, "CALIB_ZERO_TANGENT_DIST", 8)
    return {
        "none": cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3 | zero_tangent,
        "k1": cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3 | zero_tangent,
        "k1 k2": cv2.CALIB_FIX_K3 | zero_tangent,
        "k1 k2 p1 p2": cv2.CALIB_FIX_K3,
        "k1 k2 p1 p2 k3": 0,
    }


@dataclass(frozen=True)
class LensChoice:
    """The chosen distortion model: its name, calibration flags and held-out RMS (px)."""

    name: str
    flags: int
    holdout_rms_px: float
    holdout_by_model: dict[str, float]


def _calibrate(obj: list, img: list, size: tuple[int, int], flags: int) -> tuple | None:
    import cv2

    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-12)
    try:
        rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(
            obj, img, size, None, None, flags=flags, criteria=crit
        )
    except cv2.error:
        return None
    if not np.isfinite(rms) or K[0, 0] <= 0 or K[1, 1] <= 0:
        return None
    return float(rms), K, dist, rvecs, tvecs


def _holdout_rms(obj: list, img: list, size: tuple[int, int], flags: int) -> float:
    """RMS reprojection error (px) of held-out views, k-fold over the views."""
    import cv2

    n = len(obj)
    folds = min(FOLDS, n)
    sq, count = 0.0, 0
    for f in range(folds):
        test = [i for i in range(n) if i % folds == f]
        train = [i for i in range(n) if i % folds != f]
        if len(train) < 3:
            continue
        fit = _calibrate([obj[i] for i in train], [img[i] for i in train], size, flags)
        if fit is None:
            return float("inf")
        _, K, dist, _, _ = fit
        for i in test:
            ok, rvec, tvec = cv2.solvePnP(obj[i], img[i], K, dist)
            if not ok:
                return float("inf")
            proj, _ = cv2.projectPoints(obj[i], rvec, tvec, K, dist)
            sq += float(np.sum((proj - img[i]) ** 2))
            count += len(obj[i])
    return float(np.sqrt(sq / count)) if count else float("inf")


def choose_lens_model(obj: list, img: list, size: tuple[int, int]) -> LensChoice:
    """The simplest distortion model the views support (see the module docstring)."""
    flags = _flags()
    scores = {name: _holdout_rms(obj, img, size, f) for name, f in flags.items()}
    best = min(scores.values())
    if not np.isfinite(best):  # too few views to hold any out: the full model, as OpenCV
        return LensChoice("k1 k2 p1 p2 k3", 0, best, scores)
    for name, f in flags.items():  # from the simplest
        if scores[name] <= HOLDOUT_TOLERANCE * best + 0.005:
            return LensChoice(name, f, scores[name], scores)
    raise AssertionError("unreachable: the best model passes its own test")
