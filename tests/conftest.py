import pytest

from brachia_cli.course.resolve import resolve_course
from brachia_cli.deploy.hil import HilRobot
from brachia_cli.deploy.inject import FaultInjector
from brachia_cli.robot.model import load_robot

ENGINES = ["pybullet", "mujoco"]


@pytest.fixture(scope="session")
def robot():
    return load_robot()


@pytest.fixture
def hil(robot):
    """The HIL simulator on hw4 (lock-step simulated time), stopped after the test."""
    sim = HilRobot(robot, resolve_course("hw4")).start()
    yield sim
    sim.stop()


@pytest.fixture
def injector(robot, hil):
    """A fault injector: its own node on the HIL's virtual bus, outside the deploy loop."""
    inj = FaultInjector(robot, hil.clock).start()
    yield inj
    inj.stop()


def start_scripted_reach(env, robot):
    """Put env 0 mid-reach: the left hook on bar 0 (support), the right hook 20 cm above
    and 6 cm behind its seat on bar 1 (the target), the torso on the test stand.

    Returns (joint targets, the path of the right hook: over the bar, then onto it).
    """
    import numpy as np
    import torch

    from brachia_cli.evaluation.physics_checks import bent_hang
    from brachia_cli.robot.kinematics import arm_ik

    eng = env.engine
    pose, seats = bent_hang(eng, 0, 1, reach=0.55)
    start = seats[1] + np.array([-0.06, 0.0, 0.20])
    q = pose.q.copy()
    q[5:10] = arm_ik(robot, 1, pose.base_pos, pose.base_quat, start)[5:10]
    eng.reset([0], pose.base_pos[None], pose.base_quat[None], q[None])
    env._ingest(eng.state)
    env.phase[:], env.support_bar[:], env.reach_bar[:], env.target_bar[:] = 1, 0, 0, 1
    env._start_phase(torch.tensor([0]))
    eng.set_fixture([0], True)
    return q, [start, seats[1] + [0.0, 0.0, 0.20], seats[1] + [0.0, 0.0, -0.01]]


def load_script(name: str):
    """scripts/NAME.py imported as a module (the scripts are not a package)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
