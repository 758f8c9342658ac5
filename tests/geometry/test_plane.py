"""The one plane type: working planes from a plugin's spec, any plane from a normal."""

from __future__ import annotations

import numpy as np
import pytest

from rcmcal.errors import ArgumentError, RcmcalError
from rcmcal.geometry.plane import Plane, PlaneSpec


def test_a_working_plane_follows_the_needle_and_is_right_handed():
    spec = PlaneSpec("xz", (0.0, 1.0, 0.0))
    plane = Plane.from_spec(spec, np.array([0.0, 0.0, 0.02]), np.array([0.0, 0.0, -2.0]))
    assert plane.name == "xz"
    assert np.allclose(plane.e1, [0.0, 0.0, -1.0]) and np.allclose(plane.normal, [0.0, 1.0, 0.0])
    assert np.allclose(np.cross(plane.e1, plane.e2), plane.normal)
    assert np.allclose(plane.basis, np.vstack([plane.e1, plane.e2]))


def test_plane_coordinates_and_world_points_are_inverse():
    plane = Plane.from_normal([0.1, 0.2, 0.3], normal=[1.0, 1.0, 0.0], e1_hint=[0.0, 0.0, 1.0])
    coords = np.array([[1e-3, -2e-3], [0.05, 0.0]])
    world = plane.to_world(coords)
    assert np.allclose(plane.project_points(world), coords)
    assert np.allclose(plane.out_of_plane(world), 0.0)
    assert plane.out_of_plane(world[:1] + 0.01 * plane.normal)[0] == pytest.approx(0.01)
    assert np.allclose(plane.project_directions(plane.e1[None, :]), [[1.0, 0.0]])
    assert plane.name == ""


def test_a_spec_plane_is_the_plane_of_its_normal():
    spec = PlaneSpec("p", (0.6, 0.8, 0.0))
    direction = np.array([0.0, 0.0, 1.0])
    a = Plane.from_spec(spec, np.zeros(3), direction)
    b = Plane.from_normal(np.zeros(3), spec.normal, direction, "p")
    assert np.array_equal(a.e1, b.e1) and np.array_equal(a.e2, b.e2) and a.name == b.name


def test_bad_planes_are_one_clear_error():
    with pytest.raises(RcmcalError, match="does not contain the needle"):
        Plane.from_spec(PlaneSpec("xy", (0.0, 0.0, 1.0)), np.zeros(3), np.array([0.0, 0.0, 1.0]))
    with pytest.raises(ArgumentError, match="e1_hint"):
        Plane.from_normal(np.zeros(3), [0.0, 0.0, 1.0], e1_hint=[0.0, 0.0, 2.0])
