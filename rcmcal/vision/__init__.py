"""Vision: cameras, synthetic frames, segmentation, per-frame observation, RCM from frames.

Submodules are imported on demand (OpenCV is only loaded by the modules that need it):

- :mod:`rcmcal.vision.camera`: pinhole camera (OpenCV conventions), the simulated rig.
- :mod:`rcmcal.vision.camera_model`: the camera model per plane (K, distortion, plane pose).
- :mod:`rcmcal.vision.camera_files`: OpenCV FileStorage / ROS camera_info files, validated.
- :mod:`rcmcal.vision.frames`: listing and safely decoding frame files.
- :mod:`rcmcal.sim.render` and :mod:`rcmcal.sim.checkerboard`: synthetic needle and checkerboard
  frames.
- :mod:`rcmcal.vision.segment`: the segmenter protocol and :class:`Segmentation`.
- :mod:`rcmcal.vision.observe`: per-frame needle line, shoulder point, tip (an
  :mod:`~rcmcal.vision.observation`), by :mod:`~rcmcal.vision.needle_strips`,
  :mod:`~rcmcal.vision.hub_face` (which face rows: :mod:`rcmcal.uncertainty.face_size`) and
  :mod:`~rcmcal.vision.robust_line`.
- :mod:`rcmcal.vision.plane_map`: observations (pixels) -> plane millimetres.
- :mod:`rcmcal.vision.thick_parts`: the hub face seen obliquely, undone under the pinhole.
- :mod:`rcmcal.vision.needle_depth`: the needle's distance from the plane, from its width.
- :mod:`rcmcal.vision.evaluate`: frames -> RCM distance and deviation.
- :mod:`rcmcal.vision.calibrate_camera`: Zhang calibration; :mod:`rcmcal.vision.lens`
  chooses its distortion model by held-out views.
"""
