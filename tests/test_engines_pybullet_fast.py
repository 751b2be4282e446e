"""The PyBullet adapter's batched reads equal a straightforward per-env computation.

The reference below is the adapter as it was before the hot path was batched: one
``BulletClient`` call per env and field, ``getMatrixFromQuaternion`` per env, numpy per
env, one :class:`Contact` per contact summed by the base class. The batched adapter
must give the same numbers bit for bit on a stepped trajectory with swings, contacts
coming and going, an env in the air and a reloaded robot.
"""

import numpy as np
import pytest

from brachia_cli.course.resolve import resolve_course
from brachia_cli.engines import make_engine
from brachia_cli.engines.base import Contact, Engine

pb = pytest.importorskip("pybullet")


def ref_joints(eng):
    q = np.empty((eng.num_envs, 10))
    qd = np.empty((eng.num_envs, 10))
    for e, (c, body) in enumerate(zip(eng.clients, eng.robots, strict=True)):
        states = c.getJointStates(body, eng._jidx)
        q[e] = [s[0] for s in states]
        qd[e] = [s[1] for s in states]
    return q, qd


def ref_bodies(eng):
    n = eng.num_envs
    out = {k: np.zeros((n, 3)) for k in ("base_pos", "base_lin_vel", "base_ang_vel")}
    out["base_quat"] = np.zeros((n, 4))
    for k in ("hand_pos", "hand_lin_vel", "hand_ang_vel"):
        out[k] = np.zeros((n, 2, 3))
    out["hand_rot"] = np.zeros((n, 2, 3, 3))
    for e, (c, body) in enumerate(zip(eng.clients, eng.robots, strict=True)):
        com, orn = c.getBasePositionAndOrientation(body)
        v_com, w = c.getBaseVelocity(body)
        rot = np.asarray(c.getMatrixFromQuaternion(orn)).reshape(3, 3)
        arm = rot @ eng._base_com[e]
        out["base_pos"][e] = np.asarray(com) - arm
        out["base_quat"][e] = [orn[3], orn[0], orn[1], orn[2]]
        out["base_ang_vel"][e] = w
        out["base_lin_vel"][e] = np.asarray(v_com) - np.cross(w, arm)
        links = c.getLinkStates(body, eng._hand_idx, computeLinkVelocity=1,
                                computeForwardKinematics=1)
        for k, ls in enumerate(links):
            frame_pos = np.asarray(ls[4])
            out["hand_pos"][e, k] = frame_pos
            out["hand_rot"][e, k] = np.asarray(c.getMatrixFromQuaternion(ls[5])).reshape(3, 3)
            out["hand_ang_vel"][e, k] = ls[7]
            out["hand_lin_vel"][e, k] = np.asarray(ls[6]) + np.cross(
                np.asarray(ls[7]), frame_pos - np.asarray(ls[0]))
    return out


def ref_contacts(eng):
    bars_of = [{int(b): int(bar) for b, bar in enumerate(row) if bar >= 0}
               for row in eng._bar_of_body]
    contacts = []
    for e, (c, body) in enumerate(zip(eng.clients, eng.robots, strict=True)):
        for pt in c.getContactPoints(bodyA=body):
            bar = bars_of[e].get(pt[2])
            if bar is None:
                continue
            link = eng._link_of_index[pt[3]]
            force = (pt[9] * np.asarray(pt[7]) + pt[10] * np.asarray(pt[11])
                     + pt[12] * np.asarray(pt[13]))
            contacts.append(Contact(e, link, link, bar, force, float(pt[9])))
    return contacts


def ref_write_state(eng, env_ids, base_pos, base_quat, base_lin_vel, base_ang_vel, q, qd):
    for k, e in enumerate(env_ids):
        c, body = eng.clients[e], eng.robots[e]
        quat = base_quat[k] / np.linalg.norm(base_quat[k])
        orn = [float(quat[1]), float(quat[2]), float(quat[3]), float(quat[0])]
        rot = np.asarray(c.getMatrixFromQuaternion(orn)).reshape(3, 3)
        arm = rot @ eng._base_com[e]
        c.resetBasePositionAndOrientation(body, list(base_pos[k] + arm), orn)
        c.resetBaseVelocity(body, list(base_lin_vel[k] + np.cross(base_ang_vel[k], arm)),
                            list(base_ang_vel[k]))
        for j, idx in enumerate(eng._jidx):
            c.resetJointState(body, idx, float(q[k, j]), float(qd[k, j]))


