"""The uncertainty of a plane's RCM predicted before the robot moves (``rcmcal protocol``).

From the rig's measurement and the maneuver (reference/NOTES.md, section 5). ``K`` needle
lines (frames, or a tracker's poses) span the sweep with an RMS angle ``theta_rms``: the
uniform spread of +-``Theta`` has ``Theta / sqrt(3)`` (the default), the sine of rcmcal's
maneuvers ``Theta / sqrt(2)`` (``sweep_rms``: ``theta_rms / Theta``, the maneuver's own).

- the line fit: each line scattered by ``s_e`` across itself at the RCM (a camera's per-frame
  line noise, ``line_residual_rms_mm`` of an ``evaluate``): along the needle, where the RCM
  distance is measured, ``s_e / (sqrt(K) theta_rms)`` mm; the deviation (the shoulder path's
  tangent against the ideal circle's) ``s_r / (sqrt(K) theta_rms R)`` rad, ``s_r`` the
  shoulder's scatter along the needle and ``R`` the shoulder-to-RCM distance (a camera's
  ``s_r`` is taken as its line noise unless stated: a line's scatter at the RCM also holds
  its angle noise times the lever, which moves no shoulder, so this errs on the large side
  for the deviation). Both held against the estimator by a Monte-Carlo of synthetic sweeps
  (tests/uncertainty/test_predict.py: within 30 %);
- the segmentation biases common to all frames (the budget's ``segmentation`` term, the same
  figures): ``b px`` along the needle times the pixel size on the RCM distance, and
  ``atan(c p / R)`` on the deviation, ``c`` px the centre line's bias across the needle;
- a tracker (:func:`predict_tracker`): per pose, the marker's position noise ``sigma_p`` per
  axis and its orientation noise ``sigma_o`` per axis (3-D RMS figures over ``sqrt(3)``, as
  trackers state them) give ``s_e = sqrt(sigma_p^2 + (sigma_o L)^2)``, ``L`` the marker's
  distance from the RCM along the needle, and ``s_r = sigma_p``; the tool's tip sigma along
  the needle (``rcmcal pivot``'s) is common to all poses.

:func:`frames_for` inverts the line-fit term for a wanted ``u``;
:mod:`rcmcal.uncertainty.target` picks frames and amplitude.
"""

from __future__ import annotations

import math

from rcmcal.uncertainty.budget import Budget, Component
from rcmcal.uncertainty.face_size import SHOULDER_ACROSS_BIAS_PX, SHOULDER_BIAS_PX, FaceSize

#: Per-frame scatter of a needle's centre line across itself, px, when the rig's is unknown.
DEFAULT_LINE_NOISE_PX = 0.05
#: ``theta_rms / Theta`` of angles spread uniformly over +-Theta.
UNIFORM_SWEEP_RMS = 1.0 / math.sqrt(3.0)


def _theta_rms(amplitude_deg: float, sweep_rms: float = UNIFORM_SWEEP_RMS) -> float:
    return math.radians(amplitude_deg) * sweep_rms


def line_fit(
    across_mm: float,
    along_mm: float,
    lines: int,
    amplitude_deg: float,
    shoulder_to_rcm_mm: float,
    sweep_rms: float = UNIFORM_SWEEP_RMS,
    basis: str = "",
) -> Component:
    """The line fit of ``lines`` needle lines: ``across_mm`` (``s_e``) and ``along_mm``
    (``s_r``) per line, mm; the RCM distance in mm and the deviation in degrees."""
    spread = math.sqrt(lines) * _theta_rms(amplitude_deg, sweep_rms)
    radius = max(abs(shoulder_to_rcm_mm), 1e-9)
    return Component(
        "line_fit", across_mm / spread, math.degrees(along_mm / (spread * radius)), basis
    )


