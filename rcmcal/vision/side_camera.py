"""The needle's depth through the other camera, offline: ``rcmcal evaluate --side``.

A lab that recorded both cameras' frames of a maneuver (two folders, or two topics of a bag)
measures the plane camera's RCM on the plane at the needle's depth that the side camera sees,
exactly as the calibration loop does (:func:`rcmcal.drivers.feed.evaluate_with_depth`):
the same observations, :func:`rcmcal.vision.needle_offset.needle_offset` on the frame pairs,
the plane's observations measured on the plane moved to that depth, ``depth_correction`` in
the result.

Frame pairs: by time stamp where both sources carry one (a folder's ``frames.json`` rows,
``host_time_s``, the host clock both cameras of one recording share; a bag's header stamps),
each plane frame with the side frame nearest in time, when that is within half the side's median
frame interval; otherwise by order, as the loop pairs them (frame ``i`` of ``n`` with the frame
at the same position of ``m``). The result's ``side`` entry says which (``pairing``: "time_stamp"
or "order"), how many pairs and how many plane frames found no side frame.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rcmcal.errors import RcmcalError
from rcmcal.vision.camera_model import CameraModel
from rcmcal.vision.needle_offset import MIN_PAIRS, NeedleOffset, needle_offset, pair_indices
from rcmcal.vision.observation import FrameObservation


class SideCameraError(RcmcalError):
    """The side camera's frames cannot give the depth (named reason)."""


def folder_stamps(folder: str | os.PathLike, names: Sequence[str]) -> list[float | None] | None:
    """Each named frame's ``host_time_s`` from ``folder/frames.json`` (``rcmcal record``'s);
    None when the folder has no such file or a frame has no stamp there."""
    path = Path(folder) / "frames.json"
    if not path.is_file():
        return None
    try:
        rows = json.loads(path.read_text(encoding="utf-8")).get("frames", [])
        by_file = {str(r["file"]): r.get("host_time_s") for r in rows if isinstance(r, dict)}
    except (OSError, ValueError, KeyError, AttributeError, TypeError):
        raise SideCameraError(
            f"{path}: not a frames.json document (rows with file names)"
        ) from None
    stamps = [by_file.get(name) for name in names]
    if any(not isinstance(s, (int, float)) or not np.isfinite(s) for s in stamps):
        return None
    return [float(s) for s in stamps]


def match_frames(
    plane_stamps: Sequence[float] | None, side_stamps: Sequence[float] | None, n: int, m: int
) -> tuple[list[tuple[int, int]], str, int]:
    """(Frame pairs (plane index, side index), "time_stamp" or "order", plane frames left
    without a side frame). See the module docstring."""
    if n <= 0 or m <= 0:
        return [], "order", n
    if plane_stamps is None or side_stamps is None:
        return pair_indices(n, m), "order", 0
    side = np.asarray(side_stamps, float)
    order = np.argsort(side, kind="stable")
    sorted_side = side[order]
    step = float(np.median(np.diff(sorted_side))) if m > 1 else np.inf
    tolerance = 0.5 * step if np.isfinite(step) and step > 0 else np.inf
    pairs = []
    for i, t in enumerate(plane_stamps):
        k = int(np.searchsorted(sorted_side, t))
        near = [c for c in (k - 1, k) if 0 <= c < m]
        best = min(near, key=lambda c: abs(sorted_side[c] - t))
        if abs(sorted_side[best] - t) <= tolerance:
            pairs.append((i, int(order[best])))
    return pairs, "time_stamp", n - len(pairs)


def side_offset(
    plane_obs: Sequence[FrameObservation | None],
    plane_model: CameraModel,
    side_obs: Sequence[FrameObservation | None],
    side_model: CameraModel,
    pairs: Sequence[tuple[int, int]],
    side: str = "side",
    matched_by: str = "order",
) -> NeedleOffset:
    """The depth of :func:`needle_offset` on the given frame pairs (lists put in pair order, so
    that its own pairing is the identity), ``matched_by`` as the pairs were made."""
    if len(pairs) < MIN_PAIRS:
        raise SideCameraError(
            f"the needle's depth through camera {side} needs {MIN_PAIRS} matched frame pairs, "
            f"got {len(pairs)}"
        )
    a = [plane_obs[i] for i, _ in pairs]
    b = [side_obs[j] for _, j in pairs]
    from dataclasses import replace

    return replace(needle_offset(a, plane_model, b, side_model, side), matched_by=matched_by)


def check_side_models(plane_model: Any, side_model: Any, plane_file: str, side_file: str) -> None:
    """Both camera files must be camera models with a rig pose (one line otherwise)."""
    for model, name in ((plane_model, plane_file), (side_model, side_file)):
        if not isinstance(model, CameraModel) or not model.has_rig_pose:
            raise SideCameraError(
                f"{name}: no rig pose (rig_rvec, rig_tvec): --side needs both camera files in "
                "one rig frame (rcmcal camera-calibrate --stereo writes them)"
            )


