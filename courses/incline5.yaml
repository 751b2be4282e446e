# brachia monkey-bar course. Units: m and rad. World frame: x forward at the start,
# y to the left, z up. Each bar: centre (x, y, z) and yaw (axis angle from the world
# y axis, in [-pi, pi]); length, diameter and end_caps default to `defaults`.
# Regenerate with: brachia design-course incline -p num_bars=30 -p spacing=0.4 -p height=2.0 -p angle_deg=5.0 -p up_bars=15 -p bar_length=1.2 -p bar_diameter=0.03 -p name=incline5 -p description= -o FILE
format: brachia-course
version: 1
name: incline5
description: 30 bars 0.4 m apart, 5° up for 15 bars then 5° down, from 2 m
generator:
  name: incline
  params:
    num_bars: 30
    spacing: 0.4
    height: 2.0
    angle_deg: 5.0
    up_bars: 15
    bar_length: 1.2
    bar_diameter: 0.03
    name: incline5
    description: ''
defaults:
  length: 1.2
  diameter: 0.03
  end_caps: {diameter: 0.09, thickness: 0.02}
bars:
  - {x: 0.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 0.4, y: 0.0, z: 2.034995, yaw: 0.0}
  - {x: 0.8, y: 0.0, z: 2.069991, yaw: 0.0}
  - {x: 1.2, y: 0.0, z: 2.104986, yaw: 0.0}
  - {x: 1.6, y: 0.0, z: 2.139982, yaw: 0.0}
  - {x: 2.0, y: 0.0, z: 2.174977, yaw: 0.0}
  - {x: 2.4, y: 0.0, z: 2.209973, yaw: 0.0}
  - {x: 2.8, y: 0.0, z: 2.244968, yaw: 0.0}
  - {x: 3.2, y: 0.0, z: 2.279964, yaw: 0.0}
  - {x: 3.6, y: 0.0, z: 2.314959, yaw: 0.0}
  - {x: 4.0, y: 0.0, z: 2.349955, yaw: 0.0}
  - {x: 4.4, y: 0.0, z: 2.38495, yaw: 0.0}
  - {x: 4.8, y: 0.0, z: 2.419946, yaw: 0.0}
  - {x: 5.2, y: 0.0, z: 2.454941, yaw: 0.0}
  - {x: 5.6, y: 0.0, z: 2.489937, yaw: 0.0}
  - {x: 6.0, y: 0.0, z: 2.524932, yaw: 0.0}
  - {x: 6.4, y: 0.0, z: 2.489937, yaw: 0.0}
  - {x: 6.8, y: 0.0, z: 2.454941, yaw: 0.0}
  - {x: 7.2, y: 0.0, z: 2.419946, yaw: 0.0}
  - {x: 7.6, y: 0.0, z: 2.38495, yaw: 0.0}
  - {x: 8.0, y: 0.0, z: 2.349955, yaw: 0.0}
  - {x: 8.4, y: 0.0, z: 2.314959, yaw: 0.0}
  - {x: 8.8, y: 0.0, z: 2.279964, yaw: 0.0}
  - {x: 9.2, y: 0.0, z: 2.244968, yaw: 0.0}
  - {x: 9.6, y: 0.0, z: 2.209973, yaw: 0.0}
  - {x: 10.0, y: 0.0, z: 2.174977, yaw: 0.0}
  - {x: 10.4, y: 0.0, z: 2.139982, yaw: 0.0}
  - {x: 10.8, y: 0.0, z: 2.104986, yaw: 0.0}
  - {x: 11.2, y: 0.0, z: 2.069991, yaw: 0.0}
  - {x: 11.6, y: 0.0, z: 2.034995, yaw: 0.0}
