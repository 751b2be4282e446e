# The task of the default recipe's stages 3 and 4 (runs 3 and 4 of the shipped default,
# lab/configs/task_wgrl11_optim.yaml): the task defaults, 20 s episodes with the hands'
# swap after a lost support (lost_support_s 0.5), and the runs' own motors: no torque-speed
# line, no command delay (docs/motors.md; the runs predate both).
format: brachia-task
version: 1
task:
  motors:                  # the seven runs' motors (they predate the motor model): the
    torque_speed: false    # constant peak-torque clip, no command delay. From scratch with
    command_delay: 0       # the line and the delay on, stage 1 never learned w4-w5 in 850
  randomization:           # iterations (lab/motors_scratch/README.md); stage 8 trains with
    command_delay: null    # them (task_refine.yaml)
  waypoints:
    threshold_start: 0.3   # paper: 0.03 (the curriculum is carried from stage 2 anyway)
