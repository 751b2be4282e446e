"""Contact softness and PD gains per env (``Engine.set_contact_softness``, ``set_gains``)
and the task drawing them per episode (``randomization.contact_softness``, ``kp_scale``,
``kd_scale``; off by default).

The softness is measured where it acts: the static two-hook hang's sink, the mean
penetration of the hook-bar contacts weighted by their normal forces, read from each
engine's own contact list (MuJoCo's ``d.contact`` dist, PyBullet's ``contactDistance``).
"""

from dataclasses import replace

import mujoco
import numpy as np
import pybullet as pb
import pytest
import torch
import yaml

from brachia_cli.course.resolve import resolve_course
from brachia_cli.engines import EngineConfig, make_engine
from brachia_cli.engines.base import CONTACT_SOFTNESS_RANGE, pd_torque
from brachia_cli.engines.mjx_engine import MjxEngine
from brachia_cli.engines.mujoco_engine import MujocoEngine
from brachia_cli.engines.workers import WorkerEngine
from brachia_cli.errors import BrachiaError
from brachia_cli.task.config import RandomizationConfig, TaskConfig, load_task_config
from brachia_cli.task.env import BrachiationEnv
from brachia_cli.task.rewards import load_reward_config

COURSE = resolve_course("hw4")
SCALES = (0.25, 0.5, 1.0, 2.0, 4.0)
#: measured 2026-12-24 (2 s hang, the second second averaged): PyBullet's sink over
#: MuJoCo's 1.07, 1.00, 1.00, 0.97, 0.85 at SCALES; the bound leaves a margin
AGREEMENT = 0.25
#: the PD paths set_gains must reach
GAIN_PATHS = {
    "mujoco-pd-engine": ("mujoco", EngineConfig(pd="engine", motor_model=False)),
    "mujoco-pd-python": ("mujoco", EngineConfig(pd="python", motor_model=False)),
    "pybullet": ("pybullet", EngineConfig(motor_model=False)),
    "mujoco-motor-model": ("mujoco", EngineConfig(motor_model=True)),
    "pybullet-motor-model": ("pybullet", EngineConfig(motor_model=True)),
}


def _sink(eng) -> float:
    """Env 0's hook-bar contacts: their mean penetration (m), weighted by normal force."""
    depth, force = [], []
    if eng.name == "mujoco":
        m, d = eng._env_data(0)
        mujoco.mj_forward(m, d)
        hooks, bars = set(eng._hook_geoms.tolist()), set(eng._bar_geoms.tolist())
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            pair = {int(c.geom1), int(c.geom2)}
            if pair & hooks and pair & bars:
                mujoco.mj_contactForce(m, d, i, f6)
                depth.append(-c.dist)
                force.append(f6[0])
    else:
        for p in pb.getContactPoints(bodyA=eng.robots[0], physicsClientId=eng._cids[0]):
            if p[3] in eng._hand_idx:  # the hand links: the hooks are their only shapes
                depth.append(-p[8])
                force.append(p[9])
    depth, force = np.array(depth), np.array(force)
    assert force.sum() > 150.0  # both hooks carry the robot (19.6 kg)
    return float(depth @ force / force.sum())


def _hang_sink(robot, engine: str, scale=None, config=None, seconds: float = 2.0) -> float:
    """The static sink of both hooks on one bar, the default pose held, averaged over the
    second half of ``seconds``; ``scale`` None: the engine's own contact."""
    eng = make_engine(engine, robot, COURSE, num_envs=1, config=config)
    try:
        if scale is not None:
            eng.set_contact_softness([0], scale)
        eng.reset_hanging([0], 0, 0)
        steps = int(round(seconds / eng.config.policy_dt))
        sinks = []
        for t in range(steps):
            state = eng.step()
            if t >= steps // 2:
                sinks.append(_sink(eng))
        assert state.hook_engaged.all()
        return float(np.mean(sinks))
    finally:
        eng.close()


