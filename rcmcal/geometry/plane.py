"""Planes: the two orthogonal working planes that contain the needle, and projection into them.

Units: metres. A working plane's 2-D frame has its origin at the RCM point, its first axis
along the needle at the home pose and its second axis ``normal x first``, so the frame is
right-handed about the normal (the convention of :mod:`rcmcal.geometry.estimate`).
:class:`Plane` is the one plane type of rcmcal (working planes, calibration boards, the planes
simulated cameras look at); :class:`PlaneSpec` is a plugin's declaration of a working plane.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rcmcal.errors import ArgumentError, RcmcalError

AXES = "xyz"
#: A plane is named after two world axes when its normal lies within this angle of the third.
NAMING_TOLERANCE_RAD = math.radians(1.0)
#: World axes tried, in this order, as the first plane's normal (y first: the side view).
NORMAL_PREFERENCE = (1, 0, 2)


@dataclass(frozen=True)
class PlaneSpec:
    """A working plane fixed by a robot plugin: its name and unit normal (world frame)."""

    name: str
    normal: tuple[float, float, float]


_NAMED_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def parse_axis(value: str | Sequence[float], argument: str) -> tuple[float, float, float]:
    """A unit axis from ``x``, ``-z``, ``+y``, ``"ax,ay,az"`` / ``"ax ay az"`` or three numbers.

    The one axis parser (needle axes, plane normals). Raises :class:`ArgumentError` naming
    ``argument`` (e.g. ``"needle_axis"``), never a command-line flag.
    """
    usage = "give x, y, z, -x, -y, -z or three numbers ax,ay,az"
    if isinstance(value, str):
        text = value.strip().lower()
        key = text.lstrip("+-")
        if key in _NAMED_AXES:
            sign = -1.0 if text.startswith("-") else 1.0
            return tuple(sign * v for v in _NAMED_AXES[key])
        parts = [v for v in re.split(r"[,\s]+", text) if v]
    elif isinstance(value, Sequence):
        parts = list(value)
    else:
        raise ArgumentError(argument, f"{value!r}: {usage}")
    if len(parts) != 3 or any(isinstance(v, bool) for v in parts):
        raise ArgumentError(argument, f"{value!r}: {usage}")
    try:
        vector = np.array([float(v) for v in parts])
    except (TypeError, ValueError):
        raise ArgumentError(argument, f"{value!r}: {usage}") from None
    if not np.all(np.isfinite(vector)):
        raise ArgumentError(argument, f"must be finite, got {value!r}")
    norm = float(np.linalg.norm(vector))
    if norm < 1e-12:
        raise ArgumentError(argument, "must not be the zero vector")
    return tuple(float(v) for v in vector / norm)


def plane_name(normal: np.ndarray, fallback: str) -> str:
    """``xy``, ``xz`` or ``yz`` when ``normal`` is within 1 degree of a world axis."""
    normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    for k in range(3):
        if abs(normal[k]) >= math.cos(NAMING_TOLERANCE_RAD):
            return "".join(a for i, a in enumerate(AXES) if i != k)
    return fallback


def derive_plane_specs(direction: np.ndarray) -> tuple[PlaneSpec, PlaneSpec]:
    """Two orthogonal planes containing the needle ``direction`` (world, at home).

    The first normal is the world axis most perpendicular to the needle (ties broken in the
    order y, x, z), made exactly perpendicular; the second is ``direction x first``.
    """
    d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    best, best_norm = None, -1.0
    for k in NORMAL_PREFERENCE:
        e = np.eye(3)[k]
        candidate = e - (e @ d) * d
        norm = float(np.linalg.norm(candidate))
        if norm > max(best_norm + 1e-9, 0.0):  # a needle along e: no candidate
            best, best_norm = candidate / norm, norm
    n1 = best
    n2 = np.cross(d, n1)
    n2 /= np.linalg.norm(n2)
    if n2[int(np.argmax(np.abs(n2)))] < 0:
        n2 = -n2
    specs = []
    for index, n in enumerate((n1, n2), start=1):
        specs.append(PlaneSpec(plane_name(n, f"plane{index}"), tuple(float(v) for v in n)))
    if specs[0].name == specs[1].name:  # cannot happen for orthogonal normals; defensive
        specs = [PlaneSpec(f"plane{i}", s.normal) for i, s in enumerate(specs, start=1)]
    return specs[0], specs[1]


@dataclass(frozen=True)
class Plane:
    """A plane in the world: origin (m), orthonormal in-plane basis ``e1, e2`` and a name.

    Its unit normal is ``e1 x e2``. Plane coordinates of a world point X are
    ``((X - origin) . e1, (X - origin) . e2)`` (m), right-handed about the normal. A working
    plane (:meth:`from_spec`) is named after its :class:`PlaneSpec`; other planes (a
    calibration board, a simulated camera's plane) may go unnamed.
    """

    origin: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    name: str = ""

    @property
    def normal(self) -> np.ndarray:
        """Unit normal ``e1 x e2`` (world)."""
        return np.cross(self.e1, self.e2)

    @property
    def basis(self) -> np.ndarray:
        """(2, 3) rows ``e1``, ``e2``."""
        return np.vstack([self.e1, self.e2])

    @classmethod
    def from_normal(
        cls,
        origin: Sequence[float] | np.ndarray,
        normal: Sequence[float] | np.ndarray,
        e1_hint: Sequence[float] | np.ndarray = (1.0, 0.0, 0.0),
        name: str = "",
    ) -> Plane:
        """A plane through ``origin`` (m) with ``normal``; e1 is ``e1_hint`` projected into it.

        Raises:
            ArgumentError: ``e1_hint`` is parallel to the normal.
        """
        n = np.asarray(normal, dtype=float)
        n = n / np.linalg.norm(n)
        hint = np.asarray(e1_hint, dtype=float)
        e1 = hint - (hint @ n) * n
        if np.linalg.norm(e1) < 1e-9:
            raise ArgumentError("e1_hint", "is parallel to the plane normal")
        e1 = e1 / np.linalg.norm(e1)
        return cls(np.array(origin, dtype=float), e1, np.cross(n, e1), name)

    @classmethod
    def from_spec(cls, spec: PlaneSpec, origin: np.ndarray, direction: np.ndarray) -> Plane:
        """The working plane of ``spec`` through ``origin`` (the RCM point, m), its first axis
        along the needle ``direction`` (world, at home).

        Raises:
            RcmcalError: the spec's normal is not perpendicular to the needle.
        """
        normal = np.asarray(spec.normal, dtype=float)
        normal = normal / np.linalg.norm(normal)
        d = np.asarray(direction, dtype=float)
        if abs(normal @ d) > 1e-6 * np.linalg.norm(d):
            raise RcmcalError(
                f"plane {spec.name} does not contain the needle (normal . needle = "
                f"{normal @ d / np.linalg.norm(d):.3g}); give a normal perpendicular to the needle"
            )
        return cls.from_normal(origin, normal, d, spec.name)

    def to_world(self, coords: np.ndarray) -> np.ndarray:
        """(N, 3) world points of (N, 2) plane coordinates (m)."""
        c = np.atleast_2d(np.asarray(coords, dtype=float))
        return self.origin[None, :] + c[:, :1] * self.e1[None, :] + c[:, 1:2] * self.e2[None, :]

    def project_points(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> (N, 2) plane coordinates (m)."""
        return (np.asarray(points) - self.origin) @ self.basis.T

    def project_directions(self, directions: np.ndarray) -> np.ndarray:
        """(N, 3) world directions -> (N, 2) plane directions (not normalised)."""
        return np.asarray(directions) @ self.basis.T

    def out_of_plane(self, points: np.ndarray) -> np.ndarray:
        """Signed distance of each point from the plane (m)."""
        return (np.asarray(points) - self.origin) @ self.normal
