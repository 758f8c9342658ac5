"""Which lens distortion model the board views support: chosen by held-out evidence.

Fitting OpenCV's full model to views of a lens without distortion gives spurious k2 and k3 that
cancel near the board corners and bend the frame's edges by several pixels. So each candidate
model of :data:`MODEL_NAMES`, from none to the rational one, is fitted with views held out
(k-fold over the views); each held-out view is posed with ``solvePnP`` under the fitted
intrinsics and its reprojection error measured. Each model is also fitted to every view, and a
model whose distortion is not invertible over the frame (it folds inside it) is refused with the
reason. The simplest *valid* model whose held-out RMS is within :data:`HOLDOUT_TOLERANCE` of the
best valid one is chosen; ``forced`` picks one by name instead.

The folds do not depend on the order the views were given in: the views are sorted by a digest
of their corners (:func:`canonical_order`) before anything is fitted.

The choice's own uncertainty (docs/vision.md, "Lens models"): the models whose held-out RMS is
within one standard error (over the folds) of the best valid one are *plausible*;
:func:`model_spread` is, per intrinsic, the largest distance of a plausible model's value from
the chosen one's, over 3. Added in quadrature to the chosen fit's own sigma it makes the
reported 3-sigma interval cover every plausible model's principal point and focal lengths.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

#: A simpler model is kept when its held-out RMS is within this factor (plus 0.005 px) of the best.
HOLDOUT_TOLERANCE = 1.05
#: Folds of the hold-out check (at most one per view).
FOLDS = 5
#: The candidate models, simplest first (the names ``--model`` takes).
MODEL_NAMES = ("pinhole", "k1", "k1k2", "k1k2p", "opencv5", "rational")
#: What each model fits, for people.
MODEL_MEANING = {
    "pinhole": "no distortion",
    "k1": "radial k1",
    "k1k2": "radial k1 k2",
    "k1k2p": "radial k1 k2, tangential p1 p2",
    "opencv5": "OpenCV's 5 coefficients k1 k2 p1 p2 k3 (ROS plumb_bob)",
    "rational": "OpenCV's rational model, 8 coefficients (ROS rational_polynomial)",
}


def model_flags(name: str) -> int:
    """OpenCV's ``calibrateCamera`` flags of a model of :data:`MODEL_NAMES`."""
    import cv2

    zero_tangent = getattr(cv2, "CALIB_ZERO_TANGENT_DIST", 8)
    return {
        "pinhole": cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3 | zero_tangent,
        "k1": cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3 | zero_tangent,
        "k1k2": cv2.CALIB_FIX_K3 | zero_tangent,
        "k1k2p": cv2.CALIB_FIX_K3,
        "opencv5": 0,
        "rational": cv2.CALIB_RATIONAL_MODEL,
    }[name]


def canonical_order(image_points: list[np.ndarray]) -> list[int]:
    """Indices of the views sorted by the SHA-256 of their corners (px, float64): the same
    views in any order give the same order, so the same folds and the same fit."""
    digests = [
        hashlib.sha256(np.ascontiguousarray(p, np.float64).tobytes()).hexdigest()
        for p in image_points
    ]
    return sorted(range(len(image_points)), key=lambda i: (digests[i], i))


@dataclass
class Candidate:
    """One model's evidence: held-out RMS (px) overall and per fold, the fit on every view
    (K, distortion, RMS px, sigmas) and why it was refused (empty: valid)."""

    name: str
    holdout_rms_px: float = float("inf")
    fold_rms_px: list[float] = field(default_factory=list)
    fit: tuple | None = None
    sigmas: dict[str, float] = field(default_factory=dict)
    refused: str = ""

    @property
    def standard_error_px(self) -> float:
        """Standard error of the held-out RMS over the folds (px)."""
        f = np.asarray(self.fold_rms_px, float)
        if f.size < 2 or not np.all(np.isfinite(f)):
            return 0.0
        return float(np.std(f, ddof=1) / np.sqrt(f.size))

    @property
    def K(self) -> np.ndarray:
        assert self.fit is not None
        return self.fit[1]

    def to_json(self) -> dict:
        doc: dict = {
            "model": self.name,
            "fits": MODEL_MEANING[self.name],
            "cv_rms_px": _finite(self.holdout_rms_px),
            "cv_rms_se_px": self.standard_error_px,
            "refused": self.refused or None,
        }
        if self.fit is not None:
            K = self.K
            doc.update(
                rms_px=float(self.fit[0]),
                fx=float(K[0, 0]),
                fy=float(K[1, 1]),
                cx=float(K[0, 2]),
                cy=float(K[1, 2]),
                **{f"{k}_std": float(self.sigmas.get(k, 0.0)) for k in ("fx", "fy", "cx", "cy")},
                dist_coeffs=[float(v) for v in np.asarray(self.fit[2]).ravel()],
            )
        return doc


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


