"""The uncertainty budget and the verdict as text (``evaluate``, ``calibrate``)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from rcmcal.cli.commands.common import print_table


def plus_minus(budget: Mapping[str, Any]) -> str:
    """``+- U_mm mm, +- U_deg deg (k = 2)``."""
    return f"+- {budget['U_mm']:.3f} mm, +- {budget['U_deg']:.3f} deg (k = {budget['k']:g})"


def print_budget(budget: Mapping[str, Any]) -> None:
    """The components, the combined ``u`` and the expanded ``U``, as a table."""
    rows = [
        [name, f"{c['mm']:.4f}", f"{c['deg']:.4f}", c.get("basis", "")]
        for name, c in budget["components"].items()
    ]
    rows.append(["combined u", f"{budget['u_mm']:.4f}", f"{budget['u_deg']:.4f}", ""])
    rows.append(
        [f"expanded U (k = {budget['k']:g})", f"{budget['U_mm']:.4f}", f"{budget['U_deg']:.4f}", ""]
    )
    print("uncertainty budget (each component one standard uncertainty):")
    print_table(["component", "mm", "deg", "basis"], rows)
    for note in budget.get("notes", ()):
        print(f"note: {note}")
