# brachia monkey-bar course. Units: m and rad. World frame: x forward at the start,
# y to the left, z up. Each bar: centre (x, y, z) and yaw (axis angle from the world
# y axis, in [-pi, pi]); length, diameter and end_caps default to `defaults`.
# Regenerate with: brachia design-course varied -p num_bars=40 -p spacing=0.4 -p height=2.0 -p turn=0.0 -p climb=0.0 -p spacing_noise=0.03 -p height_noise=0.06 -p yaw_noise=0.3 -p bar_diameter=0.03 -p diameter_noise=0.005 -p bar_length=1.2 -p seed=11 -p name=heldout-rough -p "description=held out: 40 bars with 1.5x the SPEC noise (interval 0.03 m, height 0.06 m, yaw 0.3 rad), 25-35 mm bars, seed 11" -o FILE
format: brachia-course
version: 1
name: heldout-rough
description: 'held out: 40 bars with 1.5x the SPEC noise (interval 0.03 m, height 0.06 m, yaw 0.3 rad), 25-35 mm bars, seed 11'
generator:
  name: varied
  params:
    num_bars: 40
    spacing: 0.4
    height: 2.0
    turn: 0.0
    climb: 0.0
    spacing_noise: 0.03
    height_noise: 0.06
    yaw_noise: 0.3
    bar_diameter: 0.03
    diameter_noise: 0.005
    bar_length: 1.2
    seed: 11
    name: heldout-rough
    description: 'held out: 40 bars with 1.5x the SPEC noise (interval 0.03 m, height 0.06 m, yaw 0.3 rad), 25-35 mm bars, seed 11'
defaults:
  length: 1.2
  diameter: 0.029523795535098186
  end_caps: {diameter: 0.09, thickness: 0.02}
bars:
  - {x: 0.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 0.403586, y: 0.0, z: 2.050905, yaw: -0.02061, diameter: 0.03007841273062271}
  - {x: 0.808829, y: 0.0, z: 1.962159, yaw: 0.007145, diameter: 0.03129882720216802}
  - {x: 1.226408, y: 0.0, z: 1.951295, yaw: -0.117959, diameter: 0.025906705374918394}
  - {x: 1.644987, y: 0.0, z: 2.023213, yaw: -0.274872, diameter: 0.03482193420798778}
  - {x: 2.072872, y: 0.0, z: 2.018471, yaw: 0.069338, diameter: 0.026574940951401622}
  - {x: 2.443772, y: 0.0, z: 2.003406, yaw: -0.264269, diameter: 0.02690208262797929}
  - {x: 2.828289, y: 0.0, z: 1.94361, yaw: -0.021639, diameter: 0.029405311166566566}
  - {x: 3.248834, y: 0.0, z: 2.002295, yaw: 0.084175, diameter: 0.029997731522067916}
  - {x: 3.658581, y: 0.0, z: 1.99488, yaw: -0.133102, diameter: 0.03497656200463084}
  - {x: 4.088323, y: 0.0, z: 2.040826, yaw: 0.124686, diameter: 0.028152772170155497}
  - {x: 4.472103, y: 0.0, z: 1.974685, yaw: -0.257866, diameter: 0.03266287886410407}
  - {x: 4.866127, y: 0.0, z: 2.04159, yaw: -0.068092, diameter: 0.034580423833198135}
  - {x: 5.286965, y: 0.0, z: 1.940065, yaw: -0.17417, diameter: 0.03410271928104181}
  - {x: 5.685165, y: 0.0, z: 2.057643, yaw: -0.061545, diameter: 0.025730383438336977}
  - {x: 6.092932, y: 0.0, z: 2.033421, yaw: -0.138135, diameter: 0.0258714419835217}
  - {x: 6.482887, y: 0.0, z: 2.055689, yaw: 0.154824, diameter: 0.026179916794195505}
  - {x: 6.86767, y: 0.0, z: 1.952126, yaw: -0.264064, diameter: 0.03297021511843974}
  - {x: 7.248331, y: 0.0, z: 2.007115, yaw: -0.031545, diameter: 0.02690684415290366}
  - {x: 7.662245, y: 0.0, z: 1.955716, yaw: 0.086229, diameter: 0.026165079876397053}
  - {x: 8.05749, y: 0.0, z: 1.965544, yaw: -0.138123, diameter: 0.03470929056218691}
  - {x: 8.475695, y: 0.0, z: 1.976497, yaw: 0.230919, diameter: 0.027107102214344394}
  - {x: 8.869351, y: 0.0, z: 2.042525, yaw: 0.085101, diameter: 0.02600332752183883}
  - {x: 9.298709, y: 0.0, z: 1.965589, yaw: -0.145033, diameter: 0.03272689689772823}
  - {x: 9.688447, y: 0.0, z: 1.975559, yaw: -0.255961, diameter: 0.025901171729619303}
  - {x: 10.093411, y: 0.0, z: 1.969162, yaw: 0.06077, diameter: 0.02871704046593228}
  - {x: 10.490603, y: 0.0, z: 2.055096, yaw: -0.009765, diameter: 0.030745712454299474}
  - {x: 10.912595, y: 0.0, z: 1.961939, yaw: -0.207519, diameter: 0.03408423730942483}
  - {x: 11.331663, y: 0.0, z: 1.96994, yaw: -0.18612, diameter: 0.03239424389816651}
  - {x: 11.758087, y: 0.0, z: 1.963591, yaw: 0.270082, diameter: 0.033821897542664126}
  - {x: 12.164299, y: 0.0, z: 1.990575, yaw: -0.237696, diameter: 0.025386964716937827}
  - {x: 12.59206, y: 0.0, z: 1.968609, yaw: 0.122748, diameter: 0.027569813983203118}
  - {x: 13.011483, y: 0.0, z: 2.011576, yaw: -0.123939, diameter: 0.02675433396765859}
  - {x: 13.424704, y: 0.0, z: 1.948253, yaw: -0.162962, diameter: 0.03059366342824009}
  - {x: 13.845848, y: 0.0, z: 2.013716, yaw: -0.131868, diameter: 0.03417360178492575}
  - {x: 14.228087, y: 0.0, z: 1.941989, yaw: -0.138484, diameter: 0.029457055199821593}
  - {x: 14.601714, y: 0.0, z: 1.96115, yaw: -0.078729, diameter: 0.030721694229026517}
  - {x: 14.979609, y: 0.0, z: 1.983457, yaw: 0.234564, diameter: 0.03480493421338237}
  - {x: 15.389025, y: 0.0, z: 2.022947, yaw: 0.050664, diameter: 0.026403471871456176}
  - {x: 15.76113, y: 0.0, z: 1.942147, yaw: 0.246127, diameter: 0.032009700187430136}
