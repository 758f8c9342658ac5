"""Impossible link inertias in a URDF: what a vendor's file may ship and a physics run cannot.

A rigid body's inertia tensor about its centre of mass (kg m^2) is symmetric positive definite,
and its principal moments obey the triangle inequality (each at most the sum of the other two:
a body's mass lies at a distance from at most two of three axes at once). A file with
``iyy = izz = 0``, or ``ixy = 1`` beside a small diagonal, breaks one of them;
:func:`impossible_inertias` names each such link in one line. A link without ``<inertial>``,
or massless with an all-zero tensor (a frame, not a body), is not checked here.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

#: Relative slack (of the largest principal moment) for rounding in the file's decimals.
RELATIVE_TOLERANCE = 1e-9
_TERMS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def _number(element: ET.Element | None, key: str) -> float:
    if element is None:
        return 0.0
    try:
        return float(element.get(key, "0"))
    except ValueError:
        return math.nan


def link_inertia_problem(link: ET.Element) -> str | None:
    """Why the ``<inertial>`` of ``link`` (a URDF ``<link>`` element) is impossible, in one line
    naming the link (moments in kg m^2, mass in kg), or None when it is possible or absent."""
    inertial = link.find("inertial")
    if inertial is None:
        return None
    name = link.get("name", "?")
    mass = _number(inertial.find("mass"), "value")
    values = dict(zip(_TERMS, (_number(inertial.find("inertia"), k) for k in _TERMS)))
    if not all(math.isfinite(v) for v in (mass, *values.values())):
        return f"link {name!r}: its mass or inertia is not a number"
    if mass < 0:
        return f"link {name!r}: mass {mass:g} kg is negative"
    tensor = np.array(
        [
            [values["ixx"], values["ixy"], values["ixz"]],
            [values["ixy"], values["iyy"], values["iyz"]],
            [values["ixz"], values["iyz"], values["izz"]],
        ]
    )
    if mass == 0 and not tensor.any():
        return None  # a massless frame
    moments = np.linalg.eigvalsh(tensor)
    slack = RELATIVE_TOLERANCE * max(float(np.abs(moments).max()), 1e-300)
    shown = ", ".join(f"{m:.3g}" for m in moments[::-1])
    if moments[0] <= slack:
        return (
            f"link {name!r}: inertia not positive definite (principal moments {shown} kg m^2; "
            f"ixx {values['ixx']:g}, iyy {values['iyy']:g}, izz {values['izz']:g}, "
            f"ixy {values['ixy']:g}, ixz {values['ixz']:g}, iyz {values['iyz']:g})"
        )
    small, middle, large = (float(m) for m in moments)
    if large > small + middle + slack:
        return (
            f"link {name!r}: principal moments {shown} kg m^2 break the triangle inequality "
            f"({large:.3g} > {middle:.3g} + {small:.3g})"
        )
    return None


def impossible_inertias(root: ET.Element) -> list[str]:
    """One line per link of the URDF ``root`` whose inertia is impossible (see the module)."""
    problems = (link_inertia_problem(link) for link in root.findall("link"))
    return [p for p in problems if p]
