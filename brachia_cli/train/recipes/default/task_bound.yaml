# The task of the default recipe's stages 5 and 6 (runs 5 and 6 of the shipped default,
# lab/configs/task_wgrl16_bound05.yaml): stage 3's, with each joint target's step bounded
# at half its motor's speed limit per second, in training and in deploy alike. The motors
# are the runs' own: no torque-speed line, no command delay (docs/motors.md).
format: brachia-task
version: 1
task:
  motors:                  # the seven runs' motors (they predate the motor model): the
    torque_speed: false    # constant peak-torque clip, no command delay. From scratch with
    command_delay: 0       # the line and the delay on, stage 1 never learned w4-w5 in 850
  randomization:           # iterations (lab/motors_scratch/README.md); stage 8 trains with
    command_delay: null    # them (task_refine.yaml)
  target_speed_ratio: 0.5  # paper: no bound
  waypoints:
    threshold_start: 0.3   # paper: 0.03
