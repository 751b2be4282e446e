# Issue 14 experiment (fifth session): task_deadline10.yaml with 40 s episodes. The
# default's still hang comes after about four bars, 13-19 s into a flat400 trial, so few
# 20 s training episodes get there. 40 s episodes get further along their course (12
# bars) and meet the hang, and the 10 s deadline makes it end in the failure penalty.
# Used with: brachia train --task-config lab/configs/task_deadline10_40s.yaml
format: brachia-task
version: 1
task:
  phase_timeout_s: 10.0
  episode_s: 40.0