# ------------------------------------------------------------------ contact softness
def test_the_softness_scales_the_static_sink_alike_in_both_engines(robot):
    sinks = {name: np.array([_hang_sink(robot, name, s) for s in SCALES])
             for name in ("mujoco", "pybullet")}
    for name, row in sinks.items():
        assert np.all(np.diff(row) > 0), f"{name}: sink not increasing with softness {row}"
        assert row[-1] > 8 * row[0], f"{name}: softness 4 vs 0.25 {row}"
    ratio = sinks["pybullet"] / sinks["mujoco"]
    assert np.all(np.abs(ratio - 1) <= AGREEMENT), f"PyBullet / MuJoCo sinks {ratio}"
    # softness 1 is MuJoCo's nominal contact: 0.18 mm
    assert 0.1e-3 < sinks["mujoco"][SCALES.index(1.0)] < 0.3e-3
    # PyBullet's own contact, never set, is stiffer than the range
    assert _hang_sink(robot, "pybullet") < 0.5 * sinks["pybullet"][0]


def test_softness_one_is_mujocos_nominal_contact_bit_for_bit(robot):
    for pd in ("engine", "python"):
        runs = []
        for scale in (None, 1.0):
            eng = make_engine("mujoco", robot, COURSE, num_envs=1, config=EngineConfig(pd=pd))
            if scale is not None:
                eng.set_contact_softness([0], scale)
            eng.reset_hanging([0], 0, 0)
            runs.append([eng.step(eng.q_target + 0.05 * np.sin(0.3 * t)).base_pos.copy()
                         for t in range(30)])
            eng.close()
        np.testing.assert_array_equal(runs[0], runs[1], err_msg=pd)


def test_both_mujoco_pd_paths_see_the_same_softness(robot):
    engine = _hang_sink(robot, "mujoco", 2.0, EngineConfig(pd="engine"))
    python = _hang_sink(robot, "mujoco", 2.0, EngineConfig(pd="python"))
    nominal = _hang_sink(robot, "mujoco", None, EngineConfig(pd="python"))
    assert abs(engine - python) < 1e-6
    assert python > 1.5 * nominal


def test_a_pybullet_softness_outlives_the_robots_reload(robot):
    eng = make_engine("pybullet", robot, COURSE, num_envs=2)
    try:
        eng.set_contact_softness([1], 2.0)
        masses = np.array([[link.mass for link in robot.links]]) * 1.05
        eng.set_link_masses([1], masses)  # PyBullet reloads env 1's robot
        stiffness = eng.config.contact.pybullet_stiffness
        for e, want in ((0, None), (1, stiffness / 2.0)):
            for link in eng._hand_idx:
                # (contact damping, contact stiffness): -1 where never set
                info = eng.clients[e].getDynamicsInfo(eng.robots[e], link)[8:10]
                if want is None:
                    assert info == (-1.0, -1.0)
                else:  # the damping keeps the contact's ERP at 0.2: c = 4 dt k
                    assert info == pytest.approx((want * 4 * eng.config.sim_dt, want))
        np.testing.assert_array_equal(eng.contact_softness[1], 2.0)
        assert np.isnan(eng.contact_softness[0])
    finally:
        eng.close()


def test_a_softness_outside_the_range_and_mjx_are_refused(robot):
    low, high = CONTACT_SOFTNESS_RANGE
    eng = make_engine("mujoco", robot, COURSE, num_envs=2)
    try:
        for bad in (low / 2, high * 2, np.nan):
            with pytest.raises(BrachiaError, match="contact softness must be within"):
                eng.set_contact_softness([0], bad)
        with pytest.raises(BrachiaError, match="outside 0-1"):
            eng.set_contact_softness([2], 1.0)
        assert np.isnan(eng.contact_softness).all()
    finally:
        eng.close()
    mjx = MjxEngine.__new__(MjxEngine)  # the refusal needs no compiled world
    mjx.num_envs, mjx.contact_softness = 1, np.full(1, np.nan)
    with pytest.raises(BrachiaError, match="engine mjx cannot change the contact softness"):
        mjx.set_contact_softness([0], 1.0)


# ------------------------------------------------------------------------- PD gains
def _drive(eng, steps: int = 12, scale=None):
    """Hang, optionally scale env 0's gains, and step toward moving targets; returns the
    states' (q, qd, tau) at every step."""
    robot = eng.robot
    eng.reset_hanging([0, 1], 0, 0)
    if scale is not None:
        eng.set_gains([0], robot.kp * scale[0], robot.kd * scale[1])
    base = eng.q_target.copy()
    out = []
    for t in range(steps):
        s = eng.step(base + 0.15 * np.sin(0.4 * t + np.arange(10)))
        out.append((s.q.copy(), s.qd.copy(), s.tau.copy()))
    return out


