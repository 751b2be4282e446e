# The reward config this policy trained with: every term of the paper's Table III, both
# weight stages, with the joint speed penalty (Table III's joint_vel_limit) at -5 instead
# of -0.01 in both stages, against joints that passed their motors' speed limits. Each
# joint's excess over 0.9 of its limit counts, up to 1 rad/s, times dt.
# weight: [1st stage, 2nd stage]. The manager multiplies each term by weight and by the
# policy period dt (0.02 s) and skips zero weights. Penalties return positive magnitudes;
# their sign is in the weight. `plugin` names the entry point in the `brachia.rewards`
# group (default: the term's own name); "{reward}" is replaced by the r_pos variant chosen
# with `brachia train --reward` (wgrl-a ... wgrl-d).
# reach: 5 per reach of the target bar (per_second: false), so that going over the bar and
# seating is what pays. termination: -20 per failure (per_second: false).
# mechanical_energy: scale 10 J (the paper's formula in J has scale 1): positive within
# 7 J of e_ref, the range of a vigorous swing on this robot.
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
  base_orientation:        {weight: [-0.05, -0.1]}
  base_lin_vel:            {weight: [-0.03, -0.05]}
  base_ang_vel:            {weight: [-0.001, -0.01]}
  joint_torques:           {weight: [-0.000001, -0.0001]}
  joint_acc:               {weight: [-0.0000003, -0.0000003]}
  joint_pos_limit:         {weight: [-100.0, -100.0]}
  joint_vel_limit:         {weight: [-5.0, -5.0]}
  joint_torque_limit:      {weight: [-0.01, -0.05]}
  action_rate:             {weight: [-0.01, -0.03]}
  forearm_collision:       {weight: [-20.0, -20.0]}
  reaching_hand_collision: {weight: [-0.5, -0.5]}
  termination:             {weight: [-20.0, -20.0], per_second: false}
