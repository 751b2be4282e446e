# brachia monkey-bar course. Units: m and rad. World frame: x forward at the start,
# y to the left, z up. Each bar: centre (x, y, z) and yaw (axis angle from the world
# y axis, in [-pi, pi]); length, diameter and end_caps default to `defaults`.
# Regenerate with: brachia design-course straight -p num_bars=4 -p spacing=0.4 -p height=2.0 -p bar_length=1.2 -p bar_diameter=0.03 -p name=hw4 -p "description=hardware course (paper §V-B): 4 bars 0.4 m apart" -o FILE
format: brachia-course
version: 1
name: hw4
description: 'hardware course (paper §V-B): 4 bars 0.4 m apart'
generator:
  name: straight
  params:
    num_bars: 4
    spacing: 0.4
    height: 2.0
    bar_length: 1.2
    bar_diameter: 0.03
    name: hw4
    description: 'hardware course (paper §V-B): 4 bars 0.4 m apart'
defaults:
  length: 1.2
  diameter: 0.03
  end_caps: {diameter: 0.09, thickness: 0.02}
bars:
  - {x: 0.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 0.4, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 0.8, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 1.2, y: 0.0, z: 2.0, yaw: 0.0}
