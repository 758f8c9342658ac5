"""Vision: cameras, synthetic frames, segmentation, per-frame observation, RCM from frames.

Submodules are imported on demand (OpenCV is only loaded by the modules that need it):

- :mod:`rcmcal.vision.camera`: pinhole camera (OpenCV conventions), YAML, simulated rig.
- :mod:`rcmcal.vision.render`: synthetic needle and checkerboard frames.
- :mod:`rcmcal.vision.segment`: the segmenter protocol and :class:`Segmentation`.
- :mod:`rcmcal.vision.observe`: per-frame needle line, shoulder point, tip side.
- :mod:`rcmcal.vision.evaluate`: frames -> RCM distance and deviation.
- :mod:`rcmcal.vision.calibrate_camera`: Zhang calibration, pixel size at the board.
"""
