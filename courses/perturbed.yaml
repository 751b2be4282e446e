# brachia monkey-bar course. Units: m and rad. World frame: x forward at the start,
# y to the left, z up. Each bar: centre (x, y, z) and yaw (axis angle from the world
# y axis, in [-pi, pi]); length, diameter and end_caps default to `defaults`.
# Regenerate with: brachia design-course perturbed -p num_bars=40 -p spacing=0.4 -p height=2.0 -p interval_noise=0.02 -p height_noise=0.04 -p yaw_noise=0.2 -p seed=0 -p bar_length=1.2 -p bar_diameter=0.03 -p name=perturbed -p description= -o FILE
format: brachia-course
version: 1
name: perturbed
description: 40 bars, 0.4 m ± 0.02 m apart, height 2 m ± 0.04 m, yaw ± 0.2 rad (seed 0)
generator:
  name: perturbed
  params:
    num_bars: 40
    spacing: 0.4
    height: 2.0
    interval_noise: 0.02
    height_noise: 0.04
    yaw_noise: 0.2
    seed: 0
    bar_length: 1.2
    bar_diameter: 0.03
    name: perturbed
    description: ''
defaults:
  length: 1.2
  diameter: 0.03
  end_caps: {diameter: 0.09, thickness: 0.02}
bars:
  - {x: 0.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 0.413777, y: 0.0, z: 2.020636, yaw: -0.031771}
  - {x: 0.804134, y: 0.0, z: 2.000902, yaw: -0.038026}
  - {x: 1.215485, y: 0.0, z: 1.984265, yaw: -0.009361}
  - {x: 1.618821, y: 0.0, z: 2.032649, yaw: 0.001875}
  - {x: 2.010094, y: 0.0, z: 2.020464, yaw: 0.047348}
  - {x: 2.400115, y: 0.0, z: 2.03278, yaw: 0.193114}
  - {x: 2.812523, y: 0.0, z: 2.032173, yaw: -0.075941}
  - {x: 3.221716, y: 0.0, z: 2.031907, yaw: 0.073594}
  - {x: 3.620602, y: 0.0, z: 1.968056, yaw: -0.026331}
  - {x: 4.025038, y: 0.0, z: 2.033041, yaw: 0.186643}
  - {x: 4.424118, y: 0.0, z: 2.029225, yaw: -0.095803}
  - {x: 4.836319, y: 0.0, z: 2.003896, yaw: -0.194383}
  - {x: 5.245107, y: 0.0, z: 1.991906, yaw: 0.129938}
  - {x: 5.651834, y: 0.0, z: 1.960091, yaw: -0.002569}
  - {x: 6.066538, y: 0.0, z: 1.979513, yaw: -0.069918}
  - {x: 6.481356, y: 0.0, z: 1.975285, yaw: 0.027004}
  - {x: 6.870901, y: 0.0, z: 2.037403, yaw: 0.121272}
  - {x: 7.26882, y: 0.0, z: 1.966436, yaw: -0.071978}
  - {x: 7.669138, y: 0.0, z: 2.034627, yaw: -0.156377}
  - {x: 8.071188, y: 0.0, z: 2.016525, yaw: 0.018976}
  - {x: 8.483767, y: 0.0, z: 2.003223, yaw: 0.185535}
  - {x: 8.887894, y: 0.0, z: 2.007009, yaw: -0.022004}
  - {x: 9.291746, y: 0.0, z: 1.990792, yaw: 0.03026}
  - {x: 9.683359, y: 0.0, z: 1.975151, yaw: -0.125308}
  - {x: 10.08787, y: 0.0, z: 2.012533, yaw: -0.009388}
  - {x: 10.471463, y: 0.0, z: 2.020608, yaw: 0.150708}
  - {x: 10.888398, y: 0.0, z: 2.027397, yaw: 0.159269}
  - {x: 11.305321, y: 0.0, z: 2.003248, yaw: -0.043482}
  - {x: 11.713533, y: 0.0, z: 1.982051, yaw: 0.124651}
  - {x: 12.127512, y: 0.0, z: 2.031603, yaw: 0.03592}
  - {x: 12.545503, y: 0.0, z: 2.006376, yaw: -0.019775}
  - {x: 12.951913, y: 0.0, z: 2.039701, yaw: 0.166776}
  - {x: 13.363646, y: 0.0, z: 1.96659, yaw: 0.045113}
  - {x: 13.763103, y: 0.0, z: 2.010412, yaw: 0.138031}
  - {x: 14.152825, y: 0.0, z: 2.018519, yaw: -0.153146}
  - {x: 14.541643, y: 0.0, z: 2.023567, yaw: -0.066986}
  - {x: 14.95428, y: 0.0, z: 1.968049, yaw: -0.141457}
  - {x: 15.362187, y: 0.0, z: 1.963619, yaw: 0.029546}
  - {x: 15.778587, y: 0.0, z: 2.002736, yaw: 0.072236}
