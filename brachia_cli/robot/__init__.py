"""The robot: one model read from the URDF plus its sidecar ``robot.yaml``."""

from brachia_cli.robot.model import RobotModel, load_robot

__all__ = ["RobotModel", "load_robot"]
