# brachia monkey-bar course. Units: m and rad. World frame: x forward at the start,
# y to the left, z up. Each bar: centre (x, y, z) and yaw (axis angle from the world
# y axis, in [-pi, pi]); length, diameter and end_caps default to `defaults`.
# Regenerate with: brachia design-course varied -p num_bars=30 -p spacing=0.4 -p height=3.424 -p turn=0.0 -p climb=-0.122173 -p spacing_noise=0.0 -p height_noise=0.0 -p yaw_noise=0.0 -p bar_diameter=0.03 -p diameter_noise=0.0 -p bar_length=1.2 -p seed=0 -p name=heldout-descent7 -p "description=held out: 30 bars descending at 7 degrees from 3.42 m to 2.0 m" -o FILE
format: brachia-course
version: 1
name: heldout-descent7
description: 'held out: 30 bars descending at 7 degrees from 3.42 m to 2.0 m'
generator:
  name: varied
  params:
    num_bars: 30
    spacing: 0.4
    height: 3.424
    turn: 0.0
    climb: -0.122173
    spacing_noise: 0.0
    height_noise: 0.0
    yaw_noise: 0.0
    bar_diameter: 0.03
    diameter_noise: 0.0
    bar_length: 1.2
    seed: 0
    name: heldout-descent7
    description: 'held out: 30 bars descending at 7 degrees from 3.42 m to 2.0 m'
defaults:
  length: 1.2
  diameter: 0.03
  end_caps: {diameter: 0.09, thickness: 0.02}
bars:
  - {x: 0.0, y: 0.0, z: 3.424, yaw: 0.0}
  - {x: 0.4, y: 0.0, z: 3.374886, yaw: 0.0}
  - {x: 0.8, y: 0.0, z: 3.325772, yaw: 0.0}
  - {x: 1.2, y: 0.0, z: 3.276659, yaw: 0.0}
  - {x: 1.6, y: 0.0, z: 3.227545, yaw: 0.0}
  - {x: 2.0, y: 0.0, z: 3.178431, yaw: 0.0}
  - {x: 2.4, y: 0.0, z: 3.129317, yaw: 0.0}
  - {x: 2.8, y: 0.0, z: 3.080203, yaw: 0.0}
  - {x: 3.2, y: 0.0, z: 3.03109, yaw: 0.0}
  - {x: 3.6, y: 0.0, z: 2.981976, yaw: 0.0}
  - {x: 4.0, y: 0.0, z: 2.932862, yaw: 0.0}
  - {x: 4.4, y: 0.0, z: 2.883748, yaw: 0.0}
  - {x: 4.8, y: 0.0, z: 2.834634, yaw: 0.0}
  - {x: 5.2, y: 0.0, z: 2.785521, yaw: 0.0}
  - {x: 5.6, y: 0.0, z: 2.736407, yaw: 0.0}
  - {x: 6.0, y: 0.0, z: 2.687293, yaw: 0.0}
  - {x: 6.4, y: 0.0, z: 2.638179, yaw: 0.0}
  - {x: 6.8, y: 0.0, z: 2.589065, yaw: 0.0}
  - {x: 7.2, y: 0.0, z: 2.539952, yaw: 0.0}
  - {x: 7.6, y: 0.0, z: 2.490838, yaw: 0.0}
  - {x: 8.0, y: 0.0, z: 2.441724, yaw: 0.0}
  - {x: 8.4, y: 0.0, z: 2.39261, yaw: 0.0}
  - {x: 8.8, y: 0.0, z: 2.343496, yaw: 0.0}
  - {x: 9.2, y: 0.0, z: 2.294382, yaw: 0.0}
  - {x: 9.6, y: 0.0, z: 2.245269, yaw: 0.0}
  - {x: 10.0, y: 0.0, z: 2.196155, yaw: 0.0}
  - {x: 10.4, y: 0.0, z: 2.147041, yaw: 0.0}
  - {x: 10.8, y: 0.0, z: 2.097927, yaw: 0.0}
  - {x: 11.2, y: 0.0, z: 2.048813, yaw: 0.0}
  - {x: 11.6, y: 0.0, z: 1.9997, yaw: 0.0}
