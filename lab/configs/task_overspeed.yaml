# Issue 14 experiment: deploy's velocity rule as a training failure. wgrl9-finetune-s0
# and its 20 s-episode continuation (at iteration 966) whip a wrist past the AK70-10's
# 24 rad/s in HIL (25.7 and 32.9 rad/s), and deploy stops them there; the sim does not
# limit joint speed, and the joint_vel_limit penalty (0.01 per joint per second) does
# not stop it.
# Here a joint past its motor's speed limit ends the episode with the termination
# penalty (-20 in wgrl_seat.yaml), in training only, counted from 0.2 s after a reset
# (a reset pose kicks a joint past its limit in its first steps). 20 s episodes, the
# default starts.
# Used with: brachia train --task-config lab/configs/task_overspeed.yaml
format: brachia-task
version: 1
task:
  overspeed_ratio: 1.0
