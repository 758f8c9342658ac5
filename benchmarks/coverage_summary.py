"""The figures of ``benchmarks/uncertainty_coverage.py`` from its rows: coverage, the 95th
percentile of ``|error| / U``, the errors and U, the camera calibration's own error, and the
prediction's ratio to the measured u, pooled and per way, state, robot and plane."""

from __future__ import annotations

import numpy as np

from rcmcal.uncertainty.predict import SHOULDER_BIAS_PX

WAYS = ("file", "hand")


def _figures(readings: list[dict]) -> dict:
    n = len(readings)
    if not n:
        return {"maneuvers": 0}
    out: dict = {"maneuvers": n}
    for q in ("mm", "deg"):
        err = np.array([abs(r[f"error_{q}"]) for r in readings])
        big_u = np.array([r[f"U_{q}"] for r in readings])
        out[f"coverage_{q}"] = float(np.mean(err <= big_u))
        out[f"p95_error_over_U_{q}"] = float(np.percentile(err / big_u, 95))
        out[f"median_abs_error_{q}"] = float(np.median(err))
        out[f"median_U_{q}"] = float(np.median(big_u))
    out["coverage_both"] = float(np.mean([r["covered_mm"] and r["covered_deg"] for r in readings]))
    ratio = np.array([r["predicted_u_mm"] / r["u_mm"] for r in readings])
    out["predicted_over_measured_u_mm"] = float(np.median(ratio))
    out["prediction_within_30_percent"] = float(np.mean(np.abs(ratio - 1) <= 0.3))
    line = np.array([_predicted_line_mm(r) / r["components"]["line_fit"][0] for r in readings])
    out["predicted_over_measured_line_fit_mm"] = float(np.median(line))
    out["line_fit_prediction_within_30_percent"] = float(np.mean(np.abs(line - 1) <= 0.3))
    return out


def _predicted_line_mm(reading: dict) -> float:
    """The prediction's line-fit term: its u without its segmentation term (the prediction
    holds those two, the segmentation ``SHOULDER_BIAS_PX`` times the pixel size)."""
    seg = SHOULDER_BIAS_PX * reading["pixel_size_mm"]
    return float(np.sqrt(max(reading["predicted_u_mm"] ** 2 - seg**2, 0.0)))


def _components(readings: list[dict]) -> dict:
    """Each component's median (mm, deg) over the readings."""
    names = sorted({k for r in readings for k in r["components"]})
    return {
        k: [
            float(np.median([r["components"][k][i] for r in readings if k in r["components"]]))
            for i in (0, 1)
        ]
        for k in names
    }


def summary(rows: list[dict]) -> dict:
    out: dict = {"maneuvers": len(rows)}
    for way in WAYS:
        readings = [r[way] for r in rows]
        part = {"pooled": _figures(readings), "median_components": _components(readings)}
        for key in ("state", "robot", "plane", "look"):
            for value in sorted({r[key] for r in rows}):
                subset = [r[way] for r in rows if r[key] == value]
                part[f"{key}={value}"] = _figures(subset)
        out[way] = part
    cam_mm = np.abs([r["camera_error_mm"] for r in rows])
    cam_deg = np.abs([r["camera_error_deg"] for r in rows])
    u_cam = [r["file"]["components"].get("camera_intrinsics", [0.0, 0.0]) for r in rows]
    out["camera_calibration_error"] = {
        "median_abs_mm": float(np.median(cam_mm)),
        "p95_abs_mm": float(np.percentile(cam_mm, 95)),
        "median_abs_deg": float(np.median(cam_deg)),
        "p95_abs_deg": float(np.percentile(cam_deg, 95)),
        "median_component_mm": float(np.median([c[0] for c in u_cam])),
        "median_component_deg": float(np.median([c[1] for c in u_cam])),
        "focal_error_rel_median_abs": float(
            np.median([abs(r["camera_file"]["focal_error_rel"]) for r in rows])
        ),
    }
    return out
