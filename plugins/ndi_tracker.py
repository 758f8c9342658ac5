"""NDI trackers (``--tracker-driver ndi``): Polaris and Vega with the marker's ``.rom`` file,
Aurora with its wired tools, through scikit-surgerynditracker (``pip install 'rcmcal[ndi]'``).
No tracker answering is one line, exit code 2.
"""

from __future__ import annotations

from typing import Any

from rcmcal.plugin import DriverOption, TrackerDriver, TrackerDriverSpec, hookimpl


def _ndi_tracker(**options: Any) -> TrackerDriver:
    from rcmcal.tracking.ndi import NdiTracker

    return NdiTracker(**options)


OPTIONS = (
    DriverOption(
        "tracker_type", "str", "polaris", help="tracker", choices=("polaris", "aurora", "vega")
    ),
    DriverOption("rom", "str", None, help="the marker's .rom file (Polaris, Vega)"),
    DriverOption(
        "serial_port", "str", None, help="serial port (Polaris, Aurora; probed if not given)"
    ),
    DriverOption("ip_address", "str", None, help="network address (Vega)"),
    DriverOption("port", "int", 8765, help="network port (Vega)", minimum=1, maximum=65535),
    DriverOption("rate_hz", "float", 60.0, "Hz", "polling rate", minimum=1, maximum=1000),
)


@hookimpl
def rcmcal_tracker_drivers() -> list[TrackerDriverSpec]:
    return [
        TrackerDriverSpec(
            name="ndi",
            description="NDI Polaris, Aurora or Vega through scikit-surgerynditracker",
            factory=_ndi_tracker,
            options=OPTIONS,
            requires=("sksurgerynditracker",),
            install_hint="pip install 'rcmcal[ndi]'",
        )
    ]
