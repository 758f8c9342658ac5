"""The two-camera rig of the physically based renders: geometry, cameras and ground truth.

World = rig frame, metres. The needle pivots on a rotation stage in the plane ``z = 0``
(camera A's working plane, seen from ``+z``); camera B looks along ``-y`` from ``+y``, so it
sees the same needle side-on, its depth off A's board in its image rows. With
``maneuver_plane="B"`` the stage is turned to the other plane: the needle pivots in ``y = 0``
(camera B's working plane) and camera A sees it side-on. Camera A's board lies
``depth_mm`` behind the needle (``z = -depth``), camera B's ``side_depth_mm`` behind it
(``y = -side_depth``). Each camera is a window (a region of interest, as machine-vision cameras
read out) of a ``sensor`` sized sensor at ``pixel_size_mm`` per pixel in its plane: its camera
file holds the window's size and the intrinsics shifted to it. No renderer is needed here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rcmcal.geometry.plane import Plane
from rcmcal.sim.maneuver import PlaneManeuver, stage_maneuver, truth_of
from rcmcal.units import NEEDLE_DIAMETER_MM
from rcmcal.vision.camera import Camera, plane_camera
from rcmcal.vision.camera_model import CameraModel


@dataclass(frozen=True)
class RigScene:
    """A maneuver seen by a two-camera rig (lengths in mm, angles in degrees).

    Attributes:
        pixel_size_mm: mm per pixel at each camera's plane.
        sensor: the full sensor (width, height) the windows are cut from, pixels.
        working_distance_mm: camera centre to its plane.
        needle_length_mm, rcm_to_tip_mm: shoulder to tip; the stage's pivot from the tip.
        diameter_mm: the needle's outer diameter (23G: 0.642).
        hub_diameter_mm, hub_length_mm: the plastic hub behind the shoulder.
        lateral_offset_mm: the needle line's offset from the pivot (gives a deviation).
        amplitude_deg, cycles, frames: the stage's pivot maneuver.
        depth_mm: the needle off camera A's board, towards camera A (+).
        side_depth_mm: the needle off camera B's board, towards camera B (+).
        polished: a chrome (conductor) needle; else a matte grey one.
        k1: camera A's radial distortion (0: a pinhole).
        margin_px: free pixels around the needle and hub in each window.
        maneuver_plane: the camera whose working plane the stage pivots in ("A" or "B").
    """

    pixel_size_mm: float = 0.032
    sensor: tuple[int, int] = (2012, 1518)
    working_distance_mm: float = 150.0
    needle_length_mm: float = 35.0
    rcm_to_tip_mm: float = 20.0
    diameter_mm: float = NEEDLE_DIAMETER_MM
    hub_diameter_mm: float = 2.2
    hub_length_mm: float = 4.0
    lateral_offset_mm: float = 0.5
    amplitude_deg: float = 6.0
    cycles: float = 2.0
    frames: int = 24
    depth_mm: float = 0.0
    side_depth_mm: float = 0.0
    polished: bool = True
    k1: float = 0.0
    margin_px: int = 160
    maneuver_plane: str = "A"
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    # ---- the maneuver ---------------------------------------------------------------------

    @property
    def maneuver(self) -> PlaneManeuver:
        """The stage's maneuver in its plane's coordinates (m; :attr:`maneuver_plane`'s
        :meth:`plane`); the needle along -x."""
        if "maneuver" not in self._cache:
            self._cache["maneuver"] = stage_maneuver(
                needle_angle=math.pi,
                needle_length=self.needle_length_mm * 1e-3,
                rcm_to_tip=self.rcm_to_tip_mm * 1e-3,
                lateral_offset=self.lateral_offset_mm * 1e-3,
                amplitude=math.radians(self.amplitude_deg),
                cycles=self.cycles,
                frames=self.frames,
            )
        return self._cache["maneuver"]

    def needle(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Frame ``i``'s shoulder (world, m) and unit direction hub -> tip."""
        m, plane = self.maneuver, self.plane(self.maneuver_plane)
        d = m.directions[i, 0] * plane.e1 + m.directions[i, 1] * plane.e2
        return plane.to_world(np.asarray(m.shoulders[i], float))[0], d

    def truth(self) -> dict:
        """The geometric truth: the shared estimator on the exact geometry (in the maneuver's
        plane, mm) and the depths off both boards (mm)."""
        t = truth_of(self.maneuver)
        rcm = self.plane(self.maneuver_plane).to_world(np.asarray(t["rcm_m"], float))[0]
        return {
            "rcm_to_tip_mm": t["rcm_to_tip_mm"],
            "deviation_deg": t["deviation_deg"],
            "rcm_world_m": rcm.tolist(),
            "maneuver_plane": self.maneuver_plane,
            "needle_depth_mm": self.depth_mm,
            "side_depth_mm": self.side_depth_mm,
            "diameter_mm": self.diameter_mm,
            "polished": self.polished,
        }

    # ---- the cameras ------------------------------------------------------------------------

    def plane(self, name: str) -> Plane:
        """Camera ``name``'s working plane through the needle: A ``z = 0``, B ``y = 0``."""
        x = np.array([1.0, 0.0, 0.0])
        if name == "A":
            return Plane(np.zeros(3), x, np.array([0.0, 1.0, 0.0]), "A")
        return Plane(np.zeros(3), x, np.array([0.0, 0.0, -1.0]), "B")

    def extent_world(self) -> np.ndarray:
        """World points the windows must hold: the needle's tip and hub over the maneuver."""
        pts = []
        r_hub = 0.5e-3 * self.hub_diameter_mm
        for i in range(self.frames):
            s, d = self.needle(i)
            tip = s + 1e-3 * self.needle_length_mm * d
            back = s - 1e-3 * self.hub_length_mm * d
            for p in (tip, s, back):
                for off in ((0, r_hub, 0), (0, -r_hub, 0), (0, 0, r_hub), (0, 0, -r_hub)):
                    pts.append(p + np.array(off))
        return np.array(pts)

    def camera(self, name: str) -> Camera:
        """Camera ``name`` ("A" or "B"): the window of its sensor around the needle."""
        key = ("camera", name)
        if key in self._cache:
            return self._cache[key]
        plane = self.plane(name)
        full = plane_camera(
            plane,
            self.pixel_size_mm * 1e-3,
            self.sensor[0],
            self.sensor[1],
            self.working_distance_mm * 1e-3,
            center=(0.5 * (self.needle_length_mm - 2 * self.rcm_to_tip_mm) * 1e-3, 0.0),
        )
        uv = full.project(self.extent_world(), distort=False)
        lo = np.floor(uv.min(axis=0)).astype(int) - self.margin_px
        hi = np.ceil(uv.max(axis=0)).astype(int) + self.margin_px
        K = full.K.copy()
        K[0, 2] -= lo[0]
        K[1, 2] -= lo[1]
        dist = np.array([self.k1, 0, 0, 0, 0.0]) if (name == "A" and self.k1) else np.zeros(5)
        cam = Camera(
            int(hi[0] - lo[0]), int(hi[1] - lo[1]), K, dist, full.R, full.t, full.pixel_size_m
        )
        self._cache[key] = cam
        return cam

    def board(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Camera ``name``'s board: (rotation board -> world, columns; origin, m)."""
        plane = self.plane(name)
        depth = self.depth_mm if name == "A" else self.side_depth_mm
        axes = np.stack([plane.e1, plane.e2, plane.normal], axis=1)
        return axes, plane.origin - depth * 1e-3 * plane.normal

    def camera_model(self, name: str, rig: bool = True) -> CameraModel:
        """The true camera file of camera ``name``: its board's pose (and, with ``rig``, that
        board's pose in the shared rig frame, the world)."""
        import cv2

        cam = self.camera(name)
        axes, origin = self.board(name)
        rvec = cv2.Rodrigues(cam.R @ axes)[0].ravel()
        tvec = cam.R @ origin + cam.t
        extra = {}
        if rig:
            extra = {"rig_rvec": cv2.Rodrigues(axes)[0].ravel(), "rig_tvec": origin}
        return CameraModel(cam.width, cam.height, cam.K, cam.dist, rvec, tvec, 0.0, **extra)
