"""``rcmcal new-plugin``: scaffold a pip-installable plugin package of any kind.

- ``--kind robot`` (the default): a robot from a URDF (:mod:`rcmcal.cli.scaffold.robot`);
- ``--kind robot-driver|camera-driver|tracker-driver|segmenter``: a stand-in driver or
  segmenter that meets its contract (:mod:`rcmcal.cli.scaffold.drivers`).

Every package has a complete pyproject with the ``rcmcal`` entry point, tests that run
:func:`rcmcal.testing.check_plugin`, and a README; it is written whole or not at all
(:mod:`rcmcal.cli.scaffold.common`).
"""

from __future__ import annotations

from rcmcal.cli.scaffold.common import ScaffoldError, names_for
from rcmcal.cli.scaffold.drivers import DRIVER_KINDS, DriverScaffold, scaffold_driver
from rcmcal.cli.scaffold.robot import (
    ScaffoldResult,
    chain_links,
    derive_spec,
    packaged_urdf_name,
    scaffold_plugin,
)

#: Every ``--kind``, the default first.
KINDS = ("robot", *DRIVER_KINDS)

__all__ = [
    "DRIVER_KINDS",
    "KINDS",
    "DriverScaffold",
    "ScaffoldError",
    "ScaffoldResult",
    "chain_links",
    "derive_spec",
    "names_for",
    "packaged_urdf_name",
    "scaffold_driver",
    "scaffold_plugin",
]
