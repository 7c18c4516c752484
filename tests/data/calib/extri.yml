%YAML:1.0
---
names:
  - "camA"
  - "camB"
R_camA: !!opencv-matrix
  rows: 3
  cols: 1
  dt: d
  data: [1.3298141309002371, 1.3298141309002371, -1.1265215728001363]
T_camA: !!opencv-matrix
  rows: 3
  cols: 1
  dt: d
  data: [0.0, 0.9863939238321437, 3.205780252454467]
R_camB: !!opencv-matrix
  rows: 3
  cols: 1
  dt: d
  data: [1.8157749899217606, 0.0, 0.0]
Rot_camB: !!opencv-matrix
  rows: 3
  cols: 3
  dt: d
  data: [1.0, 0.0, 0.0, 0.0, -0.24253562503633297, -0.9701425001453319, 0.0, 0.9701425001453319, -0.24253562503633297]
T_camB: !!opencv-matrix
  rows: 3
  cols: 1
  dt: d
  data: [0.0, 0.9701425001453319, 4.365641250653994]
