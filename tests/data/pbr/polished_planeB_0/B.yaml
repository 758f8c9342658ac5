%YAML:1.0
---
image_width: 825
image_height: 448
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 4687.5, 0.0, 349.5, 0.0, 4687.5, 208.5, 0.0, 0.0, 1.0 ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0.0, 0.0, 0.0, 0.0, 0.0 ]
plane_rvec: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 3.141592653589793, 0.0, 0.0 ]
plane_tvec: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0.001, 0.0, 0.15 ]
rig_rvec: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -1.5707963267948966, 0.0, 0.0 ]
rig_tvec: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0.0, 0.0, 0.0 ]
rms_px: 0.0
