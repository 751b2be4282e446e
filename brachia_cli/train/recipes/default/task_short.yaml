# The task of the default recipe's first two stages (runs 1 and 2 of the shipped default,
# lab/configs/task_short_mid.yaml). Every other field is the task default, but the motors
# are the runs' own: no torque-speed line and no command delay (docs/motors.md; the runs
# predate both).
format: brachia-task
version: 1
task:
  motors:                  # the seven runs' motors (they predate the motor model): the
    torque_speed: false    # constant peak-torque clip, no command delay. From scratch with
    command_delay: 0       # the line and the delay on, stage 1 never learned w4-w5 in 850
  randomization:           # iterations (lab/motors_scratch/README.md); stage 8 trains with
    command_delay: null    # them (task_refine.yaml)
  episode_s: 8.0           # paper: not given; the task default is 20 s. Short episodes
  #                          meet the reach from a moving body about 8 times as often
  mid_reach_prob: 0.5      # the task default is 0.25: half the resets start mid-reach
  lost_support_s: 0.0      # the task default is 0.5: runs 1 and 2 predate the swap
  waypoints:
    threshold_start: 0.3   # paper: 0.03. At 0.03 the w1 pass rate stayed under 2 % for
    #                        70 minutes (lab/training.md)
