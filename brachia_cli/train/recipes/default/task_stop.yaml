# The task of the default recipe's stage 7 (run 7 of the shipped default,
# lab/configs/task_wgrl17_bound05_peak_stop.yaml): stage 5's, with the speed rules reading
# each joint's 200 Hz peak and a joint past its motor's limit ending the episode as a
# failure, as deploy's velocity rule stops the robot. The motors are the run's own: no
# torque-speed line, no command delay (docs/motors.md). Stage 8 trains task_refine.yaml.
format: brachia-task
version: 1
task:
  motors:                  # the seven runs' motors (they predate the motor model): the
    torque_speed: false    # constant peak-torque clip, no command delay. From scratch with
    command_delay: 0       # the line and the delay on, stage 1 never learned w4-w5 in 850
  randomization:           # iterations (lab/motors_scratch/README.md); stage 8 trains with
    command_delay: null    # them (task_refine.yaml)
  target_speed_ratio: 0.5  # paper: no bound
  joint_speed: peak        # paper: |q-dot| at the 50 Hz policy step
  overspeed_ratio: 1.0     # paper: no speed stop
  waypoints:
    threshold_start: 0.3   # paper: 0.03
