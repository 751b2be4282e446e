"""The engines' registry: an engine is found by its plugin name (``brachia.engines`` entry
points, the built-in ones included) and, when asked, split over worker processes."""

from __future__ import annotations

from brachia_cli import plugins
from brachia_cli.engines.base import Engine, EngineConfig
from brachia_cli.engines.workers import WorkerEngine
from brachia_cli.robot.model import RobotModel


def make_engine(name: str, robot: RobotModel, courses, num_envs: int = 1,
                config: EngineConfig | None = None) -> Engine:
    """Build an engine by its plugin name (``brachia.engines`` entry points); with
    ``config.workers > 1`` its envs are split over that many worker processes. A mix of
    engines (``mujoco=3+pybullet=1``, :mod:`brachia_cli.engines.mixed`) puts each
    engine's share of the envs in a worker process of its own."""
    from brachia_cli.engines.mixed import is_mix

    if is_mix(name):  # several engines, one worker process each
        return WorkerEngine(None, robot, courses, num_envs=num_envs, config=config, mix=name)
    cls = plugins.load("engines", name)
    if config is not None and config.workers > 1:
        return WorkerEngine(cls, robot, courses, num_envs=num_envs, config=config)
    return cls(robot, courses, num_envs=num_envs, config=config)
