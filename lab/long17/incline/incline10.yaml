# brachia monkey-bar course. Units: m and rad. World frame: x forward at the start,
# y to the left, z up. Each bar: centre (x, y, z) and yaw (axis angle from the world
# y axis, in [-pi, pi]); length, diameter and end_caps default to `defaults`.
# Regenerate with: brachia design-course incline -p num_bars=30 -p spacing=0.4 -p height=2.0 -p angle_deg=10.0 -p up_bars=15 -p bar_length=1.2 -p bar_diameter=0.03 -p name=incline10 -p description= -o FILE
format: brachia-course
version: 1
name: incline10
description: 30 bars 0.4 m apart, 10° up for 15 bars then 10° down, from 2 m
generator:
  name: incline
  params:
    num_bars: 30
    spacing: 0.4
    height: 2.0
    angle_deg: 10.0
    up_bars: 15
    bar_length: 1.2
    bar_diameter: 0.03
    name: incline10
    description: ''
defaults:
  length: 1.2
  diameter: 0.03
  end_caps: {diameter: 0.09, thickness: 0.02}
bars:
  - {x: 0.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 0.4, y: 0.0, z: 2.070531, yaw: 0.0}
  - {x: 0.8, y: 0.0, z: 2.141062, yaw: 0.0}
  - {x: 1.2, y: 0.0, z: 2.211592, yaw: 0.0}
  - {x: 1.6, y: 0.0, z: 2.282123, yaw: 0.0}
  - {x: 2.0, y: 0.0, z: 2.352654, yaw: 0.0}
  - {x: 2.4, y: 0.0, z: 2.423185, yaw: 0.0}
  - {x: 2.8, y: 0.0, z: 2.493716, yaw: 0.0}
  - {x: 3.2, y: 0.0, z: 2.564246, yaw: 0.0}
  - {x: 3.6, y: 0.0, z: 2.634777, yaw: 0.0}
  - {x: 4.0, y: 0.0, z: 2.705308, yaw: 0.0}
  - {x: 4.4, y: 0.0, z: 2.775839, yaw: 0.0}
  - {x: 4.8, y: 0.0, z: 2.84637, yaw: 0.0}
  - {x: 5.2, y: 0.0, z: 2.9169, yaw: 0.0}
  - {x: 5.6, y: 0.0, z: 2.987431, yaw: 0.0}
  - {x: 6.0, y: 0.0, z: 3.057962, yaw: 0.0}
  - {x: 6.4, y: 0.0, z: 2.987431, yaw: 0.0}
  - {x: 6.8, y: 0.0, z: 2.9169, yaw: 0.0}
  - {x: 7.2, y: 0.0, z: 2.84637, yaw: 0.0}
  - {x: 7.6, y: 0.0, z: 2.775839, yaw: 0.0}
  - {x: 8.0, y: 0.0, z: 2.705308, yaw: 0.0}
  - {x: 8.4, y: 0.0, z: 2.634777, yaw: 0.0}
  - {x: 8.8, y: 0.0, z: 2.564246, yaw: 0.0}
  - {x: 9.2, y: 0.0, z: 2.493716, yaw: 0.0}
  - {x: 9.6, y: 0.0, z: 2.423185, yaw: 0.0}
  - {x: 10.0, y: 0.0, z: 2.352654, yaw: 0.0}
  - {x: 10.4, y: 0.0, z: 2.282123, yaw: 0.0}
  - {x: 10.8, y: 0.0, z: 2.211592, yaw: 0.0}
  - {x: 11.2, y: 0.0, z: 2.141062, yaw: 0.0}
  - {x: 11.6, y: 0.0, z: 2.070531, yaw: 0.0}