def predict_camera(
    pixel_size_mm: float,
    frames: int,
    amplitude_deg: float,
    shoulder_to_rcm_mm: float,
    line_noise_px: float = DEFAULT_LINE_NOISE_PX,
    shoulder_bias_px: float = SHOULDER_BIAS_PX,
    sweep_rms: float = UNIFORM_SWEEP_RMS,
    shoulder_noise_px: float | None = None,
    face: FaceSize | None = None,
) -> Budget:
    """The predicted budget of one plane's maneuver seen by a camera (mm, degrees; see the
    module docstring); ``shoulder_noise_px``: the shoulder's per-frame scatter along the
    needle (None: the line noise's figure); ``face``: the needle and hub as the camera sees
    them: a hub face too small at this pixel size for rows clear of the blur gets the
    measurement's larger shoulder bias (:mod:`rcmcal.uncertainty.face_size`) instead of
    ``shoulder_bias_px``."""
    s_e = line_noise_px * pixel_size_mm
    s_r = (line_noise_px if shoulder_noise_px is None else shoulder_noise_px) * pixel_size_mm
    small = face is not None and face.is_small(pixel_size_mm)
    if small:
        shoulder_bias_px = face.shoulder_bias_px(pixel_size_mm)
    bias = shoulder_bias_px * pixel_size_mm
    across = SHOULDER_ACROSS_BIAS_PX * pixel_size_mm
    basis = f"{frames} frames, +-{amplitude_deg:g} deg, {line_noise_px:g} px"
    why = f" (a small hub face at {face.blur_px:g} px blur)" if small else ""
    return Budget.of(
        [
            line_fit(s_e, s_r, frames, amplitude_deg, shoulder_to_rcm_mm, sweep_rms, basis),
            Component(
                "segmentation",
                bias,
                math.degrees(math.atan2(across, abs(shoulder_to_rcm_mm))),
                f"shoulder bias {shoulder_bias_px:.2g} px along{why}, "
                f"{SHOULDER_ACROSS_BIAS_PX:g} px across the needle",
            ),
        ]
    )


def tracker_line_noise_mm(
    noise_mm: float, noise_deg: float, lever_mm: float
) -> tuple[float, float]:
    """``(s_e, s_r)`` mm of one tracked pose: 3-D RMS position noise ``noise_mm``, orientation
    noise ``noise_deg``, the marker ``lever_mm`` from the RCM along the needle."""
    position = noise_mm / math.sqrt(3.0)
    turn = math.radians(noise_deg) / math.sqrt(3.0)
    return math.hypot(position, turn * lever_mm), position


def predict_tracker(
    noise_mm: float,
    noise_deg: float,
    lever_mm: float,
    poses: int,
    amplitude_deg: float,
    shoulder_to_rcm_mm: float,
    tip_sigma_mm: float | None = None,
    sweep_rms: float = UNIFORM_SWEEP_RMS,
) -> Budget:
    """The predicted budget of one plane's maneuver measured by a tracker (mm, degrees; see
    the module docstring); ``tip_sigma_mm``: the tool's tip sigma along the needle (None: not
    known, a note)."""
    s_e, s_r = tracker_line_noise_mm(noise_mm, noise_deg, lever_mm)
    basis = (
        f"{poses} poses, +-{amplitude_deg:g} deg, {noise_mm:g} mm / {noise_deg:g} deg, "
        f"marker {lever_mm:g} mm from the RCM"
    )
    tip = None
    notes = []
    if tip_sigma_mm is None:
        notes.append("the tool's tip sigma is not known: the pivot calibration is not counted")
    else:
        tip = Component("tool_tip", abs(tip_sigma_mm), 0.0, "the tool's tip sigma (rcmcal pivot)")
    return Budget.of(
        [line_fit(s_e, s_r, poses, amplitude_deg, shoulder_to_rcm_mm, sweep_rms, basis), tip],
        notes,
    )


def frames_for(
    target_u_mm: float,
    pixel_size_mm: float,
    amplitude_deg: float,
    line_noise_px: float = DEFAULT_LINE_NOISE_PX,
    shoulder_bias_px: float = SHOULDER_BIAS_PX,
    sweep_rms: float = UNIFORM_SWEEP_RMS,
) -> int | None:
    """The fewest frames whose predicted ``u_mm`` reaches ``target_u_mm`` at this amplitude;
    None when the segmentation bias alone exceeds it (no frame count can)."""
    room = target_u_mm**2 - (shoulder_bias_px * pixel_size_mm) ** 2
    if room <= 0:
        return None
    s_e = line_noise_px * pixel_size_mm
    spread = _theta_rms(amplitude_deg, sweep_rms) * math.sqrt(room)
    return max(2, math.ceil((s_e / spread) ** 2))
