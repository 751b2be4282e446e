"""MuJoCo's engine path (PD in actuators, one batched rollout per policy step, state from
sensors) against the reference path (PD in Python, per-env stepping and contact reads)."""

import mujoco
import numpy as np
import pytest

from brachia_cli.course.resolve import resolve_course
from brachia_cli.engines import EngineConfig, make_engine
from brachia_cli.engines.base import Engine
from brachia_cli.engines.mujoco_engine import MujocoEngine


def _random_targets(robot, steps, envs, seed=0, scale=0.4):
    rng = np.random.default_rng(seed)
    t = robot.default_pose + rng.normal(0.0, scale, (steps, envs, 10))
    return np.clip(t, robot.lower, robot.upper)


def _pair(robot, course, n, **kw):
    return {pd: make_engine("mujoco", robot, course, num_envs=n,
                            config=EngineConfig(pd=pd, **kw)) for pd in ("python", "engine")}


def test_actuator_pd_matches_the_python_pd_on_the_same_trajectory(robot):
    engines = _pair(robot, resolve_course("hw4"), 3)
    for eng in engines.values():
        eng.reset_hanging([0, 1, 2], [0, 0, 1], [0, 1, 1])
    py, en = engines["python"], engines["engine"]
    nq = py.models[0].nq
    for target in _random_targets(robot, 40, 3):
        a, b = py.step(target), en.step(target)
        end_py = np.stack([d.qpos for d in py.datas])
        end_en = en._physics[:, 1:1 + nq]  # the state the next period starts from
        np.testing.assert_allclose(end_en, end_py, rtol=0, atol=1e-9)
        # both report the last PD torque: clipped to the same limits
        np.testing.assert_allclose(b.tau, a.tau, rtol=0, atol=1e-6)
        # and the same peak joint speed over the period's physics steps
        np.testing.assert_allclose(b.qd_peak, a.qd_peak, rtol=0, atol=1e-6)
    assert np.abs(b.tau).max() > 1.0  # the targets really moved the arms
    for eng in engines.values():
        eng.close()


def _reference_tables(eng: MujocoEngine):
    """The per-contact tables (``Engine._contact_tables`` over ``d.contact``) and the
    per-env body reads, at the instant the engine path reports."""
    eng.datas = [mujoco.MjData(m) for m in eng.models]
    for e, (m, d) in enumerate(zip(eng.models, eng.datas, strict=True)):
        mujoco.mj_setState(m, d, eng._reported[e], eng._physics_spec)
        mujoco.mj_setState(m, d, eng._control[e, -1], eng._control_spec)
        mujoco.mj_forward(m, d)
    eng._batched = False
    try:
        return Engine._contact_tables(eng), eng._read_bodies()
    finally:
        eng._batched = True
        eng.datas = []


def test_sensor_contacts_and_engagement_agree_with_the_per_contact_check(robot):
    course = resolve_course("hw4")
    eng = make_engine("mujoco", robot, course, num_envs=4)
    # hanging on one and on two bars; then release the left hand of envs 2 and 3
    eng.reset_hanging([0, 1, 2, 3], [0, 0, 1, 0], [0, 1, 1, 1])
    targets = _random_targets(robot, 60, 4, seed=3, scale=0.25)
    targets[:, 2:, 4] = robot.lower[4]  # left wrist pitched back: the hook rolls off
    compared = engaged_seen = released_seen = 0
    for i, target in enumerate(targets):
        s = eng.step(target)
        if i % 3:
            continue
        (touch, force, normal, forearm), bodies = _reference_tables(eng)
        got = eng._contact_tables()
        np.testing.assert_array_equal(got[0], touch)
        np.testing.assert_allclose(got[1], force, atol=1e-6)
        np.testing.assert_allclose(got[2], normal, atol=1e-6)
        np.testing.assert_array_equal(got[3], forearm)
        for key in ("hand_pos", "hand_rot", "hand_lin_vel", "hand_ang_vel"):
            np.testing.assert_allclose(eng._read_bodies()[key], bodies[key], atol=1e-9)
        ref_engaged, ref_bar = eng._classify(s.hook_pos, bodies["hand_rot"], normal)
        np.testing.assert_array_equal(s.hook_engaged, ref_engaged)
        np.testing.assert_array_equal(s.hook_bar, ref_bar)
        compared += 1
        engaged_seen += int(s.hook_engaged.sum())
        released_seen += int((~s.hook_engaged).sum())
    assert compared == 20 and engaged_seen > 0 and released_seen > 0
    eng.close()


