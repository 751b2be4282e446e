# Pilot P1 of the robust stage: the default recipe's stage-8 task (task_refine.yaml: stage
# 7's with the motor model on) with the course curriculum on, 6 levels from the straight
# perturbed course (level 0) to 12 deg of turn and 8 deg of climb per bar, spacing +-5 cm
# and the paper's perturbation bounds and past them (level 5). Every env starts at level 0.
format: brachia-task
version: 1
task:
  target_speed_ratio: 0.5
  joint_speed: peak
  overspeed_ratio: 1.0
  waypoints:
    threshold_start: 0.3
  course_curriculum:
    levels: 6
