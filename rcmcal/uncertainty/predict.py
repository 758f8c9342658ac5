"""The uncertainty of a plane's RCM predicted before the robot moves (``rcmcal protocol``).

From the rig's measurement and the maneuver (reference/NOTES.md, section 5):

- the line fit: ``K`` frames, each centre line scattered by ``s_e`` across itself (the rig's
  per-frame line noise, ``line_residual_rms_mm`` of an ``evaluate``), spanning +-``Theta``
  (taken as uniform, ``theta_rms = Theta / sqrt(3)``): along the needle, where the RCM
  distance is measured, ``s_e / (sqrt(K) theta_rms)``;
- the segmentation bias common to all frames (the budget's ``segmentation`` term):
  ``b px`` times the pixel size along the needle, ``atan(b p / shoulder-to-RCM)`` across it.

The deviation's own line fit is not predicted (only the segmentation term carries degrees).
:func:`frames_for` inverts the line-fit term for a wanted ``u``.
"""

from __future__ import annotations

import math

from rcmcal.uncertainty.budget import Budget, Component

#: One sigma of the shoulder bias common to all frames, px (the budget's, the same figure).
SHOULDER_BIAS_PX = 0.1
#: Per-frame scatter of a needle's centre line across itself, px, when the rig's is unknown.
DEFAULT_LINE_NOISE_PX = 0.05


def _theta_rms(amplitude_deg: float) -> float:
    return math.radians(amplitude_deg) / math.sqrt(3.0)


def predict_camera(
    pixel_size_mm: float,
    frames: int,
    amplitude_deg: float,
    shoulder_to_rcm_mm: float,
    line_noise_px: float = DEFAULT_LINE_NOISE_PX,
    shoulder_bias_px: float = SHOULDER_BIAS_PX,
) -> Budget:
    """The predicted budget of one plane's maneuver (mm, degrees; see the module docstring)."""
    s_e = line_noise_px * pixel_size_mm
    line = s_e / (math.sqrt(frames) * _theta_rms(amplitude_deg))
    bias = shoulder_bias_px * pixel_size_mm
    return Budget.of(
        [
            Component(
                "line_fit",
                line,
                0.0,
                f"{frames} frames, +-{amplitude_deg:g} deg, {line_noise_px:g} px",
            ),
            Component(
                "segmentation",
                bias,
                math.degrees(math.atan2(bias, abs(shoulder_to_rcm_mm))),
                f"shoulder bias {shoulder_bias_px:g} px",
            ),
        ]
    )


def frames_for(
    target_u_mm: float,
    pixel_size_mm: float,
    amplitude_deg: float,
    line_noise_px: float = DEFAULT_LINE_NOISE_PX,
    shoulder_bias_px: float = SHOULDER_BIAS_PX,
) -> int | None:
    """The fewest frames whose predicted ``u_mm`` reaches ``target_u_mm`` at this amplitude;
    None when the segmentation bias alone exceeds it (no frame count can)."""
    room = target_u_mm**2 - (shoulder_bias_px * pixel_size_mm) ** 2
    if room <= 0:
        return None
    s_e = line_noise_px * pixel_size_mm
    return max(2, math.ceil((s_e / (_theta_rms(amplitude_deg) * math.sqrt(room))) ** 2))
