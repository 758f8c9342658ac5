"""rcmcal: calibration of software-RCM surgical robots.

Importing this package is light: no torch, no plotting, no plugin loading.
"""

from __future__ import annotations

import pluggy

__version__ = "0.1.0"

#: Decorator for plugin hook implementations (``@rcmcal.hookimpl``).
hookimpl = pluggy.HookimplMarker("rcmcal")

__all__ = ["__version__", "hookimpl"]
