# Pilot P3 of the robust stage: the default recipe's stage-8 task (task_refine.yaml) with
# the hook-bar contact's softness drawn per episode over the range where the two engines
# agree (0.25-4 times MuJoCo's nominal sink; docs/physics.md, "Contact softness").
format: brachia-task
version: 1
task:
  target_speed_ratio: 0.5
  joint_speed: peak
  overspeed_ratio: 1.0
  waypoints:
    threshold_start: 0.3
  randomization:
    contact_softness: [0.25, 4.0]
