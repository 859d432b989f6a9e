%YAML:1.0
---
image_width: 720
image_height: 486
M1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 430., 0., 359.5, 0., 430., 242.5, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.30, 0.12, 0., 0., 0. ]
M2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 429., 0., 361., 0., 430., 241., 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.29, 0.11, 0., 0., 0. ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -5., 0.02, 0.05 ]
