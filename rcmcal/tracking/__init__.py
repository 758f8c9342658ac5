"""An optical tracker as a measurement: pose files, pivot calibration, tracked needle lines.

- :mod:`rcmcal.tracking.poses`: the pose files the field writes (a folder of 4x4 matrices,
  NDI Track's CSV, PLUS sequence metafiles) read into a :class:`~rcmcal.tracking.poses.PoseSeries`;
- :mod:`rcmcal.tracking.pivot`: pivot calibration of a tracked tool's tip (least squares,
  RANSAC);
- :mod:`rcmcal.tracking.tool`: the tool definition (tip and needle axis in the marker frame);
- :mod:`rcmcal.tracking.sweep`: one maneuver's needle lines, its sweep plane and the shared
  RCM estimator;
- :mod:`rcmcal.tracking.driver`: the tracker driver contract and the recorded-file driver.

Units: millimetres and degrees at the interface, poses as 4x4 homogeneous matrices (mm).
"""
