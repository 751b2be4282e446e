reward: wgrl-d
reward_config: null
ablation: null
engine: pybullet
num_envs: 256
iterations: 30
stage1_iterations: null
seed: 0
run_name: speed-pybullet-256
runs_dir: /tmp/speedruns
symmetry: false
save_interval: 50
device: cpu
threads: 0
workers: 0
learn_threads: 0
envs_per_client: 0
random_episode_start: true
ppo:
  num_steps_per_env: 24
  learning_rate: 0.001
  num_learning_epochs: 5
  num_mini_batches: 4
  clip_param: 0.2
  gamma: 0.99
  lam: 0.95
  entropy_coef: 0.01
  value_loss_coef: 1.0
  desired_kl: 0.01
  max_grad_norm: 1.0
  schedule: adaptive
  actor_hidden:
  - 256
  - 128
  - 64
  critic_hidden:
  - 256
  - 128
  - 64
  init_std: 0.5
task:
  episode_s: 20.0
  action_scale: 0.5
  action_clip: 5.0
  num_bars: 12
  bar_spacing: 0.4
  max_start_bar: 2
  same_bar_start_prob: 0.5
  reach_hold_steps: 10
  fall_drop: 1.3
  no_contact_steps: 25
  fixed_start: null
  observation_noise: true
  domain_randomization: true
  seed: 0
  waypoints:
    reference: hand
    pass_check: swept
    w1:
    - -0.12
    - -0.13
    w2:
    - -0.12
    - -0.36
    w3:
    - 0.06
    - -0.36
    w4:
    - -0.11
    - -0.1
    w5:
    - -0.04
    - -0.12
    threshold_start: 0.03
    threshold_step: 0.01
    threshold_max: 0.6
    min_segment: 0.05
    curriculum_interval: 24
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
  noise:
    ang_vel: 0.2
    gravity: 0.05
    q: 0.01
    qd: 1.5
rewards:
  format: brachia-rewards
  version: 1
  stage_iterations:
  - 4000
  - 9000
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
      - 10.0
      - 0.0
      plugin: wgrl_success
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
    mechanical_energy:
      weight:
      - 0.0
      - 0.8
      plugin: mechanical_energy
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
      - -0.01
      - -0.05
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
      - -70.0
      - -70.0
      plugin: termination
resolved:
  stage1_iterations: 4000
  total_iterations: 30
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
    workers: 2
    torch_collect: 1
    torch_learn: 1
  pybullet_envs_per_client: 1
