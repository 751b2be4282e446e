# the task this policy was trained on: brachia train --task-config this file
format: brachia-task
version: 1
task:
  episode_s: 20.0
  action_scale: 0.5
  action_clip: 5.0
  num_bars: 12
  bar_spacing: 0.4
  max_start_bar: 2
  same_bar_start_prob: 0.5
  mid_reach_prob: 0.25
  mid_reach_speed:
  - -0.3
  - 0.6
  reach_hold_steps: 10
  phase_timeout_s: 0.0
  overspeed_ratio: 1.0
  tilt_limit_deg: 0.0
  joint_speed: peak
  target_speed_ratio: 0.5
  lost_support_s: 0.5
  release_passes_w1: false
  restart_prob: 0.0
  fall_drop: 1.3
  no_contact_steps: 25
  terminations: []
  fixed_start: null
  observation_noise: true
  domain_randomization: true
  critic_waypoints: true
  seed: 0
  waypoints:
    reference: tip
    pass_check: swept
    w1:
    - 0.012
    - 0.022
    w2:
    - -0.1
    - -0.25
    w2_anchor: reach
    w3:
    - 0.12
    - -0.3
    w4:
    - -0.08
    - 0.07
    w5:
    - 0.035
    - -0.005
    threshold_start: 0.3
    threshold_step: 0.01
    threshold_max:
    - 0.6
    - 0.6
    - 0.6
    - 0.6
    - 0.3
    min_segment: 0.05
    keep_last_leg: true
    curriculum_interval: 24
    curriculum_min_phases: 8
    curriculum_votes: leg
  randomization:
    friction:
    - 0.5
    - 1.2
    mass_scale:
    - 0.9
    - 1.1
    com_offset: 0.02
    course_interval: 0.02
    course_height: 0.04
    course_yaw: 0.2
    joint_noise: 0.01
    supply_voltage:
    - 0.9
    - 1.1
    command_delay:
    - 0
    - 2
  noise:
    ang_vel: 0.2
    gravity: 0.05
    q: 0.01
    qd: 1.5
  motors:
    torque_speed: true
    command_delay: 1
