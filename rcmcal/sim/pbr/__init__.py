"""Physically based test renders (Mitsuba 3, ``scalar_rgb``, CPU): needles as cameras see them.

A test tool, not part of the measurement: a polished (conductor) or matte needle with a
rounded tip, a plastic hub, one backlight per camera and a room-like surround, seen by the two
cameras of a rig in one world, both backlights lit at once, so that each camera sees the needle
side-on to the other and polished metal mirrors the other camera's backlight.

- :mod:`rcmcal.sim.pbr.rig`: the geometry (a pivot maneuver in camera A's plane), the two
  cameras (windows of a 2012 x 1518 sensor, pinhole or distorted), their camera files sharing
  one rig frame, and the ground truth. No renderer needed.
- :mod:`rcmcal.sim.pbr.mitsuba_render`: the Mitsuba scene and its renders (``mitsuba`` is
  imported only inside it: ``pip install 'rcmcal[pbr]'``).
- :mod:`rcmcal.sim.pbr.sets`: a maneuver's frames of both cameras written as folders, with the
  camera files and ``truth.json``.
"""
