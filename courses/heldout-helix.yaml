# brachia monkey-bar course. Units: m and rad. World frame: x forward at the start,
# y to the left, z up. Each bar: centre (x, y, z) and yaw (axis angle from the world
# y axis, in [-pi, pi]); length, diameter and end_caps default to `defaults`.
# Regenerate with: brachia design-course varied -p num_bars=36 -p spacing=0.4 -p height=2.0 -p turn=0.10472 -p climb=0.069813 -p spacing_noise=0.0 -p height_noise=0.0 -p yaw_noise=0.0 -p bar_diameter=0.03 -p diameter_noise=0.0 -p bar_length=1.2 -p seed=0 -p name=heldout-helix -p "description=held out: 36 bars turning left 6 degrees per bar while climbing at 4 degrees" -o FILE
format: brachia-course
version: 1
name: heldout-helix
description: 'held out: 36 bars turning left 6 degrees per bar while climbing at 4 degrees'
generator:
  name: varied
  params:
    num_bars: 36
    spacing: 0.4
    height: 2.0
    turn: 0.10472
    climb: 0.069813
    spacing_noise: 0.0
    height_noise: 0.0
    yaw_noise: 0.0
    bar_diameter: 0.03
    diameter_noise: 0.0
    bar_length: 1.2
    seed: 0
    name: heldout-helix
    description: 'held out: 36 bars turning left 6 degrees per bar while climbing at 4 degrees'
defaults:
  length: 1.2
  diameter: 0.03
  end_caps: {diameter: 0.09, thickness: 0.02}
bars:
  - {x: 0.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 0.399269, y: 0.020925, z: 2.027958, yaw: 0.10472}
  - {x: 0.794164, y: 0.08347, z: 2.055916, yaw: 0.20944}
  - {x: 1.180358, y: 0.186951, z: 2.083874, yaw: 0.31416}
  - {x: 1.553619, y: 0.330233, z: 2.111832, yaw: 0.41888}
  - {x: 1.909859, y: 0.511746, z: 2.139789, yaw: 0.5236}
  - {x: 2.245174, y: 0.729503, z: 2.167747, yaw: 0.62832}
  - {x: 2.55589, y: 0.981117, z: 2.195705, yaw: 0.73304}
  - {x: 2.838603, y: 1.263831, z: 2.223663, yaw: 0.83776}
  - {x: 3.090215, y: 1.574547, z: 2.251621, yaw: 0.94248}
  - {x: 3.30797, y: 1.909863, z: 2.279579, yaw: 1.0472}
  - {x: 3.489483, y: 2.266103, z: 2.307537, yaw: 1.15192}
  - {x: 3.632763, y: 2.639365, z: 2.335495, yaw: 1.25664}
  - {x: 3.736242, y: 3.025559, z: 2.363452, yaw: 1.36136}
  - {x: 3.798786, y: 3.420454, z: 2.39141, yaw: 1.46608}
  - {x: 3.81971, y: 3.819724, z: 2.419368, yaw: 1.5708}
  - {x: 3.798783, y: 4.218993, z: 2.447326, yaw: 1.67552}
  - {x: 3.736237, y: 4.613888, z: 2.475284, yaw: 1.78024}
  - {x: 3.632755, y: 5.000081, z: 2.503242, yaw: 1.88496}
  - {x: 3.489471, y: 5.373342, z: 2.5312, yaw: 1.98968}
  - {x: 3.307956, y: 5.729581, z: 2.559158, yaw: 2.0944}
  - {x: 3.090199, y: 6.064895, z: 2.587115, yaw: 2.19912}
  - {x: 2.838584, y: 6.37561, z: 2.615073, yaw: 2.30384}
  - {x: 2.555869, y: 6.658322, z: 2.643031, yaw: 2.40856}
  - {x: 2.245151, y: 6.909933, z: 2.670989, yaw: 2.51328}
  - {x: 1.909835, y: 7.127687, z: 2.698947, yaw: 2.618}
  - {x: 1.553594, y: 7.309198, z: 2.726905, yaw: 2.72272}
  - {x: 1.180331, y: 7.452477, z: 2.754863, yaw: 2.82744}
  - {x: 0.794137, y: 7.555955, z: 2.782821, yaw: 2.93216}
  - {x: 0.399241, y: 7.618497, z: 2.810778, yaw: 3.03688}
  - {x: -2.8e-05, y: 7.639419, z: 2.838736, yaw: -3.141585}
  - {x: -0.399297, y: 7.618492, z: 2.866694, yaw: -3.036865}
  - {x: -0.794192, y: 7.555943, z: 2.894652, yaw: -2.932145}
  - {x: -1.180385, y: 7.45246, z: 2.92261, yaw: -2.827425}
  - {x: -1.553645, y: 7.309175, z: 2.950568, yaw: -2.722705}
  - {x: -1.909883, y: 7.127659, z: 2.978526, yaw: -2.617985}
