# brachia monkey-bar course. Units: m and rad. World frame: x forward at the start,
# y to the left, z up. Each bar: centre (x, y, z) and yaw (axis angle from the world
# y axis, in [-pi, pi]); length, diameter and end_caps default to `defaults`.
# Regenerate with: brachia design-course varied -p num_bars=36 -p spacing=0.4 -p height=2.0 -p turn=-0.15708 -p climb=0.0 -p spacing_noise=0.0 -p height_noise=0.0 -p yaw_noise=0.0 -p bar_diameter=0.03 -p diameter_noise=0.0 -p bar_length=1.2 -p seed=0 -p name=heldout-right9 -p "description=held out: 36 bars turning right 9 degrees per bar (circular36 turns left 10)" -o FILE
format: brachia-course
version: 1
name: heldout-right9
description: 'held out: 36 bars turning right 9 degrees per bar (circular36 turns left 10)'
generator:
  name: varied
  params:
    num_bars: 36
    spacing: 0.4
    height: 2.0
    turn: -0.15708
    climb: 0.0
    spacing_noise: 0.0
    height_noise: 0.0
    yaw_noise: 0.0
    bar_diameter: 0.03
    diameter_noise: 0.0
    bar_length: 1.2
    seed: 0
    name: heldout-right9
    description: 'held out: 36 bars turning right 9 degrees per bar (circular36 turns left 10)'
defaults:
  length: 1.2
  diameter: 0.03
  end_caps: {diameter: 0.09, thickness: 0.02}
bars:
  - {x: 0.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 0.398357, y: -0.031351, z: 2.0, yaw: -0.15708}
  - {x: 0.786905, y: -0.124634, z: 2.0, yaw: -0.31416}
  - {x: 1.156077, y: -0.27755, z: 2.0, yaw: -0.47124}
  - {x: 1.496782, y: -0.486335, z: 2.0, yaw: -0.62832}
  - {x: 1.800632, y: -0.745848, z: 2.0, yaw: -0.7854}
  - {x: 2.060143, y: -1.049698, z: 2.0, yaw: -0.94248}
  - {x: 2.268927, y: -1.390404, z: 2.0, yaw: -1.09956}
  - {x: 2.421842, y: -1.759577, z: 2.0, yaw: -1.25664}
  - {x: 2.515123, y: -2.148125, z: 2.0, yaw: -1.41372}
  - {x: 2.546473, y: -2.546482, z: 2.0, yaw: -1.5708}
  - {x: 2.51512, y: -2.944839, z: 2.0, yaw: -1.72788}
  - {x: 2.421836, y: -3.333387, z: 2.0, yaw: -1.88496}
  - {x: 2.268919, y: -3.702559, z: 2.0, yaw: -2.04204}
  - {x: 2.060132, y: -4.043263, z: 2.0, yaw: -2.19912}
  - {x: 1.800619, y: -4.347111, z: 2.0, yaw: -2.3562}
  - {x: 1.496767, y: -4.606622, z: 2.0, yaw: -2.51328}
  - {x: 1.15606, y: -4.815405, z: 2.0, yaw: -2.67036}
  - {x: 0.786887, y: -4.968318, z: 2.0, yaw: -2.82744}
  - {x: 0.398339, y: -5.061598, z: 2.0, yaw: -2.98452}
  - {x: -1.9e-05, y: -5.092946, z: 2.0, yaw: 3.141585}
  - {x: -0.398376, y: -5.061592, z: 2.0, yaw: 2.984505}
  - {x: -0.786923, y: -4.968307, z: 2.0, yaw: 2.827425}
  - {x: -1.156094, y: -4.815388, z: 2.0, yaw: 2.670345}
  - {x: -1.496798, y: -4.6066, z: 2.0, yaw: 2.513265}
  - {x: -1.800645, y: -4.347085, z: 2.0, yaw: 2.356185}
  - {x: -2.060154, y: -4.043233, z: 2.0, yaw: 2.199105}
  - {x: -2.268936, y: -3.702525, z: 2.0, yaw: 2.042025}
  - {x: -2.421848, y: -3.333352, z: 2.0, yaw: 1.884945}
  - {x: -2.515126, y: -2.944803, z: 2.0, yaw: 1.727865}
  - {x: -2.546473, y: -2.546445, z: 2.0, yaw: 1.570785}
  - {x: -2.515117, y: -2.148088, z: 2.0, yaw: 1.413705}
  - {x: -2.421831, y: -1.759541, z: 2.0, yaw: 1.256625}
  - {x: -2.26891, y: -1.390371, z: 2.0, yaw: 1.099545}
  - {x: -2.060121, y: -1.049668, z: 2.0, yaw: 0.942465}
  - {x: -1.800605, y: -0.745822, z: 2.0, yaw: 0.785385}