@dataclass(frozen=True)
class LensChoice:
    """The chosen model, how it was chosen (``"held-out evidence"`` or ``"--model"``), every
    candidate and the plausible ones (within one standard error of the best valid)."""

    name: str
    flags: int
    how: str
    candidates: dict[str, Candidate]
    plausible: tuple[str, ...]

    @property
    def chosen(self) -> Candidate:
        return self.candidates[self.name]

    @property
    def holdout_rms_px(self) -> float:
        return self.chosen.holdout_rms_px


def calibrate(obj: list, img: list, size: tuple[int, int], flags: int, extended: bool = False):
    """OpenCV's calibration (None when it fails): (rms, K, dist, rvecs, tvecs[, std, per_view])."""
    import cv2

    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-12)
    K0 = np.eye(3)  # CALIB_FIX_ASPECT_RATIO keeps its fx / fy (1)
    try:
        if extended:
            rms, K, dist, rvecs, tvecs, std, _, per_view = cv2.calibrateCameraExtended(
                obj, img, size, K0, None, flags=flags, criteria=crit
            )
            out = (rms, K, dist, rvecs, tvecs, np.asarray(std, float).ravel(), per_view)
        else:
            out = cv2.calibrateCamera(obj, img, size, K0, None, flags=flags, criteria=crit)
    except cv2.error:
        return None
    rms, K = out[0], out[1]
    if not np.isfinite(rms) or K[0, 0] <= 0 or K[1, 1] <= 0:
        return None
    return (float(rms), *out[1:])


def _holdout(obj: list, img: list, size: tuple[int, int], flags: int) -> list[float]:
    """Held-out RMS (px) per fold, k-fold over the views in the given (canonical) order."""
    import cv2

    n = len(obj)
    folds = min(FOLDS, n)
    per_fold = []
    for f in range(folds):
        test = [i for i in range(n) if i % folds == f]
        train = [i for i in range(n) if i % folds != f]
        if len(train) < 3:
            continue
        fit = calibrate([obj[i] for i in train], [img[i] for i in train], size, flags)
        if fit is None:
            return [float("inf")]
        _, K, dist, _, _ = fit
        sq, count = 0.0, 0
        for i in test:
            ok, rvec, tvec = cv2.solvePnP(obj[i], img[i], K, dist)
            if not ok:
                return [float("inf")]
            proj, _ = cv2.projectPoints(obj[i], rvec, tvec, K, dist)
            sq += float(np.sum((proj - img[i]) ** 2))
            count += len(obj[i])
        per_fold.append(float(np.sqrt(sq / count)))
    return per_fold


def _pooled(per_fold: list[float]) -> float:
    """The RMS over every held-out point (folds hold nearly equal point counts)."""
    if not per_fold or not np.all(np.isfinite(per_fold)):
        return float("inf")
    return float(np.sqrt(np.mean(np.square(per_fold))))


