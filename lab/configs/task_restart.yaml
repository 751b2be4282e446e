# Issue 14 experiment: restarts from the run's own reaches. On flat400 the shipped policy
# stops reaching after a few bars, from states its training never started in: the hands
# drawn together or crossed on the bars, one hook on (lab/stalls_flat400.md).
# Training started every episode from the symmetric hang or a reach from it. Here half of
# the resets restart the env from the state of its last reach in an earlier episode (the
# whole physical state and the phase that reach began; each used once), so the drift of
# a long traversal is trained on, and a chain of restarts is a traversal longer than 20 s.
# Used with: brachia train --task-config lab/configs/task_restart.yaml
format: brachia-task
version: 1
task:
  restart_prob: 0.5
