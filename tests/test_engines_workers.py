"""Envs split over worker processes behave exactly like one in-process engine."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from brachia_cli.course.resolve import resolve_course
from brachia_cli.engines import EngineConfig, make_engine
from brachia_cli.engines.pybullet_engine import PyBulletEngine
from brachia_cli.engines.workers import WorkerEngine
from brachia_cli.errors import BrachiaError

ROOT = Path(__file__).resolve().parents[1]


class RefusingEngine(PyBulletEngine):
    """Fails on purpose: imported by name in the workers (spawn)."""

    def set_friction(self, env_ids, friction):
        raise ValueError("friction refused")


def _states_equal(a, b, when):
    for name in a.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name),
                                      err_msg=f"{name} at {when}")


def _gone(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return True
    return "State:\tZ" in status  # a zombie has exited; only its parent may reap it


def test_one_and_two_workers_give_the_same_states_exactly(robot):
    course = resolve_course("hw4")
    one = make_engine("pybullet", robot, course, num_envs=5)
    two = make_engine("pybullet", robot, course, num_envs=5, config=EngineConfig(workers=2))
    try:
        assert isinstance(two, WorkerEngine) and not isinstance(one, WorkerEngine)
        assert two.name == "pybullet" and two.num_envs == 5 and len(two.courses) == 5
        masses = np.array([[link.mass for link in robot.links]] * 2)
        masses[1, 0] += 1.0
        rng = np.random.default_rng(7)
        for eng in (one, two):
            eng.set_link_masses([1, 3], masses)  # one env in each worker
            eng.set_friction([0, 4], [0.5, 0.3])
            eng.set_gains([2], robot.kp * 0.9, robot.kd * 1.1)
            eng.reset_hanging(np.arange(5), [0, 0, 1, 0, 2], [0, 1, 1, 0, 2])
        _states_equal(one.state, two.state, "reset")
        base = one.q_target.copy()
        for t in range(40):
            target = base + 0.4 * np.sin(0.15 * t + np.arange(5))[:, None] * (rng.random(10) > 0.5)
            if t == 10:
                for eng in (one, two):
                    eng.set_fixture([2], True)
            if t == 20:
                for eng in (one, two):
                    eng.set_fixture([2], False)
                    pose = eng.hanging_pose(4, 1, 1)
                    eng.reset([4], pose.base_pos[None], pose.base_quat[None], pose.q[None])
            _states_equal(one.step(target), two.step(target), f"step {t}")
        np.testing.assert_array_equal(one.q_target, two.q_target)
        np.testing.assert_array_equal(one.kp, two.kp)
        q1, qd1 = one._read_joints()
        q2, qd2 = two._read_joints()
        np.testing.assert_array_equal(q1, q2)
        np.testing.assert_array_equal(qd1, qd2)
        assert [(c.env, c.link, c.bar) for c in one._read_contacts()] == \
            [(c.env, c.link, c.bar) for c in two._read_contacts()]
    finally:
        one.close()
        two.close()


def test_a_returned_state_is_a_snapshot(robot):
    eng = make_engine("pybullet", robot, resolve_course("hw4"), num_envs=2,
                      config=EngineConfig(workers=2))
    try:
        eng.reset_hanging([0, 1], 0, 0)
        first = eng.step()
        kept = first.q.copy()
        eng.step(eng.q_target + 0.3)
        np.testing.assert_array_equal(first.q, kept)
    finally:
        eng.close()


def test_a_failure_in_a_worker_names_the_worker_and_what_failed(robot):
    eng = WorkerEngine(RefusingEngine, robot, resolve_course("hw4"), num_envs=4,
                       config=EngineConfig(workers=2))
    try:
        with pytest.raises(BrachiaError, match=r"worker 1 \(envs 2-3.*failed in "
                           r"set_friction: ValueError: friction refused"):
            eng.set_friction([3], [0.5])
        eng.reset_hanging([0, 1, 2, 3], 0, 0)  # the pipes are still in step
        assert eng.step().hook_engaged.all()
        with pytest.raises(BrachiaError, match="workers=1"):
            eng._step_physics()
    finally:
        eng.close()


def test_a_dead_worker_is_reported_and_close_joins_the_rest(robot):
    eng = make_engine("pybullet", robot, resolve_course("hw4"), num_envs=4,
                      config=EngineConfig(workers=2))
    procs = list(eng._procs)
    os.kill(procs[0].pid, signal.SIGKILL)
    with pytest.raises(BrachiaError, match=r"worker 0 \(envs 0-1.*died .*during step"):
        eng.step()
    eng.close()
    assert not any(p.is_alive() for p in procs)
    with pytest.raises(BrachiaError, match="closed"):
        eng.step()


def test_workers_die_with_a_killed_parent(tmp_path):
    script = tmp_path / "parent.py"
    script.write_text(textwrap.dedent("""
        import sys
        from brachia_cli.course.resolve import resolve_course
        from brachia_cli.engines import EngineConfig, make_engine
        from brachia_cli.robot.model import load_robot

        if __name__ == "__main__":
            eng = make_engine("pybullet", load_robot(), resolve_course("hw4"), num_envs=2,
                              config=EngineConfig(workers=2))
            print(" ".join(str(p.pid) for p in eng._procs), flush=True)
            sys.stdin.read()  # wait to be killed
    """))
    parent = subprocess.Popen([sys.executable, str(script)], cwd=ROOT, stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    try:
        pids = [int(p) for p in parent.stdout.readline().split()]
        assert len(pids) == 2 and not any(_gone(p) for p in pids)
        parent.kill()
        parent.wait()
        deadline = time.monotonic() + 10
        while not all(_gone(p) for p in pids) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert all(_gone(p) for p in pids)
    finally:
        parent.kill()
