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

import numpy as np

from rcmcal.contracts import TOOL_MAX_MM, ToolDefinition, TrackingError
from rcmcal.documents import At, Field, Schema

#: Largest coordinate or length accepted (mm): beyond it, a typo or metres for millimetres.
MAX_MM = TOOL_MAX_MM
#: The tool file's keys (``pivot``: how it was calibrated, kept for the record, not read).
SCHEMA = Schema(
    (
        Field("tool", "text", default="tool", nonempty=True),
        Field("tip_in_marker_mm", "vector3", "mm", low=-MAX_MM, high=MAX_MM),
        Field("axis_in_marker", "vector3", low=-MAX_MM, high=MAX_MM),
        Field("needle_length_mm", "number", "mm", low=1e-3, high=MAX_MM),
        Field("pivot", default=None),
    ),
    what="a tool file",
)
KEYS = SCHEMA.keys
__all__ = ["KEYS", "MAX_MM", "SCHEMA", "ToolDefinition", "load_tool", "save_tool"]


def load_tool(path: str | os.PathLike) -> ToolDefinition:
    """Read and check a tool file (one line naming the file and the key otherwise)."""
    from rcmcal.documents import read_yaml_file

    source = str(path)
    values = SCHEMA.read(
        read_yaml_file(path, "tool file", TrackingError), At(source, TrackingError)
    )
    try:
        return ToolDefinition(
            np.array(values["tip_in_marker_mm"]),
            np.array(values["axis_in_marker"]),
            values["needle_length_mm"],
            values["tool"],
        )
    except TrackingError as exc:
        raise TrackingError(f"{source}: {exc}") from None


def tip_sigma_along_mm(path: str | os.PathLike, tool: ToolDefinition) -> float | None:
    """The tool's tip sigma along its needle (mm) from the file's ``pivot.tip_std_mm`` (the
    per-axis sigmas ``rcmcal pivot`` writes, in the marker frame), or None when the file has
    none or they are not three numbers >= 0."""
    from rcmcal.documents import read_yaml_file

    pivot = read_yaml_file(path, "tool file", TrackingError).get("pivot") or {}
    std = pivot.get("tip_std_mm") if isinstance(pivot, dict) else None
    if not (isinstance(std, list) and len(std) == 3):
        return None
    try:
        values = np.array([float(v) for v in std])
    except (TypeError, ValueError):
        return None
    if not (np.isfinite(values).all() and (values >= 0).all()):
        return None
    return float(np.sqrt(np.sum((np.asarray(tool.axis, float) * values) ** 2)))


def save_tool(path: str | os.PathLike, tool: ToolDefinition, pivot: dict | None = None) -> None:
    """Write ``tool`` (and, under ``pivot``, how it was calibrated) as YAML, atomically."""
    import yaml

    from rcmcal.files import atomic_write_text

    document = tool.to_dict()
    if pivot:
        document["pivot"] = pivot
    atomic_write_text(path, yaml.safe_dump(document, sort_keys=False))
