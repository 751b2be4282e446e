# Issue 14 experiment (fifth session): a 10 s deadline for the reach, on the fine-tune of
# the default. The default stops on flat400 in one still pose: both hooks on adjacent
# bars, the right hand (behind) the one to reach, the torso turned about 45 degrees, and
# it holds it to the end of the trial (lab/stalls_flat400.md). Training pays
# such a hang r_pos until the episode's time-out, which is a truncation. Here a reaching
# phase that has not hooked its bar 10 s after it began (a reset or the last reach) ends
# the episode as a failure, with the termination penalty. 10 s: the default's reaches on
# flat400 take 1-9 s, so the deadline bites on the still hang, not on a slow reach.
# (Issue 9's 4 s deadline, from scratch, kept the reach from being learned:
# lab/training.md.)
# Used with: brachia train --task-config lab/configs/task_deadline10.yaml
format: brachia-task
version: 1
task:
  phase_timeout_s: 10.0
