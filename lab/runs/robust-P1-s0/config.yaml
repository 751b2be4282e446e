reward: wgrl-d
reward_config: brachia_cli/train/recipes/default/rewards_refine.yaml
ablation: null
engine: mujoco
num_envs: 256
iterations: 2500
stage1_iterations: 0
seed: 0
run_name: robust-P1-s0
runs_dir: runs
symmetry: false
save_interval: 100
device: cpu
distributed: false
threads: 1
workers: 0
learn_threads: 0
envs_per_client: 0
random_episode_start: true
init_from: policies/default/checkpoints/latest.pt
init_optimizer: true
reset_std: false
eval_every: 0
eval_course: flat400
eval_episodes: 10
eval_seconds: 30.0
eval_engines: null
ppo:
  num_steps_per_env: 24
  learning_rate: 0.0002
  num_learning_epochs: 5
  num_mini_batches: 4
  clip_param: 0.2
  gamma: 0.99
  lam: 0.95
  entropy_coef: 0.0
  value_loss_coef: 1.0
  desired_kl: 0.01
  max_grad_norm: 1.0
  schedule: fixed
  actor_hidden:
  - 256
  - 128
  - 64
  critic_hidden:
  - 256
  - 128
  - 64
  init_std: 0.1
  bound_coef: 0.0
  bound_margin: 0.0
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
    contact_softness: null
    kp_scale:
    - 1.0
    - 1.0
    kd_scale:
    - 1.0
    - 1.0
  noise:
    ang_vel: 0.2
    gravity: 0.05
    q: 0.01
    qd: 1.5
  motors:
    torque_speed: true
    command_delay: 1
  course_curriculum:
    levels: 6
    generator: varied
    start_level: 0
    turn_per_bar: 0.20943951023931956
    climb_per_bar: 0.13962634015954636
    spacing: 0.05
    interval_noise:
    - 0.02
    - 0.03
    height_noise:
    - 0.04
    - 0.06
    yaw_noise:
    - 0.2
    - 0.3
    diameter:
    - 0.025
    - 0.04
    promote: 0.6
    demote: 0.3
branch_from: null
recipe: null
rewards:
  format: brachia-rewards
  version: 1
  stage_iterations:
  - 4000
  - 9000
  only_positive_rewards: false
  terms:
    wgrl_position:
      weight:
      - 0.64
      - 0.8
      plugin: wgrl-d
    wgrl_progress:
      weight:
      - 4.0
      - 5.0
      plugin: wgrl_progress
    wgrl_success:
      weight:
      - 1.0
      - 0.0
      plugin: wgrl_success
      per_second: false
    support_grasp:
      weight:
      - 0.5
      - 0.5
      plugin: support_grasp
    bars_reached:
      weight:
      - 2.0
      - 0.3
      plugin: bars_reached
    reach:
      weight:
      - 5.0
      - 5.0
      plugin: reach
      per_second: false
    mechanical_energy:
      weight:
      - 0.0
      - 0.8
      plugin: mechanical_energy
      params:
        scale: 30.0
    hook_orientation:
      weight:
      - -0.2
      - -0.2
      plugin: hook_orientation
    hook_lin_vel:
      weight:
      - -0.1
      - -1.0
      plugin: hook_lin_vel
      params:
        hands: support
    base_position:
      weight:
      - -0.05
      - -0.1
      plugin: base_position
    base_orientation:
      weight:
      - -0.05
      - -0.1
      plugin: base_orientation
    base_lin_vel:
      weight:
      - -0.03
      - -0.05
      plugin: base_lin_vel
    base_ang_vel:
      weight:
      - -0.001
      - -0.01
      plugin: base_ang_vel
    joint_torques:
      weight:
      - -1.0e-06
      - -0.0001
      plugin: joint_torques
    joint_acc:
      weight:
      - -3.0e-07
      - -3.0e-07
      plugin: joint_acc
    joint_pos_limit:
      weight:
      - -100.0
      - -100.0
      plugin: joint_pos_limit
    joint_vel_limit:
      weight:
      - -5.0
      - -5.0
      plugin: joint_vel_limit
    joint_torque_limit:
      weight:
      - -0.01
      - -0.05
      plugin: joint_torque_limit
    action_rate:
      weight:
      - -0.01
      - -0.03
      plugin: action_rate
    forearm_collision:
      weight:
      - -20.0
      - -20.0
      plugin: forearm_collision
    reaching_hand_collision:
      weight:
      - -0.5
      - -0.5
      plugin: reaching_hand_collision
    termination:
      weight:
      - -20.0
      - -20.0
      plugin: termination
      per_second: false
resolved:
  stage1_iterations: 0
  total_iterations: 2500
  policy_dt: 0.02
  decimation: 4
  kp:
  - 100.0
  - 100.0
  - 70.0
  - 100.0
  - 30.0
  - 100.0
  - 100.0
  - 70.0
  - 100.0
  - 30.0
  kd:
  - 3.0
  - 3.0
  - 2.0
  - 3.0
  - 0.5
  - 3.0
  - 3.0
  - 2.0
  - 3.0
  - 0.5
  torque_limit:
  - 25.0
  - 48.0
  - 25.0
  - 48.0
  - 25.0
  - 25.0
  - 48.0
  - 25.0
  - 48.0
  - 25.0
  joint_names:
  - l_shoulder_roll
  - l_shoulder_pitch
  - l_shoulder_yaw
  - l_elbow_pitch
  - l_wrist_pitch
  - r_shoulder_roll
  - r_shoulder_pitch
  - r_shoulder_yaw
  - r_elbow_pitch
  - r_wrist_pitch
  threads:
    physics_threads: 1
    workers: 1
    torch_collect: 1
    torch_learn: 1
  pybullet_envs_per_client: 1
  world_size: 1
  versions:
    mujoco: 4.1.0
    mujoco-mjx: 4.1.0
    jax: 0.10.2
    pybullet: 3.2.7
    torch: 2.13.0+cpu
    rsl-rl-lib: 5.5.2
    numpy: 2.4.6
  cpu: AMD EPYC
stages:
- stage: 1
  name: stage1
  start_iteration: 0
  start_checkpoint: null
- stage: 2
  name: stage2
  start_iteration: 0
  start_checkpoint: null
