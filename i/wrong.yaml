%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1499.9999999999998, 0.0, 319.5, 0.0, 1499.9999999999998, 239.5, 0.0, 0.0, 1.0 ]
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
   data: [ 0.0, 0.0, 0.15 ]
