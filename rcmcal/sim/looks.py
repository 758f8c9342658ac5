"""How a synthetic needle frame looks: the needle gauge, the hub, the backlight, noise and blur.

:class:`Look` holds the appearance settings :class:`~rcmcal.sim.render.NeedleRenderer` draws
with (lengths in metres, levels as fractions of the full scale); :data:`LOOKS` holds a few
deliberately different ones, for robustness tests and benchmarks.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from rcmcal.errors import ArgumentError
from rcmcal.units import NEEDLE_DIAMETER_MM

#: Outer diameters of common needle gauges, metres (23G, the default of ``mount``, ``simulate``
#: and ``evaluate``, is :data:`~rcmcal.vision.needle_depth.NEEDLE_DIAMETER_MM`).
GAUGE_DIAMETER_M = {
    18: 1.27e-3,
    20: 0.908e-3,
    21: 0.819e-3,
    22: 0.718e-3,
    23: NEEDLE_DIAMETER_MM * 1e-3,
    25: 0.514e-3,
    27: 0.413e-3,
    30: 0.311e-3,
}


@dataclass(frozen=True)
class Look:
    """How a frame looks. Levels are fractions of the full scale; colours are (B, G, R).

    Attributes:
        gauge: needle gauge (sets the diameter through :data:`GAUGE_DIAMETER_M`).
        needle_diameter_m: overrides the gauge when set.
        needle_level: needle brightness relative to the local background (dark metal).
        needle_highlight: strength of the specular stripe (relative to the background).
        highlight_offset: stripe position across the needle, in needle radii (-1..1).
        highlight_width: stripe width, in needle radii.
        tip_bevel_m: axial length of the bevelled tip cut (0: flat tip).
        hub_transmittance: hub colour as a per-channel transmittance of the backlight.
        hub_front_radius_m, hub_radius_m: hub radius at its front face and behind the taper.
        hub_taper_m, hub_length_m: taper length, total hub length (from the shoulder back).
        hub_edge_dark: darkening of the hub's silhouette edges (refraction), 0..1.
        needle_in_hub: visibility of the needle through the translucent hub, 0..1.
        background_level: mean backlight level.
        background_tint: backlight colour (multiplies the level per channel).
        gradient: relative brightness change across the image diagonal.
        gradient_angle_deg: direction of the gradient in the image.
        vignetting: relative brightness drop in the image corners.
        noise_std: read noise (standard deviation, fraction of full scale).
        shot_noise: shot-noise factor: variance grows by ``shot_noise * level``.
        blur_sigma_px: defocus blur, Gaussian sigma in pixels.
        color: three-channel (BGR) frames; else single-channel.
        bit_depth: 8 or 16 bits per sample.
    """

    gauge: int = 23
    needle_diameter_m: float | None = None
    needle_level: float = 0.12
    needle_highlight: float = 0.30
    highlight_offset: float = -0.3
    highlight_width: float = 0.15
    tip_bevel_m: float = 0.6e-3
    hub_transmittance: tuple[float, float, float] = (0.50, 0.50, 0.50)
    hub_front_radius_m: float = 0.9e-3
    hub_radius_m: float = 1.6e-3
    hub_taper_m: float = 1.5e-3
    hub_length_m: float = 9.0e-3
    hub_edge_dark: float = 0.5
    needle_in_hub: float = 0.4
    background_level: float = 0.82
    background_tint: tuple[float, float, float] = (1.0, 1.0, 1.0)
    gradient: float = 0.10
    gradient_angle_deg: float = 30.0
    vignetting: float = 0.25
    noise_std: float = 0.008
    shot_noise: float = 0.0002
    blur_sigma_px: float = 1.2
    color: bool = False
    bit_depth: int = 8

    @property
    def needle_radius_m(self) -> float:
        if self.needle_diameter_m is not None:
            return 0.5 * self.needle_diameter_m
        try:
            return 0.5 * GAUGE_DIAMETER_M[self.gauge]
        except KeyError:
            known = ", ".join(str(g) for g in sorted(GAUGE_DIAMETER_M))
            raise ArgumentError(
                "gauge", f"unknown needle gauge {self.gauge} (known: {known})"
            ) from None

    def with_(self, **changes: Any) -> Look:
        return replace(self, **changes)


#: A few deliberately different looks (for robustness tests and benchmarks).
LOOKS: dict[str, Look] = {
    "default": Look(),
    "color-orange-hub": Look(
        color=True, hub_transmittance=(0.15, 0.55, 0.95), background_tint=(1.0, 0.97, 0.92)
    ),
    "color-blue-hub": Look(
        color=True,
        hub_transmittance=(0.9, 0.55, 0.25),
        background_tint=(0.92, 1.0, 1.0),
        needle_level=0.2,
        needle_highlight=0.5,
    ),
    "dim-noisy": Look(
        background_level=0.35, noise_std=0.02, gradient=0.25, vignetting=0.45, needle_level=0.25
    ),
    "bright-blurry": Look(
        background_level=0.95, blur_sigma_px=3.0, needle_highlight=0.1, hub_transmittance=(0.7,) * 3
    ),
    "dark-hub": Look(hub_transmittance=(0.2, 0.2, 0.2), needle_in_hub=0.0, hub_edge_dark=0.2),
    "thin-27g": Look(gauge=27, needle_level=0.3, hub_front_radius_m=0.7e-3, blur_sigma_px=0.8),
}
