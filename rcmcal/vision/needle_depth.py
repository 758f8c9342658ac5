"""Needle depth from its apparent diameter: is the needle in the calibrated plane?

A needle that lies ``dz`` off the plane the camera was calibrated on (towards the camera:
positive) looks larger by ``Z / (Z - dz)`` at working distance ``Z``, and so does every length
measured on it: 0.67 % per millimetre at 150 mm. Its apparent diameter against the known gauge
(23G: 0.64 mm) shows it. The edge-pair width is measured to a few hundredths of a pixel on
sharp frames, but shading and blur bias it: on rendered 10 px wide needles it reads 4 %
wide (0.26 px) in the plane, while a 2 mm depth change moves it by 1.3 %. So the estimate is
reported (``needle_diameter_measured_mm``, ``needle_depth_mm``) and warns only on a gross
mismatch (:data:`WARN_SCALE`); it does not correct the measurement.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from rcmcal.vision.observe import FrameObservation
    from rcmcal.vision.plane_map import PlaneMap

#: Outer diameter of the paper's 23G cannula, millimetres (nominal 23G: 0.642 mm).
NEEDLE_DIAMETER_MM = 0.642
#: Warn when the apparent diameter differs from the gauge by more than this fraction.
WARN_SCALE = 0.12


@dataclass(frozen=True)
class NeedleDepth:
    """Apparent needle diameter (mm, in the plane), its ratio to the gauge, depth (mm)."""

    measured_diameter_mm: float | None
    diameter_mm: float
    scale: float | None  # measured / nominal diameter
    depth_mm: float | None  # off the plane towards the camera (needs the working distance)

    def warnings(self, shoulder_to_rcm_mm: float) -> list[str]:
        if self.scale is None or self.measured_diameter_mm is None:
            return []
        error_mm = abs(self.scale - 1.0) * abs(shoulder_to_rcm_mm)
        if abs(self.scale - 1.0) <= WARN_SCALE:
            return []
        where = (
            f"about {self.depth_mm:+.1f} mm off the calibrated plane (towards the camera: +)"
            if self.depth_mm is not None
            else "off the plane of the pixel size"
        )
        return [
            f"the needle appears {self.measured_diameter_mm:.3f} mm wide, not "
            f"{self.diameter_mm:g} mm: it lies {where}, which scales lengths by "
            f"{100 * (self.scale - 1):+.1f} % (about {error_mm:.2f} mm on the RCM distance); "
            "calibrate with the board in the needle's plane, or check the needle diameter"
        ]


def needle_depth(
    observations: Sequence[FrameObservation], plane_map: PlaneMap, diameter_mm: float
) -> NeedleDepth:
    """The depth estimate from the used frames' widths (``plane_map``: pixels -> plane mm) and
    the gauge's ``diameter_mm``."""
    widths = []
    for o in observations:
        if o.tip_px is None or not np.isfinite(o.width_px):
            continue
        mid = 0.5 * (np.asarray(o.shoulder_px) + np.asarray(o.tip_px))
        widths.append(o.width_px * plane_map.mm_per_px(mid))
    if not widths or not (diameter_mm > 0):
        return NeedleDepth(None, diameter_mm, None, None)
    measured = float(np.median(widths))
    scale = measured / diameter_mm
    z_mm = plane_map.working_distance_mm()
    depth = None if z_mm is None else float(z_mm * (1.0 - 1.0 / scale))
    return NeedleDepth(measured, diameter_mm, scale, depth)
