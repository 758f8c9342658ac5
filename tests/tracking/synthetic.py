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
