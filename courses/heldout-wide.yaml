# brachia monkey-bar course. Units: m and rad. World frame: x forward at the start,
# y to the left, z up. Each bar: centre (x, y, z) and yaw (axis angle from the world
# y axis, in [-pi, pi]); length, diameter and end_caps default to `defaults`.
# Regenerate with: brachia design-course varied -p num_bars=40 -p spacing=0.46 -p height=2.0 -p turn=0.0 -p climb=0.0 -p spacing_noise=0.02 -p height_noise=0.04 -p yaw_noise=0.2 -p bar_diameter=0.03 -p diameter_noise=0.0 -p bar_length=1.2 -p seed=7 -p name=heldout-wide -p "description=held out: 40 bars 0.46 m apart (training 0.35-0.45) with the SPEC noise, seed 7" -o FILE
format: brachia-course
version: 1
name: heldout-wide
description: 'held out: 40 bars 0.46 m apart (training 0.35-0.45) with the SPEC noise, seed 7'
generator:
  name: varied
  params:
    num_bars: 40
    spacing: 0.46
    height: 2.0
    turn: 0.0
    climb: 0.0
    spacing_noise: 0.02
    height_noise: 0.04
    yaw_noise: 0.2
    bar_diameter: 0.03
    diameter_noise: 0.0
    bar_length: 1.2
    seed: 7
    name: heldout-wide
    description: 'held out: 40 bars 0.46 m apart (training 0.35-0.45) with the SPEC noise, seed 7'
defaults:
  length: 1.2
  diameter: 0.03
  end_caps: {diameter: 0.09, thickness: 0.02}
bars:
  - {x: 0.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 0.446034, y: 0.0, z: 2.012075, yaw: -0.171025}
  - {x: 0.900662, y: 0.0, z: 1.96464, yaw: 0.002974}
  - {x: 1.358007, y: 0.0, z: 1.965588, yaw: -0.163715}
  - {x: 1.831081, y: 0.0, z: 1.969904, yaw: -0.110704}
  - {x: 2.30899, y: 0.0, z: 2.006168, yaw: -0.041328}
  - {x: 2.750853, y: 0.0, z: 2.028677, yaw: -0.084156}
  - {x: 3.195565, y: 0.0, z: 1.984679, yaw: 0.126451}
  - {x: 3.658829, y: 0.0, z: 2.011113, yaw: -0.051041}
  - {x: 4.10134, y: 0.0, z: 1.964768, yaw: -0.117617}
  - {x: 4.558444, y: 0.0, z: 1.985132, yaw: 0.034225}
  - {x: 5.010435, y: 0.0, z: 2.02355, yaw: 0.079598}
  - {x: 5.473412, y: 0.0, z: 2.002016, yaw: 0.150055}
  - {x: 5.924929, y: 0.0, z: 2.038414, yaw: -0.152774}
  - {x: 6.395215, y: 0.0, z: 1.972159, yaw: -0.004415}
  - {x: 6.861943, y: 0.0, z: 2.021166, yaw: 0.02921}
  - {x: 7.314493, y: 0.0, z: 2.015624, yaw: 0.037748}
  - {x: 7.772742, y: 0.0, z: 2.027197, yaw: 0.177872}
  - {x: 8.239308, y: 0.0, z: 1.964854, yaw: 0.080597}
  - {x: 8.719031, y: 0.0, z: 2.025754, yaw: -0.086162}
  - {x: 9.185778, y: 0.0, z: 1.961805, yaw: -0.015322}
  - {x: 9.630461, y: 0.0, z: 1.964716, yaw: 0.107293}
  - {x: 10.080366, y: 0.0, z: 1.991276, yaw: 0.148569}
  - {x: 10.538334, y: 0.0, z: 2.003955, yaw: 0.153354}
  - {x: 11.012893, y: 0.0, z: 1.982274, yaw: -0.033881}
  - {x: 11.488261, y: 0.0, z: 2.036618, yaw: -0.139632}
  - {x: 11.937539, y: 0.0, z: 1.978667, yaw: -0.006015}
  - {x: 12.388049, y: 0.0, z: 1.960327, yaw: -0.032421}
  - {x: 12.850702, y: 0.0, z: 2.036248, yaw: 0.076197}
  - {x: 13.315406, y: 0.0, z: 2.014096, yaw: -0.178403}
  - {x: 13.786605, y: 0.0, z: 2.029961, yaw: 0.119149}
  - {x: 14.242564, y: 0.0, z: 1.968283, yaw: 0.053716}
  - {x: 14.685258, y: 0.0, z: 1.976701, yaw: -0.135079}
  - {x: 15.127361, y: 0.0, z: 1.960019, yaw: -0.139494}
  - {x: 15.581905, y: 0.0, z: 1.96204, yaw: 0.149733}
  - {x: 16.027847, y: 0.0, z: 1.980181, yaw: -0.061044}
  - {x: 16.472761, y: 0.0, z: 2.027915, yaw: 0.197241}
  - {x: 16.932114, y: 0.0, z: 1.966871, yaw: -0.159125}
  - {x: 17.382705, y: 0.0, z: 2.026308, yaw: -0.135425}
  - {x: 17.860744, y: 0.0, z: 2.002261, yaw: -0.141359}
