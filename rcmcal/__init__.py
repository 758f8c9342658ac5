"""rcmcal: calibration of software-RCM surgical robots.

Importing this package is light: no torch, no plotting, no plugin loading. Plugins import
:mod:`rcmcal.plugin`; their tests :mod:`rcmcal.testing`.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
