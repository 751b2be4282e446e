"""The brachiation task: observations, phases, waypoints, rewards, terminations.

It knows tensors and nothing about engines; any :class:`~brachia_cli.engines.Engine`
runs it.
"""