def ref_state(eng):
    """The base class's state computed from the reference reads."""
    eng._read_joints = lambda: ref_joints(eng)
    eng._read_bodies = lambda: ref_bodies(eng)
    eng._read_contacts = lambda: ref_contacts(eng)
    try:
        return Engine._compute_state(eng)
    finally:
        del eng._read_joints, eng._read_bodies, eng._read_contacts


def assert_states_equal(a, b):
    for name in a.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def _scripted(eng, robot, steps):
    """Hang all envs, put env 3 in the air, then swing the arms: yields each step."""
    n = eng.num_envs
    eng.reset_hanging(np.arange(n), [0, 0, 1, 0], [0, 1, 1, 0])
    pose = eng.hanging_pose(3, 0, 0)
    eng.reset([3], (pose.base_pos + [0.0, 0.0, -0.3])[None], pose.base_quat[None],
              pose.q[None], base_ang_vel=[[0.2, -0.1, 0.3]])
    base = eng.q_target.copy()
    phase = np.linspace(0.0, 1.0, n)[:, None]
    for t in range(steps):
        target = base.copy()
        swing = 0.6 * np.sin(2 * np.pi * (0.02 * t + phase[:, 0]))
        target[:, [0, 5]] += swing[:, None]  # shoulders pump a swing
        target[:, [3, 8]] += 0.3 * (1 - np.cos(0.3 * t))  # elbows bend and stretch
        target[2, 9] -= 0.02 * t  # env 2: right hand rotates back, losing its grip
        eng.step(target)
        yield t


@pytest.fixture
def engine(robot):
    eng = make_engine("pybullet", robot, resolve_course("hw4"), num_envs=4)
    yield eng
    eng.close()


def test_batched_reads_equal_the_per_env_reference_on_a_stepped_trajectory(engine, robot):
    masses = np.array([[link.mass for link in robot.links]] * 2)
    masses[1, 0] += 1.5
    coms = np.array([[link.com for link in robot.links]] * 2)
    coms[1, 0, 0] += 0.02
    engine.set_link_inertials([0, 1], masses, coms)  # env 1's robot is reloaded
    counts, seen_empty = [], False
    for t in _scripted(engine, robot, 60):
        if t % 3:
            continue
        q, qd = engine._read_joints()
        rq, rqd = ref_joints(engine)
        np.testing.assert_array_equal(q, rq)
        np.testing.assert_array_equal(qd, rqd)
        bodies, ref = engine._read_bodies(), ref_bodies(engine)
        assert bodies.keys() == ref.keys()
        for key in ref:
            np.testing.assert_array_equal(bodies[key], ref[key], err_msg=key)
        fast, slow = engine._read_contacts(), ref_contacts(engine)
        assert [(c.env, c.link, c.geom, c.bar) for c in fast] == \
            [(c.env, c.link, c.geom, c.bar) for c in slow]
        for a, b in zip(fast, slow, strict=True):
            np.testing.assert_array_equal(a.force, b.force)
            assert a.normal_force == b.normal_force
        engine._state = None
        assert_states_equal(engine.state, ref_state(engine))
        counts.append(len(fast))
        seen_empty |= not any(c.env == 3 for c in fast)
    assert min(counts) > 0 and seen_empty  # contacts in some envs, none in another


def test_batched_reset_equals_the_per_joint_reference(robot):
    course = resolve_course("hw4")
    fast = make_engine("pybullet", robot, course, num_envs=4)
    slow = make_engine("pybullet", robot, course, num_envs=4)
    slow._write_state = lambda *args: ref_write_state(slow, *args)
    try:
        for eng in (fast, slow):
            for _ in _scripted(eng, robot, 30):
                pass
        assert_states_equal(fast.state, slow.state)
    finally:
        fast.close()
        slow.close()


def test_robots_with_the_same_inertials_share_one_rendered_urdf(engine, robot):
    assert len(engine._urdf_paths) == 1
    masses = np.array([[link.mass for link in robot.links]] * 2)
    masses[:, 0] += 1.0
    engine.set_link_masses([1, 2], masses)
    assert len(engine._urdf_paths) == 2


def test_a_fall_ends_at_rest_on_the_floor_slab(engine):
    pose = engine.hanging_pose(0, 0, 0)
    engine.reset([0], (pose.base_pos + [3.0, 0.0, 0.0])[None], pose.base_quat[None],
                 pose.q[None])  # 3 m beside the bars: nothing to hook
    for _ in range(100):
        s = engine.step()
    assert 0.05 < s.base_pos[0, 2] < 0.5  # on the floor (top face z = 0), not through it
    assert np.abs(s.base_lin_vel[0]).max() < 1e-3
