# Issue 14 experiment (fifth session): wgrl_seat.yaml without the bars-reached stream
# (Table III row 5, N_bar per second, weight 2 in stage 1). The stream pays a hang that
# holds the bars it has reached, at 2 per second per bar, and a fall then costs the
# termination penalty plus the stream's worth (with gamma 0.99 at 50 Hz, 4 per bar held):
# at 4 bars, 36 against the 9 another reach could add. Neither the actor nor the critic
# sees N_bar. The default stops on flat400 in a still two-hook hang after 2-8 bars
# (lab/stalls_flat400.md). Here only the reach event (5) pays for a bar.
format: brachia-rewards
version: 1
stage_iterations: [4000, 9000]
only_positive_rewards: false
terms:
  wgrl_position:           {weight: [0.64, 0.8], plugin: "{reward}"}
  wgrl_progress:           {weight: [4.0, 5.0]}
  wgrl_success:            {weight: [1.0, 0.0], per_second: false}
  support_grasp:           {weight: [0.5, 0.5]}
  bars_reached:            {weight: [0.0, 0.0]}
  reach:                   {weight: [5.0, 5.0], per_second: false}
  mechanical_energy:       {weight: [0.0, 0.8], params: {scale: 10.0}}
  hook_orientation:        {weight: [-0.2, -0.2]}
  hook_lin_vel:            {weight: [-0.1, -1.0], params: {hands: support}}
  base_position:           {weight: [-0.05, -0.1]}
  base_orientation:        {weight: [-0.05, -0.1]}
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
