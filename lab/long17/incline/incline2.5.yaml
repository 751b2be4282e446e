# brachia monkey-bar course. Units: m and rad. World frame: x forward at the start,
# y to the left, z up. Each bar: centre (x, y, z) and yaw (axis angle from the world
# y axis, in [-pi, pi]); length, diameter and end_caps default to `defaults`.
# Regenerate with: brachia design-course incline -p num_bars=30 -p spacing=0.4 -p height=2.0 -p angle_deg=2.5 -p up_bars=15 -p bar_length=1.2 -p bar_diameter=0.03 -p name=incline2.5 -p description= -o FILE
format: brachia-course
version: 1
name: incline2.5
description: 30 bars 0.4 m apart, 2.5° up for 15 bars then 2.5° down, from 2 m
generator:
  name: incline
  params:
    num_bars: 30
    spacing: 0.4
    height: 2.0
    angle_deg: 2.5
    up_bars: 15
    bar_length: 1.2
    bar_diameter: 0.03
    name: incline2.5
    description: ''
defaults:
  length: 1.2
  diameter: 0.03
  end_caps: {diameter: 0.09, thickness: 0.02}
bars:
  - {x: 0.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 0.4, y: 0.0, z: 2.017464, yaw: 0.0}
  - {x: 0.8, y: 0.0, z: 2.034929, yaw: 0.0}
  - {x: 1.2, y: 0.0, z: 2.052393, yaw: 0.0}
  - {x: 1.6, y: 0.0, z: 2.069858, yaw: 0.0}
  - {x: 2.0, y: 0.0, z: 2.087322, yaw: 0.0}
  - {x: 2.4, y: 0.0, z: 2.104786, yaw: 0.0}
  - {x: 2.8, y: 0.0, z: 2.122251, yaw: 0.0}
  - {x: 3.2, y: 0.0, z: 2.139715, yaw: 0.0}
  - {x: 3.6, y: 0.0, z: 2.157179, yaw: 0.0}
  - {x: 4.0, y: 0.0, z: 2.174644, yaw: 0.0}
  - {x: 4.4, y: 0.0, z: 2.192108, yaw: 0.0}
  - {x: 4.8, y: 0.0, z: 2.209573, yaw: 0.0}
  - {x: 5.2, y: 0.0, z: 2.227037, yaw: 0.0}
  - {x: 5.6, y: 0.0, z: 2.244501, yaw: 0.0}
  - {x: 6.0, y: 0.0, z: 2.261966, yaw: 0.0}
  - {x: 6.4, y: 0.0, z: 2.244501, yaw: 0.0}
  - {x: 6.8, y: 0.0, z: 2.227037, yaw: 0.0}
  - {x: 7.2, y: 0.0, z: 2.209573, yaw: 0.0}
  - {x: 7.6, y: 0.0, z: 2.192108, yaw: 0.0}
  - {x: 8.0, y: 0.0, z: 2.174644, yaw: 0.0}
  - {x: 8.4, y: 0.0, z: 2.157179, yaw: 0.0}
  - {x: 8.8, y: 0.0, z: 2.139715, yaw: 0.0}
  - {x: 9.2, y: 0.0, z: 2.122251, yaw: 0.0}
  - {x: 9.6, y: 0.0, z: 2.104786, yaw: 0.0}
  - {x: 10.0, y: 0.0, z: 2.087322, yaw: 0.0}
  - {x: 10.4, y: 0.0, z: 2.069858, yaw: 0.0}
  - {x: 10.8, y: 0.0, z: 2.052393, yaw: 0.0}
  - {x: 11.2, y: 0.0, z: 2.034929, yaw: 0.0}
  - {x: 11.6, y: 0.0, z: 2.017464, yaw: 0.0}
