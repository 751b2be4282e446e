# Issue 9 experiment: more starts near the reach. The runs with wgrl_release.yaml and
# wgrl_seat.yaml learned to survive whole 20 s episodes, so they reset about 6 envs per
# iteration (of 256) and met a mid-reach start (hand free at w2-w4, torso moving) about
# 1.5 times per iteration; the reaches they made came mostly from such starts. Here
# episodes last 8 s (a time-out is a truncation: PPO bootstraps it, no penalty) and half
# of the resets start mid-reach, so the policy meets the reach from a moving body about
# 8 times as often. 8 s leaves room for several reaches (1-1.5 s each when brachiating).
# Used with: brachia train --task-config lab/configs/task_short_mid.yaml
format: brachia-task
version: 1
task:
  episode_s: 8.0
  mid_reach_prob: 0.5
  lost_support_s: 0.0  # the runs with this file predate the swap (its default is 0.5 now)
  release_passes_w1: false  # and the rule for a hook let go before w1 (its default too)
