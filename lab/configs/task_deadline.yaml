# Issue 9 experiment: a deadline for the reach. A reaching phase that has not hooked its
# bar 4 s after it began ends the episode as a failure (the termination penalty), in
# training only. The runs before it let go and flew the hand to w5, then parked it 5-18 cm
# short of the target bar, collecting r_pos for the rest of the 20 s episode
# (lab/reach_state_wgrl9.md); from there the reach needs a swing, and a swing
# first moves the hand away from w5. With a deadline, parking (and hanging) ends in the
# penalty, and the only phases that go on are those that reach. 4 s: two periods of the
# robot's swing hanging from one hand (about 2 s), so a one-bar start has time to pump.
# Used with: brachia train --task-config lab/configs/task_deadline.yaml
format: brachia-task
version: 1
task:
  phase_timeout_s: 4.0
