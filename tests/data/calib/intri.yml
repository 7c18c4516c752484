%YAML:1.0
---
names:
  - "camA"
  - "camB"
K_camA: !!opencv-matrix
  rows: 3
  cols: 3
  dt: d
  data: [800.0, 0.0, 319.5, 0.0, 801.0, 239.5, 0.0, 0.0, 1.0]
dist_camA: !!opencv-matrix
  rows: 1
  cols: 5
  dt: d
  data: [-0.1, 0.01, 0.001, -0.0005, 0.0]
K_camB: !!opencv-matrix
  rows: 3
  cols: 3
  dt: d
  data: [1000.0, 0.0, 399.5, 0.0, 1000.0, 299.5, 0.0, 0.0, 1.0]
dist_camB: !!opencv-matrix
  rows: 1
  cols: 5
  dt: d
  data: [-0.2, 0.05, 0.0, 0.0, 0.001]
H_camB: 600
W_camB: 800