def side_entry(source: str, pairing: str, pairs: int, unmatched: int, frames: int) -> dict:
    """The result's ``side`` entry."""
    return {
        "source": source,
        "pairing": pairing,
        "pairs": pairs,
        "plane_frames_unmatched": unmatched,
        "side_frames": frames,
    }


def _observe(folder: str | os.PathLike, model: CameraModel, plane_map: Any, run: dict, what: str):
    """(image files, readable names, observations, warnings, extra rejections) of a folder."""
    from rcmcal.vision.evaluate import _check_files
    from rcmcal.vision.frames import VisionInputError, list_frames
    from rcmcal.vision.parallel import observe_files, resolve_workers

    try:
        paths = list_frames(folder)
    except VisionInputError as exc:
        raise SideCameraError(f"{what}: {exc}") from None
    results = observe_files(
        paths,
        run["segmenter"],
        plane_map.lens,
        (model.width, model.height),
        resolve_workers(run["workers"], run["segmenter"]),
        run["follow"],
        run["on_frame"],
    )
    observations, warnings, extra = _check_files(folder, paths, results, model)
    names = [p.name for p, (shape, _) in zip(paths, results) if shape is not None]
    return paths, names, observations, warnings, extra


def _precheck(folder: str | os.PathLike, side_folder: str | os.PathLike) -> None:
    """Before any frame is decoded: the side folder has frames and, where both folders carry
    time stamps, enough of them match."""
    from rcmcal.vision.frames import VisionInputError, list_frames

    try:
        names = [p.name for p in list_frames(folder)]
        side_names = [p.name for p in list_frames(side_folder)]
    except VisionInputError as exc:
        raise SideCameraError(f"--side: {exc}") from None
    stamps, side_stamps = folder_stamps(folder, names), folder_stamps(side_folder, side_names)
    if stamps is not None and side_stamps is not None:
        pairs, _, unmatched = match_frames(stamps, side_stamps, len(names), len(side_names))
        if len(pairs) < MIN_PAIRS:
            raise SideCameraError(
                f"the needle's depth through the other camera needs {MIN_PAIRS} matched frame "
                f"pairs: {unmatched} of the {len(names)} frames of {folder} have no frame of "
                f"{side_folder} within half a frame interval (frames.json host_time_s)"
            )


def evaluate_folders(
    folder: str | os.PathLike,
    side_folder: str | os.PathLike,
    *,
    segmenter: Any,
    camera: CameraModel,
    side_camera: CameraModel,
    needle_length_mm: float,
    needle_diameter_mm: float | None = None,
    hub_diameter_mm: float | None = None,
    workers: int | None = None,
    follow: bool = True,
    on_frame: Any = None,
    bootstrap_samples: int | None = None,
    side_name: str = "side",
) -> dict[str, Any]:
    """``rcmcal evaluate DIR --camera A --side DIR_B --side-camera B``: the plane camera's
    result on the plane at the depth the side camera measured (see the module docstring)."""
    from rcmcal.vision.evaluate import (
        BOOTSTRAP_SAMPLES,
        _check_length,
        evaluate_observations,
        plane_map_for,
    )
    from rcmcal.vision.needle_depth import NEEDLE_DIAMETER_MM

    check_side_models(camera, side_camera, "--camera", "--side-camera")
    _check_length(needle_length_mm)
    plane_map = plane_map_for(None, camera, hub_diameter_mm)
    side_map = plane_map_for(None, side_camera, None)
    run = {"segmenter": segmenter, "workers": workers, "follow": follow, "on_frame": on_frame}
    _precheck(folder, side_folder)
    paths, names, obs, warnings, extra = _observe(folder, camera, plane_map, run, "DIR")
    run["on_frame"] = None
    _, s_names, s_obs, s_warnings, _ = _observe(side_folder, side_camera, side_map, run, "--side")
    pairs, pairing, unmatched = match_frames(
        folder_stamps(folder, names), folder_stamps(side_folder, s_names), len(obs), len(s_obs)
    )
    offset = side_offset(obs, camera, s_obs, side_camera, pairs, side_name, pairing)
    warnings = warnings + [f"side camera: {w}" for w in s_warnings]
    if unmatched:
        warnings.append(
            f"{unmatched} of {len(obs)} frames have no side frame within half a frame "
            "interval; the depth is measured on the other pairs"
        )
    result = evaluate_observations(
        obs,
        needle_length_mm=needle_length_mm,
        frames_total=len(paths),
        extra_rejections=extra,
        warnings=warnings,
        bootstrap_samples=BOOTSTRAP_SAMPLES if bootstrap_samples is None else bootstrap_samples,
        plane_map=plane_map.at_depth(offset.depth_mm),
        needle_diameter_mm=NEEDLE_DIAMETER_MM if needle_diameter_mm is None else needle_diameter_mm,
    )
    result["depth_correction"] = offset.as_dict()
    result["side"] = side_entry(str(side_folder), pairing, len(pairs), unmatched, len(s_obs))
    return result
