"""The tool definition: where the needle is in the tracked marker's frame (``tool.yaml``).

::

    tool: needle-23G                  # a name, for messages
    tip_in_marker_mm: [12.1, -40.3, 151.7]
    axis_in_marker: [0.0, 0.26, 0.97]  # unit, from hub to tip
    needle_length_mm: 35.0             # shoulder to tip

``rcmcal pivot -o tool.yaml`` writes it (the tip from the pivot, the axis from a second pivot
``--axis-from`` or given ``--axis``). Units: millimetres; the axis is normalised on load.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from rcmcal.tracking.poses import TrackingError

KEYS = ("tool", "tip_in_marker_mm", "axis_in_marker", "needle_length_mm", "pivot")
#: Largest coordinate or length accepted (mm): beyond it, a typo or metres for millimetres.
MAX_MM = 10_000.0


@dataclass(frozen=True)
class ToolDefinition:
    """A tracked needle: its tip (mm) and unit axis (hub -> tip) in the marker frame, and its
    shoulder-to-tip length (mm)."""

    tip_mm: np.ndarray
    axis: np.ndarray
    needle_length_mm: float
    name: str = "tool"

    def __post_init__(self) -> None:
        axis = np.asarray(self.axis, dtype=float)
        norm = float(np.linalg.norm(axis))
        if axis.shape != (3,) or not np.isfinite(norm) or norm < 1e-9:
            raise TrackingError(f"tool {self.name}: the needle axis must be a non-zero 3-vector")
        object.__setattr__(self, "axis", axis / norm)
        object.__setattr__(self, "tip_mm", np.asarray(self.tip_mm, dtype=float).reshape(3))
        length = self.needle_length_mm
        if not (np.isfinite(length) and 0 < length < MAX_MM):
            raise TrackingError(
                f"tool {self.name}: needle_length_mm must be within (0, {MAX_MM:g}), got {length}"
            )

    def lines(self, matrices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tips (N, 3, mm) and unit directions (N, 3) in the tracker frame of marker poses."""
        rotations, translations = matrices[:, :3, :3], matrices[:, :3, 3]
        tips = np.einsum("nij,j->ni", rotations, self.tip_mm) + translations
        return tips, np.einsum("nij,j->ni", rotations, self.axis)

    def to_dict(self) -> dict[str, Any]:
        return {
            "tool": self.name,
            "tip_in_marker_mm": [float(v) for v in self.tip_mm],
            "axis_in_marker": [float(v) for v in self.axis],
            "needle_length_mm": float(self.needle_length_mm),
        }


def _vector(document: dict, key: str, source: str) -> np.ndarray:
    value = document.get(key)
    if (
        not isinstance(value, list)
        or len(value) != 3
        or any(isinstance(v, bool) or not isinstance(v, int | float) for v in value)
    ):
        raise TrackingError(f"{source}: {key}: expected a list of 3 numbers, got {value!r}")
    vector = np.array(value, dtype=float)
    if not np.all(np.isfinite(vector)) or np.max(np.abs(vector)) > MAX_MM:
        raise TrackingError(f"{source}: {key}: expected finite numbers within +-{MAX_MM:g}")
    return vector


def load_tool(path: str | os.PathLike) -> ToolDefinition:
    """Read and check a tool file (one line naming the file and the key otherwise)."""
    from rcmcal.io import read_yaml_file

    source = str(path)
    document = read_yaml_file(path, "tool file", TrackingError)
    if not isinstance(document, dict):
        raise TrackingError(f"{source}: a tool file is a mapping ({', '.join(KEYS[:4])})")
    unknown = sorted(str(k) for k in document if k not in KEYS)
    if unknown:
        raise TrackingError(f"{source}: unknown key {unknown[0]} (known: {', '.join(KEYS)})")
    length = document.get("needle_length_mm")
    if isinstance(length, bool) or not isinstance(length, int | float):
        raise TrackingError(f"{source}: needle_length_mm: expected a number, got {length!r}")
    name = document.get("tool", "tool")
    try:
        return ToolDefinition(
            _vector(document, "tip_in_marker_mm", source),
            _vector(document, "axis_in_marker", source),
            float(length),
            str(name),
        )
    except TrackingError as exc:
        raise TrackingError(f"{source}: {exc}") from None


def save_tool(path: str | os.PathLike, tool: ToolDefinition, pivot: dict | None = None) -> None:
    """Write ``tool`` (and, under ``pivot``, how it was calibrated) as YAML, atomically."""
    import yaml

    from rcmcal.io import atomic_write_text

    document = tool.to_dict()
    if pivot:
        document["pivot"] = pivot
    atomic_write_text(path, yaml.safe_dump(document, sort_keys=False))
