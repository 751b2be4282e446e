# Issue 14 experiment (fourth session): wgrl_seat.yaml with base_orientation at 1 per
# second (Table III's 0.05 in stage 1), without the spacing term of
# wgrl_seat_spacing_yaw.yaml. The default shipped in the fourth session ends its flat400
# traversals with both hooks on bars, the hands crossed and the torso turned 92-166
# degrees about the vertical (lab/stalls_flat400.md). base_orientation is
# theta_base^2 with theta_base the hypot of the torso's roll and yaw from the support
# bar's frame: at 100 degrees Table III's weight costs 0.15 per second, this one 3.
format: brachia-rewards
version: 1
stage_iterations: [4000, 9000]
only_positive_rewards: false
terms:
  wgrl_position:           {weight: [0.64, 0.8], plugin: "{reward}"}
  wgrl_progress:           {weight: [4.0, 5.0]}
  wgrl_success:            {weight: [1.0, 0.0], per_second: false}
  support_grasp:           {weight: [0.5, 0.5]}
  bars_reached:            {weight: [2.0, 0.3]}
  reach:                   {weight: [5.0, 5.0], per_second: false}
  mechanical_energy:       {weight: [0.0, 0.8], params: {scale: 10.0}}
  hook_orientation:        {weight: [-0.2, -0.2]}
  hook_lin_vel:            {weight: [-0.1, -1.0], params: {hands: support}}
  base_position:           {weight: [-0.05, -0.1]}
  base_orientation:        {weight: [-1.0, -1.0]}
  base_lin_vel:            {weight: [-0.03, -0.05]}
  base_ang_vel:            {weight: [-0.001, -0.01]}
  joint_torques:           {weight: [-0.000001, -0.0001]}
  joint_acc:               {weight: [-0.0000003, -0.0000003]}
  joint_pos_limit:         {weight: [-100.0, -100.0]}
  joint_vel_limit:         {weight: [-0.01, -0.05]}
  joint_torque_limit:      {weight: [-0.01, -0.05]}
  action_rate:             {weight: [-0.01, -0.03]}
  forearm_collision:       {weight: [-20.0, -20.0]}
  reaching_hand_collision: {weight: [-0.5, -0.5]}
  termination:             {weight: [-20.0, -20.0], per_second: false}
