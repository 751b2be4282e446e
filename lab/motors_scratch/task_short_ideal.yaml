# The default recipe's first task (recipes/default/task_short.yaml) with ideal motors, as
# the shipped default's runs 1 and 2 trained: the constant peak-torque clip, no command
# delay, no randomised delay or supply voltage.
format: brachia-task
version: 1
task:
  episode_s: 8.0
  mid_reach_prob: 0.5
  lost_support_s: 0.0
  waypoints:
    threshold_start: 0.3
  motors:
    torque_speed: false
    command_delay: 0
  randomization:
    command_delay: null
