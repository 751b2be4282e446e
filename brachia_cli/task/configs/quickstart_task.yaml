# The quick start's task (`brachia train --quick`): the first stage of the shipped default's
# recipe (docs/wgrl.md), at small scale. Episodes of 8 s, and half the resets start
# mid-reach (the hand free at w2, w3 or w4), so a short run meets every leg of the reach
# many times. The waypoint thresholds start at 0.3, as the recipe's did: at the paper's
# 0.03 the ball around w1 is 2.4-3.9 mm in radius, and in a 70-minute run at 0.03 the w1
# pass rate stayed under 2 % (lab/training.md).
format: brachia-task
version: 1
task:
  episode_s: 8.0
  mid_reach_prob: 0.5
  waypoints:
    threshold_start: 0.3
