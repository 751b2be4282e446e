"""Reading training runs back: learning curves over seeds and the waypoint curriculum.

A run directory (``runs/<run-name>/``) holds ``config.yaml`` (the full training config) and
``metrics.jsonl`` (one JSON object per PPO iteration). Everything here works from those two
files alone, so it runs on a laptop without the simulators or a GPU.
"""
