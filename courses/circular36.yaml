# brachia monkey-bar course. Units: m and rad. World frame: x forward at the start,
# y to the left, z up. Each bar: centre (x, y, z) and yaw (axis angle from the world
# y axis, in [-pi, pi]); length, diameter and end_caps default to `defaults`.
# Regenerate with: brachia design-course circular -p num_bars=36 -p spacing=0.4 -p height=2.0 -p bar_length=1.2 -p bar_diameter=0.03 -p name=circular36 -p description= -o FILE
format: brachia-course
version: 1
name: circular36
description: 36 radial bars on a circle of radius 2.292 m, 0.4 m apart along the path, counter-clockwise, at 2 m
generator:
  name: circular
  params:
    num_bars: 36
    spacing: 0.4
    height: 2.0
    bar_length: 1.2
    bar_diameter: 0.03
    name: circular36
    description: ''
defaults:
  length: 1.2
  diameter: 0.03
  end_caps: {diameter: 0.09, thickness: 0.02}
bars:
  - {x: 0.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 0.397972, y: 0.034818, z: 2.0, yaw: 0.174533}
  - {x: 0.783852, y: 0.138214, z: 2.0, yaw: 0.349066}
  - {x: 1.145916, y: 0.307047, z: 2.0, yaw: 0.523599}
  - {x: 1.473161, y: 0.536187, z: 2.0, yaw: 0.698132}
  - {x: 1.755645, y: 0.81867, z: 2.0, yaw: 0.872665}
  - {x: 1.984784, y: 1.145916, z: 2.0, yaw: 1.047198}
  - {x: 2.153617, y: 1.507979, z: 2.0, yaw: 1.22173}
  - {x: 2.257013, y: 1.893859, z: 2.0, yaw: 1.396263}
  - {x: 2.291831, y: 2.291831, z: 2.0, yaw: 1.570796}
  - {x: 2.257013, y: 2.689803, z: 2.0, yaw: 1.745329}
  - {x: 2.153617, y: 3.075684, z: 2.0, yaw: 1.919862}
  - {x: 1.984784, y: 3.437747, z: 2.0, yaw: 2.094395}
  - {x: 1.755645, y: 3.764992, z: 2.0, yaw: 2.268928}
  - {x: 1.473161, y: 4.047476, z: 2.0, yaw: 2.443461}
  - {x: 1.145916, y: 4.276615, z: 2.0, yaw: 2.617994}
  - {x: 0.783852, y: 4.445448, z: 2.0, yaw: 2.792527}
  - {x: 0.397972, y: 4.548844, z: 2.0, yaw: 2.96706}
  - {x: 0.0, y: 4.583662, z: 2.0, yaw: 3.141592653589793}
  - {x: -0.397972, y: 4.548844, z: 2.0, yaw: -2.96706}
  - {x: -0.783852, y: 4.445448, z: 2.0, yaw: -2.792527}
  - {x: -1.145916, y: 4.276615, z: 2.0, yaw: -2.617994}
  - {x: -1.473161, y: 4.047476, z: 2.0, yaw: -2.443461}
  - {x: -1.755645, y: 3.764992, z: 2.0, yaw: -2.268928}
  - {x: -1.984784, y: 3.437747, z: 2.0, yaw: -2.094395}
  - {x: -2.153617, y: 3.075684, z: 2.0, yaw: -1.919862}
  - {x: -2.257013, y: 2.689803, z: 2.0, yaw: -1.745329}
  - {x: -2.291831, y: 2.291831, z: 2.0, yaw: -1.570796}
  - {x: -2.257013, y: 1.893859, z: 2.0, yaw: -1.396263}
  - {x: -2.153617, y: 1.507979, z: 2.0, yaw: -1.22173}
  - {x: -1.984784, y: 1.145916, z: 2.0, yaw: -1.047198}
  - {x: -1.755645, y: 0.81867, z: 2.0, yaw: -0.872665}
  - {x: -1.473161, y: 0.536187, z: 2.0, yaw: -0.698132}
  - {x: -1.145916, y: 0.307047, z: 2.0, yaw: -0.523599}
  - {x: -0.783852, y: 0.138214, z: 2.0, yaw: -0.349066}
  - {x: -0.397972, y: 0.034818, z: 2.0, yaw: -0.174533}
