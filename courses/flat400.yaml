# brachia monkey-bar course. Units: m and rad. World frame: x forward at the start,
# y to the left, z up. Each bar: centre (x, y, z) and yaw (axis angle from the world
# y axis, in [-pi, pi]); length, diameter and end_caps default to `defaults`.
# Regenerate with: brachia design-course straight -p num_bars=40 -p spacing=0.4 -p height=2.0 -p bar_length=1.2 -p bar_diameter=0.03 -p name=flat400 -p description= -o FILE
format: brachia-course
version: 1
name: flat400
description: 40 straight bars, 0.4 m apart at 2 m
generator:
  name: straight
  params:
    num_bars: 40
    spacing: 0.4
    height: 2.0
    bar_length: 1.2
    bar_diameter: 0.03
    name: flat400
    description: ''
defaults:
  length: 1.2
  diameter: 0.03
  end_caps: {diameter: 0.09, thickness: 0.02}
bars:
  - {x: 0.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 0.4, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 0.8, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 1.2, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 1.6, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 2.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 2.4, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 2.8, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 3.2, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 3.6, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 4.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 4.4, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 4.8, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 5.2, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 5.6, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 6.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 6.4, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 6.8, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 7.2, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 7.6, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 8.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 8.4, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 8.8, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 9.2, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 9.6, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 10.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 10.4, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 10.8, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 11.2, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 11.6, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 12.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 12.4, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 12.8, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 13.2, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 13.6, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 14.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 14.4, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 14.8, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 15.2, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 15.6, y: 0.0, z: 2.0, yaw: 0.0}
