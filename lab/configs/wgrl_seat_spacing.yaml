# Issue 14 experiment: wgrl_seat.yaml plus a penalty on the hooks drawing together
# along the support bar (hand_spacing: 0 at 25 cm apart or more, 1 side by side, capped
# at 2 crossed), 1 per second. On flat400 the shipped policy's hands end 15 cm apart or
# less in 8 of 10 trials and crossed in 5, and those trials stop reaching
# (lab/stalls_flat400.md). The hanging pose has them 36-38 cm apart.
# Issue 9 experiment: wgrl_release.yaml plus a reward for the reach itself, 5 per reach
# (per_second: false). The run with wgrl_release.yaml released from hanging starts and
# passed all five waypoints in 100 % of its phases by iteration 1400, but reached no bar:
# its tip passed w5's 8 cm ball from behind the target bar and stayed there
# (lab/training.md). With the task's w5 threshold now capped at 0.3, and this
# term, going over the bar and seating is what pays.
# WGRL reward configuration: every term of the paper's Table III, both weight stages.
# weight: [1st stage, 2nd stage]. The manager multiplies each term by weight and by the
# policy period dt (0.02 s), as Legged Gym does, and skips zero weights. Penalties return
# positive magnitudes; their sign is in the weight. `plugin` names the entry point in the
# `brachia.rewards` group (default: the term's own name); "{reward}" is replaced by the
# r_pos variant chosen with `brachia train --reward` (wgrl-a ... wgrl-d).
# termination: -70 per failure (per_second: false), not -70 x dt = -1.4. With the
# penalties of Table III a step sums to -2 ... -10 per second, so a -1.4 fall beat
# carrying on. only_positive_rewards (Legged Gym's clip of each step's sum of all terms
# but termination at 0) also removes that incentive, but measured on a policy trained
# with it, 100 % of its steps summed negative: the clip zeroed r_pos and r_prog on every
# step, and the run stalled at w3. So it is off (docs/wgrl.md, "Rewards").
# mechanical_energy: scale 10 J (the paper's formula in J has scale 1): positive within
# 7 J of e_ref, the range of a vigorous swing on this robot, so that in stage 2 the bar
# reward dominates as the paper says (measured in docs/wgrl.md).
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
  joint_vel_limit:         {weight: [-0.01, -0.05]}
  joint_torque_limit:      {weight: [-0.01, -0.05]}
  action_rate:             {weight: [-0.01, -0.03]}
  forearm_collision:       {weight: [-20.0, -20.0]}
  reaching_hand_collision: {weight: [-0.5, -0.5]}
  hand_spacing:            {weight: [-1.0, -1.0], params: {min_m: 0.25}}
  termination:             {weight: [-20.0, -20.0], per_second: false}