def test_one_and_two_threads_give_the_same_trajectories(robot):
    course = resolve_course("hw4")
    runs = []
    for threads in (1, 2):
        eng = make_engine("mujoco", robot, course, num_envs=6,
                          config=EngineConfig(threads=threads))
        assert eng.threads == threads
        eng.reset_hanging(range(6), [0, 0, 1, 1, 2, 0], [0, 1, 1, 2, 2, 0])
        states = [eng.step(t) for t in _random_targets(robot, 25, 6, seed=7)]
        runs.append(np.stack([np.concatenate([s.q, s.qd, s.base_pos, s.hook_force.reshape(6, -1)],
                                             1) for s in states]))
        eng.close()
    np.testing.assert_array_equal(runs[0], runs[1])


def test_courses_of_different_lengths_share_one_batched_rollout(robot):
    short, long = resolve_course("hw4"), resolve_course("flat400")
    eng = make_engine("mujoco", robot, [short, long], num_envs=2)
    assert eng.models[0].ngeom == eng.models[1].ngeom  # the short course is padded
    eng.reset_hanging([0, 1], [3, 30], [3, 30])
    for _ in range(25):
        s = eng.step()
    assert s.hook_engaged.all()
    np.testing.assert_array_equal(s.hook_bar, [[3, 3], [30, 30]])
    eng.close()


def test_the_stand_acts_the_same_on_both_paths(robot):
    engines = _pair(robot, resolve_course("hw4"), 2)
    targets = _random_targets(robot, 60, 2, seed=5)
    for eng in engines.values():
        eng.reset_hanging([0, 1], 0, 0)
        eng.set_fixture([0], True)
    start = engines["engine"].state.base_pos.copy()
    nq = engines["python"].models[0].nq
    for i, target in enumerate(targets):
        if i == 30:
            for eng in engines.values():
                eng.set_fixture([0], False)
        for eng in engines.values():
            eng.step(target)
        if i == 29:  # held: the torso has not moved
            assert np.abs(engines["engine"].state.base_pos[0] - start[0]).max() < 0.005
        end_py = np.stack([d.qpos for d in engines["python"].datas])
        np.testing.assert_allclose(engines["engine"]._physics[:, 1:1 + nq], end_py, atol=1e-8)
    assert np.abs(engines["engine"].state.base_pos[0] - start[0]).max() > 0.005  # let go


def test_unknown_pd_mode_is_a_clear_error(robot):
    from brachia_cli.errors import BrachiaError

    with pytest.raises(BrachiaError, match="pd: 'matlab'"):
        make_engine("mujoco", robot, resolve_course("hw4"), config=EngineConfig(pd="matlab"))


def test_training_env_is_the_same_on_one_and_two_physics_threads():
    import torch

    from brachia_cli.train.run import TrainConfig, build_env

    observations = []
    for threads in (1, 2):
        torch.manual_seed(3)  # the observation noise
        env, _ = build_env(TrainConfig(engine="mujoco", num_envs=6, threads=threads, seed=3))
        assert env.engine.threads == threads
        gen = torch.Generator().manual_seed(0)
        rows = []
        for _ in range(30):
            obs, rew, done, _ = env.step(2 * torch.rand(6, 10, generator=gen) - 1)
            rows.append(torch.cat([obs["policy"], obs["critic"], rew[:, None]], 1))
        observations.append(torch.stack(rows))
        env.close()
    torch.testing.assert_close(observations[0], observations[1], rtol=0, atol=0)
