import pytest

from brachia_cli.robot.model import load_robot

ENGINES = ["pybullet", "mujoco"]


@pytest.fixture(scope="session")
def robot():
    return load_robot()
