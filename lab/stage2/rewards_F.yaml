# Stage 2 screening F: the default recipe's stage-7 reward file (recipes/default/rewards_seat_vel5.yaml)
# with its second column trained, as wgrl17-stage2-s3 did (lab/long17/README.md: 1.79 bars),
# and the energy term's scale at 30 J instead of 10 J, the one change.
format: brachia-rewards
version: 1
stage_iterations: [4000, 9000]   # not read: the recipe gives each stage's length
only_positive_rewards: false
terms:
  wgrl_position:           {weight: [0.64, 0.8], plugin: "{reward}"}
  wgrl_progress:           {weight: [4.0, 5.0]}
  wgrl_success:            {weight: [1.0, 0.0], per_second: false}  # paper: 10 x dt = 0.2 per waypoint passed
  support_grasp:           {weight: [0.5, 0.5]}
  bars_reached:            {weight: [2.0, 0.3]}
  reach:                   {weight: [5.0, 5.0], per_second: false}  # paper: no such term; 5 per reach of the target bar
  mechanical_energy:       {weight: [0.0, 0.8], params: {scale: 30.0}}  # rewards_seat_vel5.yaml: scale 10
  hook_orientation:        {weight: [-0.2, -0.2]}
  hook_lin_vel:            {weight: [-0.1, -1.0], params: {hands: support}}  # paper: both hooks
  base_position:           {weight: [-0.05, -0.1]}
  base_orientation:        {weight: [-0.05, -0.1]}
  base_lin_vel:            {weight: [-0.03, -0.05]}
  base_ang_vel:            {weight: [-0.001, -0.01]}
  joint_torques:           {weight: [-0.000001, -0.0001]}
  joint_acc:               {weight: [-0.0000003, -0.0000003]}
  joint_pos_limit:         {weight: [-100.0, -100.0]}
  joint_vel_limit:         {weight: [-5.0, -5.0]}  # paper: -0.01, -0.05
  joint_torque_limit:      {weight: [-0.01, -0.05]}
  action_rate:             {weight: [-0.01, -0.03]}
  forearm_collision:       {weight: [-20.0, -20.0]}
  reaching_hand_collision: {weight: [-0.5, -0.5]}
  termination:             {weight: [-20.0, -20.0], per_second: false}  # paper: -70 (wgrl.yaml: per failure)