def choose_lens_model(
    obj: list,
    img: list,
    size: tuple[int, int],
    *,
    extra_flags: int = 0,
    forced: str | None = None,
    check: Callable[[tuple], str] | None = None,
    sigmas_of: Callable[[tuple], dict[str, float]] | None = None,
) -> LensChoice:
    """Every candidate's evidence and the choice (see the module docstring).

    ``obj``, ``img``: the views in canonical order (:func:`canonical_order`); ``extra_flags``:
    OpenCV flags added to every model (``CALIB_FIX_ASPECT_RATIO``); ``forced``: a model name;
    ``check(fit)``: why a fit on every view is unusable ("" when usable); ``sigmas_of(fit)``:
    its sigmas by name. Raises ``ValueError`` when no model is valid, or the forced one is not
    (the message gives each reason).
    """
    candidates: dict[str, Candidate] = {}
    for name in MODEL_NAMES:
        flags = model_flags(name) | extra_flags
        cand = Candidate(name)
        cand.fold_rms_px = _holdout(obj, img, size, flags)
        cand.holdout_rms_px = _pooled(cand.fold_rms_px)
        cand.fit = calibrate(obj, img, size, flags, extended=True)
        if cand.fit is None:
            cand.refused = "the fit did not converge"
        elif check is not None:
            cand.refused = check(cand.fit)
        if cand.fit is not None and sigmas_of is not None:
            cand.sigmas = sigmas_of(cand.fit)
        candidates[name] = cand
    valid = [c for c in candidates.values() if not c.refused]
    if forced is not None:
        if candidates[forced].refused:
            raise ValueError(f"--model {forced} is unusable: {candidates[forced].refused}")
        flags = model_flags(forced) | extra_flags
        return LensChoice(forced, flags, "--model", candidates, _plausible(valid))
    if not valid:
        reasons = "; ".join(f"{c.name}: {c.refused}" for c in candidates.values())
        raise ValueError(f"no lens model fits these views ({reasons})")
    scored = [c for c in valid if np.isfinite(c.holdout_rms_px)]
    if not scored:  # too few views to hold any out: the fullest valid model but the rational
        name = [c.name for c in valid if c.name != "rational" or len(valid) == 1][-1]
        flags = model_flags(name) | extra_flags
        return LensChoice(name, flags, "no views to hold out", candidates, (name,))
    best = min(c.holdout_rms_px for c in scored)
    chosen = next(c for c in scored if c.holdout_rms_px <= HOLDOUT_TOLERANCE * best + 0.005)
    flags = model_flags(chosen.name) | extra_flags
    return LensChoice(chosen.name, flags, "held-out evidence", candidates, _plausible(valid))


def _plausible(valid: list[Candidate]) -> tuple[str, ...]:
    """The valid models within one standard error (over the folds) of the best held-out RMS."""
    scored = [c for c in valid if np.isfinite(c.holdout_rms_px)]
    if not scored:
        return ()
    best = min(scored, key=lambda c: c.holdout_rms_px)
    limit = best.holdout_rms_px + best.standard_error_px
    return tuple(c.name for c in scored if c.holdout_rms_px <= limit)


def model_spread(choice: LensChoice) -> dict[str, float]:
    """Per intrinsic (``fx fy cx cy``, px): the largest distance of a plausible model's value
    from the chosen model's, over 3 (a 3-sigma interval then reaches it)."""
    K = choice.chosen.K
    names = {"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "cy": (1, 2)}
    spread = dict.fromkeys(names, 0.0)
    for name in choice.plausible:
        cand = choice.candidates[name]
        if cand.fit is None:
            continue
        for key, ij in names.items():
            spread[key] = max(spread[key], abs(float(cand.K[ij] - K[ij])) / 3.0)
    return spread


def with_model_spread(sigmas: dict[str, float], choice: LensChoice) -> dict[str, float]:
    """The fit's sigmas with :func:`model_spread` added in quadrature to fx, fy, cx, cy."""
    out = dict(sigmas)
    for key, spread in model_spread(choice).items():
        out[key] = float(np.hypot(out.get(key, 0.0), spread))
    return out


def candidates_for_file(choice: LensChoice) -> dict:
    """Each candidate's cross-validated RMS and standard error, principal point and sigmas (px)
    and why it was refused, for the camera file."""
    out: dict = {}
    keys = ("cv_rms_px", "cv_rms_se_px", "cx", "cx_std", "cy", "cy_std", "refused")
    for cand in choice.candidates.values():
        doc = cand.to_json()
        out[cand.name] = {k: doc[k] for k in keys if doc.get(k) is not None}
    return out
