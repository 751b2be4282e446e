"""Evaluation: trials of a policy on a course, the two engines side by side, the scripted
physics checks and the waypoint follower."""
