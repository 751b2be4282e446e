# The task of the default recipe's stage 8 (refine, the paper's stage 2): stage 7's
# (task_stop.yaml) with the motors as the robot has them, the task defaults: each motor's
# torque-speed line, the 1-step command delay, drawn 0-2 steps and the supply voltage
# +-10 % per episode (docs/motors.md). The stage-2 candidates were measured so: each
# fine-tuned the shipped default (trained without them) with these motors
# (lab/stage2/README.md), and F, this stage's rewards, kept the start (22.57 bars per
# 60 s flat400 trial).
format: brachia-task
version: 1
task:
  target_speed_ratio: 0.5  # paper: no bound
  joint_speed: peak        # paper: |q-dot| at the 50 Hz policy step
  overspeed_ratio: 1.0     # paper: no speed stop
  waypoints:
    threshold_start: 0.3   # paper: 0.03
