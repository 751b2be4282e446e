# The default recipe's first task with the motors' torque-speed line on (and its supply
# voltage drawn +-10 %), but no command delay.
format: brachia-task
version: 1
task:
  episode_s: 8.0
  mid_reach_prob: 0.5
  lost_support_s: 0.0
  waypoints:
    threshold_start: 0.3
  motors:
    torque_speed: true
    command_delay: 0
  randomization:
    command_delay: null
