"""Synthetic tracked poses and the pose files the field writes (for the tracking tests)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

TIP_MM = np.array([12.0, -35.0, 148.0])
PIVOT_MM = np.array([80.0, 40.0, -1400.0])


def pivot_poses(
    count: int = 200,
    noise_mm: float = 0.0,
    spread_rad: float = 0.35,
    seed: int = 0,
    axes: int = 3,
) -> np.ndarray:
    """(count, 4, 4) poses of a tool whose tip ``TIP_MM`` (marker frame) pivots about
    ``PIVOT_MM`` (tracker frame); ``noise_mm`` per axis on the translation; rotations about
    ``axes`` axes (1: about z only)."""
    rng = np.random.default_rng(seed)
    turns = rng.normal(0.0, spread_rad, (count, 3))
    turns[:, axes:] = 0.0
    poses = np.tile(np.eye(4), (count, 1, 1))
    for k, turn in enumerate(turns):
        poses[k, :3, :3] = pin.exp3(turn[[2, 0, 1]] if axes == 1 else turn)
    poses[:, :3, 3] = PIVOT_MM - poses[:, :3, :3] @ TIP_MM + rng.normal(0, noise_mm, (count, 3))
    return poses


def write_matrix_folder(folder: Path, poses: np.ndarray) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for k, pose in enumerate(poses):
        np.savetxt(folder / f"pose_{k}.txt", pose, fmt="%.9f")
    return folder


def quaternion(rotation: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of a rotation matrix."""
    q = pin.Quaternion(rotation)
    return np.array([q.w, q.x, q.y, q.z])


def write_ndi_csv(path: Path, poses: np.ndarray, missing: tuple[int, ...] = ()) -> Path:
    """NDI Track's export: a header, one row per frame, ``Missing`` rows for ``missing``."""
    lines = ["Tool,Frame,Time,State,Q0,Qx,Qy,Qz,Tx,Ty,Tz,Error"]
    for k, pose in enumerate(poses):
        if k in missing:
            lines.append(f"needle,{k},{0.0167 * k:.4f},Missing,,,,,,,,")
            continue
        q, t = quaternion(pose[:3, :3]), pose[:3, 3]
        cells = ",".join(f"{v:.10f}" for v in (*q, *t))
        lines.append(f"needle,{k},{0.0167 * k:.4f},OK,{cells},0.1")
    path.write_text("\n".join(lines) + "\n")
    return path


def write_plus(
    path: Path, poses: np.ndarray, invalid: tuple[int, ...] = (), tool: str = "Needle"
) -> Path:
    """A PLUS sequence metafile header (no pixel data)."""
    lines = ["ObjectType = Image", "NDims = 3", f"DimSize = 0 0 {len(poses)}"]
    for k, pose in enumerate(poses):
        values = " ".join(f"{v:.10f}" for v in pose.ravel())
        lines.append(f"Seq_Frame{k:04d}_{tool}ToTrackerTransform = {values}")
        status = "INVALID" if k in invalid else "OK"
        lines.append(f"Seq_Frame{k:04d}_{tool}ToTrackerTransformStatus = {status}")
        lines.append(f"Seq_Frame{k:04d}_Timestamp = {0.02 * k:.3f}")
    lines.append("ElementDataFile = LOCAL")
    path.write_bytes(("\n".join(lines) + "\n").encode() + b"\x00\x01binary")
    return path


def skewed(poses: np.ndarray, deviation: float, seed: int = 0) -> np.ndarray:
    """``poses`` whose rotation blocks are ``R (I + E)``, ``E`` symmetric with entries up to
    ``deviation / 2``, mostly one ``E`` for every pose (a tracker's systematic rounding) and
    a tenth of it varying: ``|R^T R - I|`` up to about ``deviation``."""
    rng = np.random.default_rng(seed)
    e = rng.uniform(-0.45, 0.45, (1, 3, 3)) + rng.uniform(-0.05, 0.05, (len(poses), 3, 3))
    e = 0.5 * deviation * (e + np.transpose(e, (0, 2, 1)))
    out = poses.copy()
    out[:, :3, :3] = poses[:, :3, :3] @ (np.eye(3) + e)
    return out


def several_pivots(
    pivots_mm: np.ndarray, count: int = 100, transit: int = 30, noise_mm: float = 0.1
) -> np.ndarray:
    """One tool (tip ``TIP_MM``) pivoted in turn about each of ``pivots_mm`` (K, 3), ``count``
    poses each, with ``transit`` poses moving from one to the next between them."""
    parts = []
    for k, pivot in enumerate(pivots_mm):
        poses = pivot_poses(count, noise_mm, seed=10 + k)
        poses[:, :3, 3] += pivot - PIVOT_MM
        parts.append(poses)
        if k + 1 < len(pivots_mm):
            moving = np.tile(poses[-1], (transit, 1, 1))
            steps = np.linspace(0.0, 1.0, transit + 2)[1:-1, None]
            moving[:, :3, 3] += steps * (pivots_mm[k + 1] - pivot)
            parts.append(moving)
    return np.concatenate(parts)


def write_plus_tools(path: Path, tools: dict[str, np.ndarray], frame: str = "Tracker") -> Path:
    """A PLUS header with every tool's ``<Tool>To<frame>Transform`` in each frame."""
    lines = ["ObjectType = Image", "NDims = 3"]
    count = len(next(iter(tools.values())))
    for k in range(count):
        for tool, poses in tools.items():
            values = " ".join(f"{v:.12f}" for v in poses[k].ravel())
            lines.append(f"Seq_Frame{k:04d}_{tool}To{frame}Transform = {values}")
            lines.append(f"Seq_Frame{k:04d}_{tool}To{frame}TransformStatus = OK")
        lines.append(f"Seq_Frame{k:04d}_Timestamp = {0.02 * k:.3f}")
    lines.append("ElementDataFile = LOCAL")
    path.write_text("\n".join(lines) + "\n")
    return path
