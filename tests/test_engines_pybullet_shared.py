"""Envs sharing a PyBullet client (``EngineConfig.pybullet_envs_per_client``).

Envs in one client lie on top of each other, kept apart by one collision filter group
each: no env can touch another's robot or bars. The trajectories are NOT bit-identical to
one client per env: after the first policy step they agree to 4e-11 m (2e-6 m for a
sliding hook), but the hanging robot amplifies round-off (held targets: 1e-11 m at step
10, 2e-4 m at step 40), so the tests bound the first step and check the outcomes
(holding, a fall, the stand) of a longer script.
"""

import numpy as np
import pytest

from brachia_cli.course.resolve import resolve_course
from brachia_cli.engines import EngineConfig, make_engine
from brachia_cli.engines.pybullet_engine import MAX_ENVS_PER_CLIENT
from brachia_cli.errors import BrachiaError

pb = pytest.importorskip("pybullet")

NUM_ENVS = 18  # 16 + 2: a full client and a part-filled one
COURSES = ["hw4", "incline5", "hw4", "perturbed", "circular36", "hw4"]


def _courses():
    return [resolve_course(COURSES[e % len(COURSES)]) for e in range(NUM_ENVS)]


def _record(robot, per_client: int, workers: int = 1, steps: int = 40):
    """Run the script; return every step's state (and contact list) as plain arrays."""
    eng = make_engine("pybullet", robot, _courses(), num_envs=NUM_ENVS,
                      config=EngineConfig(pybullet_envs_per_client=per_client,
                                          workers=workers))
    n = NUM_ENVS
    try:
        masses = np.array([[link.mass for link in robot.links]] * 2)
        masses[1, 0] += 1.5
        coms = np.array([[link.com for link in robot.links]] * 2)
        coms[0, 0, 0] += 0.02
        eng.set_link_inertials([1, 9], masses, coms)  # reloads those two robots only
        eng.set_friction([2, 5, 17], [0.4, 0.2, 1.1])
        eng.reset_hanging(np.arange(n), np.zeros(n, dtype=int), np.arange(n) % 2)
        pose = eng.hanging_pose(4, 0, 0)
        eng.reset([4], (pose.base_pos + [3.0, 0.0, 0.0])[None], pose.base_quat[None],
                  pose.q[None])  # env 4 falls beside the bars onto the floor
        base = eng.q_target.copy()
        phase = np.linspace(0.0, 1.0, n)[:, None]
        states, contacts = [], []
        for t in range(steps):
            target = base.copy()
            target[:, [0, 5]] += 0.6 * np.sin(2 * np.pi * (0.02 * t + phase))
            target[:, [3, 8]] += 0.3 * (1 - np.cos(0.3 * t))
            target[7, 9] -= 0.03 * t  # env 7's right hand rotates back, letting go
            if t == 8:
                eng.set_fixture([3, 16], True)
            if t == 20:
                eng.set_fixture([3, 16], False)
                ids = [0, 6, 13]
                eng.reset_hanging(ids, [1, 0, 1], [1, 1, 2])
                base[ids] = eng.q_target[ids]
            s = eng.step(target)
            states.append({k: v.copy() for k, v in s.__dict__.items()})
            contacts.append([(c.env, c.link, c.bar, float(c.normal_force))
                             for c in eng._read_contacts()])
        return states, contacts
    finally:
        eng.close()


def _assert_outcomes(states, ref):
    """What the script must produce whatever the round-off: about as much holding, env 4
    at rest on the floor, env 3 on the stand."""
    engaged = np.stack([s["hook_engaged"] for s in states])  # (T, N, 2)
    engaged_ref = np.stack([s["hook_engaged"] for s in ref])
    assert abs(engaged.mean() - engaged_ref.mean()) < 0.1
    assert not engaged[:, 4].any() and 0.05 < states[-1]["base_pos"][4, 2] < 0.5
    assert np.abs(states[15]["base_lin_vel"][3]).max() < 0.05


@pytest.fixture(scope="module")
def alone(robot):
    return _record(robot, per_client=1)


@pytest.mark.parametrize("per_client", [4, 16])
def test_shared_clients_agree_with_one_client_per_env_on_the_first_step(
        robot, alone, per_client):
    states, _ = _record(robot, per_client, steps=1)
    for name in ("base_pos", "hook_pos", "q"):  # measured: up to 2e-6 m (a sliding hook)
        np.testing.assert_allclose(states[0][name], alone[0][0][name], rtol=0, atol=1e-4,
                                   err_msg=name)


@pytest.mark.parametrize("per_client", [4, 16])
def test_shared_clients_give_the_same_outcomes(robot, alone, per_client):
    _assert_outcomes(_record(robot, per_client)[0], alone[0])


def test_two_workers_with_shared_clients_equal_one_process_exactly(robot):
    """The same packing (clients of 3 envs; the workers' slices are 9 and 9) gives the
    same trajectories bit for bit in one process and over two workers."""
    one = _record(robot, per_client=3, steps=20)
    two = _record(robot, per_client=3, workers=2, steps=20)
    for t, (x, y) in enumerate(zip(one[0], two[0], strict=True)):
        for name in x:
            np.testing.assert_array_equal(x[name], y[name], err_msg=f"{name} at step {t}")
    assert one[1] == two[1]


def test_robots_in_one_client_never_touch_each_other(robot):
    eng = make_engine("pybullet", robot, resolve_course("hw4"), num_envs=3,
                      config=EngineConfig(pybullet_envs_per_client=3))
    try:
        eng.reset_hanging([0, 1, 2], 0, 0)  # three robots in the very same place
        for _ in range(5):
            eng.step()
        c = eng.clients[0]
        assert eng.clients[1] is c and eng.clients[2] is c and len(eng._step_cids) == 1
        assert c.getContactPoints(bodyA=eng.robots[0], bodyB=eng.robots[1]) == ()
        assert c.getContactPoints(bodyA=eng.robots[0], bodyB=eng._bar_bodies[1][0]) == ()
        assert len(c.getContactPoints(bodyA=eng.robots[0], bodyB=eng._bar_bodies[0][0])) > 0
        assert eng.state.hook_engaged.all()
    finally:
        eng.close()


@pytest.mark.parametrize("per_client", [0, MAX_ENVS_PER_CLIENT + 1])
def test_envs_per_client_outside_the_filter_bits_is_refused(robot, per_client):
    with pytest.raises(BrachiaError, match="pybullet_envs_per_client"):
        make_engine("pybullet", robot, resolve_course("hw4"), num_envs=2,
                    config=EngineConfig(pybullet_envs_per_client=per_client))