@pytest.mark.parametrize("path", GAIN_PATHS)
def test_a_gain_scale_of_one_is_bit_identical_to_no_call(robot, path):
    engine, config = GAIN_PATHS[path]
    runs = []
    for scale in (None, (1.0, 1.0)):
        eng = make_engine(engine, robot, COURSE, num_envs=2, config=config)
        runs.append(_drive(eng, scale=scale))
        eng.close()
    for a, b in zip(*runs, strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("path", ["mujoco-pd-engine", "mujoco-pd-python", "pybullet"])
def test_scaled_gains_give_the_scaled_pd_torque(robot, path):
    """One physics step a period, so that each step's torque comes from one known state:
    the state it reports (MuJoCo's PD actuators: the start of the step) or the joints
    read before it (the PD in Python)."""
    engine, config = GAIN_PATHS[path]
    eng = make_engine(engine, robot, COURSE, num_envs=2, config=replace(config, decimation=1))
    try:
        eng.reset_hanging([0, 1], 0, 0)
        kp, kd = robot.kp * 1.5, robot.kd * 0.6
        eng.set_gains([0], kp, kd)
        target = eng.q_target + 0.05 * np.cos(np.arange(10))
        for _ in range(10):
            q0, qd0 = eng._read_joints()
            state = eng.step(target)
            q, qd = (state.q, state.qd) if path == "mujoco-pd-engine" else (q0, qd0)
            want = pd_torque(robot, target[0], q[0], qd[0], kp, kd)
            np.testing.assert_allclose(state.tau[0], want, atol=1e-8)
            np.testing.assert_allclose(state.tau[1], pd_torque(robot, target[1], q[1], qd[1]),
                                       atol=1e-8)
            assert np.abs(want - pd_torque(robot, target[0], q[0], qd[0])).max() > 0.5
    finally:
        eng.close()


# -------------------------------------------------------------------------- workers
@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_worker_processes_take_the_softness_and_gains(robot, engine):
    one = make_engine(engine, robot, COURSE, num_envs=4)
    two = make_engine(engine, robot, COURSE, num_envs=4, config=EngineConfig(workers=2))
    try:
        assert isinstance(two, WorkerEngine)
        for eng in (one, two):
            eng.set_contact_softness([1, 3], [0.5, 2.0])  # one env in each worker
            eng.set_gains([0, 3], robot.kp * [[0.7], [1.3]], robot.kd * [[1.4], [0.6]])
            eng.reset_hanging(np.arange(4), 0, 0)
        np.testing.assert_array_equal(two.contact_softness, one.contact_softness)
        base = one.q_target.copy()
        for t in range(20):
            target = base + 0.2 * np.sin(0.3 * t + np.arange(4))[:, None]
            a, b = one.step(target), two.step(target)
            for name in a.__dataclass_fields__:
                np.testing.assert_array_equal(getattr(a, name), getattr(b, name),
                                              err_msg=f"{name} at step {t}")
        np.testing.assert_array_equal(two.kp, one.kp)
    finally:
        one.close()
        two.close()


# ----------------------------------------------------------------------------- task
@pytest.fixture(scope="module")
def rewards():
    return load_reward_config(reward="wgrl-d")


RANDOMISED = replace(RandomizationConfig(), contact_softness=(0.5, 2.0), kp_scale=(0.8, 1.2),
                     kd_scale=(0.5, 1.5))


def test_the_task_draws_softness_and_gains_per_episode_within_their_ranges(robot, rewards):
    cfg = TaskConfig(randomization=RANDOMISED)
    env = BrachiationEnv(robot, rewards, cfg, num_envs=4, engine="mujoco", courses=COURSE)
    try:
        eng, r = env.engine, cfg.randomization
        first_soft, first_gain = env.contact_softness.clone(), env.gain_scale.clone()
        for _ in range(3):
            env.reset_idx(torch.tensor([1, 2]))
            soft, gain = env.contact_softness, env.gain_scale
            assert ((soft >= r.contact_softness[0]) & (soft <= r.contact_softness[1])).all()
            for k, span in enumerate((r.kp_scale, r.kd_scale)):
                assert ((gain[:, k] >= span[0]) & (gain[:, k] <= span[1])).all()
            np.testing.assert_allclose(eng.contact_softness, soft.numpy(), rtol=1e-6)
            np.testing.assert_allclose(eng.kp, robot.kp * gain[:, :1].numpy(), rtol=1e-6)
            np.testing.assert_allclose(eng.kd, robot.kd * gain[:, 1:].numpy(), rtol=1e-6)
        # redrawn for the envs reset, kept for the others
        assert (env.contact_softness[[1, 2]] != first_soft[[1, 2]]).all()
        assert (env.gain_scale[[1, 2]] != first_gain[[1, 2]]).all()
        assert (env.contact_softness[[0, 3]] == first_soft[[0, 3]]).all()
        assert (env.gain_scale[[0, 3]] == first_gain[[0, 3]]).all()
    finally:
        eng.close()


#: the env's random stream with the default task config (seed 0, 4 training envs on
#: mujoco): the generator's state after the build and after resetting envs [0, 2], [1]
#: and all four, measured at commit 822dc06, before these fields existed. A resumed run
#: replays the numbers it drew only while this stays so.
STREAM_AFTER_BUILD = 74679919862860707903503010713222195104
STREAM_AFTER_RESETS = 170184862867456443384599220386205356832


@pytest.mark.parametrize("randomization", [RandomizationConfig(), replace(
    RandomizationConfig(), contact_softness=None, kp_scale=(1, 1), kd_scale=[1.0, 1.0])])
def test_by_default_nothing_is_drawn_and_the_random_stream_is_as_before(
        robot, rewards, monkeypatch, randomization):
    calls = []
    for name in ("set_contact_softness", "set_gains"):
        original = getattr(MujocoEngine, name)

        def spy(self, *args, _name=name, _original=original):
            calls.append(_name)
            return _original(self, *args)

        monkeypatch.setattr(MujocoEngine, name, spy)
    env = BrachiationEnv(robot, rewards, TaskConfig(randomization=randomization), num_envs=4,
                         engine="mujoco")
    try:
        eng = env.engine
        assert env.rng.bit_generator.state["state"]["state"] == STREAM_AFTER_BUILD
        for ids in ([0, 2], [1], [0, 1, 2, 3]):
            env.reset_idx(torch.tensor(ids))
        assert env.rng.bit_generator.state["state"]["state"] == STREAM_AFTER_RESETS
        assert calls == []
        assert np.isnan(eng.contact_softness).all() and torch.isnan(env.contact_softness).all()
        np.testing.assert_array_equal(eng.kp, np.tile(robot.kp, (4, 1)))
        np.testing.assert_array_equal(eng.kd, np.tile(robot.kd, (4, 1)))
        assert (env.gain_scale == 1).all()
    finally:
        eng.close()


def test_configs_saved_before_the_fields_load_with_them_off():
    saved = TaskConfig().to_dict()
    for name in ("contact_softness", "kp_scale", "kd_scale"):
        del saved["randomization"][name]
    r = TaskConfig.from_dict(saved).randomization
    assert r.contact_softness is None and r.kp_scale == (1.0, 1.0) and r.kd_scale == (1.0, 1.0)
    loaded = TaskConfig.from_dict(TaskConfig(randomization=RANDOMISED).to_dict())
    assert loaded.randomization == RANDOMISED


@pytest.mark.parametrize("field,value", [
    ("kp_scale", [1.2, 0.8]), ("kd_scale", [0.0, 1.0]), ("kp_scale", 1.0),
    ("contact_softness", [0.1, 2.0]), ("contact_softness", [0.5, 8.0]),
    ("contact_softness", [2.0, 1.0]), ("contact_softness", "soft"),
])
def test_a_bad_range_in_a_task_file_is_one_line_naming_the_field(tmp_path, field, value):
    path = tmp_path / "task.yaml"
    path.write_text(yaml.safe_dump({"format": "brachia-task", "version": 1,
                                    "task": {"randomization": {field: value}}}))
    with pytest.raises(BrachiaError, match=rf"'randomization\.{field}'") as caught:
        load_task_config(path)
    assert "\n" not in str(caught.value) and str(path) in str(caught.value)


def test_a_good_range_in_a_task_file_loads(tmp_path):
    path = tmp_path / "task.yaml"
    path.write_text(yaml.safe_dump({"format": "brachia-task", "version": 1, "task": {
        "randomization": {"contact_softness": [0.5, 2.0], "kp_scale": [0.8, 1.2]}}}))
    r = load_task_config(path).randomization
    assert r.contact_softness == (0.5, 2.0) and r.kp_scale == (0.8, 1.2)
    assert r.kd_scale == (1.0, 1.0)
