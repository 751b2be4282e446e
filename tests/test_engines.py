"""The batched engine interface, the same assertions for every engine."""

import numpy as np
import pytest

from brachia_cli.course.resolve import resolve_course
from brachia_cli.engines import EngineConfig, make_engine
from brachia_cli.engines.base import pd_torque, torso_energy
from brachia_cli.errors import BrachiaError
from brachia_cli.robot.rotations import quat_to_rot

ENGINES = ["pybullet", "mujoco", "mjx"]


@pytest.fixture(params=ENGINES)
def engine(request, robot):
    eng = make_engine(request.param, robot, resolve_course("hw4"), num_envs=3)
    yield eng
    eng.close()


def test_state_is_batched_with_documented_shapes(engine):
    engine.reset_hanging([0, 1, 2], [0, 0, 1], [0, 1, 1])
    s = engine.step()
    n = engine.num_envs
    assert s.base_pos.shape == (n, 3) and s.base_quat.shape == (n, 4)
    assert s.q.shape == (n, 10) and s.qd.shape == (n, 10) and s.tau.shape == (n, 10)
    assert s.hook_pos.shape == (n, 2, 3) and s.hook_quat.shape == (n, 2, 4)
    assert s.hook_engaged.shape == (n, 2) and s.hook_bar.shape == (n, 2)
    assert s.hook_force.shape == (n, 2, 3) and s.forearm_touch.shape == (n, 2)
    np.testing.assert_allclose(np.linalg.norm(s.base_quat, axis=1), 1.0, atol=1e-6)
    np.testing.assert_allclose(s.time, engine.config.policy_dt)


def test_envs_are_independent_and_hooks_sit_on_the_chosen_bars(engine):
    engine.reset_hanging([0, 1, 2], [0, 0, 1], [0, 1, 1])
    for _ in range(25):
        s = engine.step()
    assert s.hook_engaged.all()
    np.testing.assert_array_equal(s.hook_bar, [[0, 0], [0, 1], [1, 1]])
    # env 2 hangs one bar (0.4 m) further along than env 0
    assert s.base_pos[2, 0] - s.base_pos[0, 0] == pytest.approx(0.4, abs=0.03)


def test_hanging_hooks_carry_the_robot_weight(engine, robot):
    engine.reset_hanging([0, 1, 2], 0, 0)
    forces = []
    for _ in range(50):
        s = engine.step()
        forces.append(s.hook_force[:, :, 2].sum(axis=1))
    weight = robot.total_mass * 9.81
    np.testing.assert_allclose(np.mean(forces[-25:], axis=0), weight, rtol=0.05)


def test_torques_are_clipped_to_the_motor_limits(engine, robot):
    engine.reset_hanging([0, 1, 2], 0, 0)
    target = np.tile(robot.default_pose, (3, 1))
    target[:, 3] += 3.0  # a huge elbow step: PD asks for 300 N m
    s = engine.step(target)
    assert np.all(np.abs(s.tau) <= robot.torque_limit + 1e-9)
    assert s.tau[0, 3] == pytest.approx(robot.torque_limit[3])


def test_the_period_peak_speed_sees_a_kick_between_two_policy_steps(engine, robot):
    engine.reset_hanging([0, 1, 2], 0, 0)
    s = engine.state
    np.testing.assert_allclose(s.qd_peak, np.abs(s.qd), atol=1e-6)  # a reset: no period
    target = np.tile(robot.default_pose, (3, 1))
    target[:, 2] += 1.0  # a shoulder-yaw step: the light yaw whips past and back
    gaps = []
    for _ in range(6):
        s = engine.step(target)
        assert s.qd_peak.shape == (3, 10)
        assert np.all(s.qd_peak >= np.abs(s.qd) - 1e-6)  # the reported instant is one
        gaps.append((s.qd_peak - np.abs(s.qd))[:, 2].max())
    # the policy step misses speed that a motor reply (every physics step) would see
    assert max(gaps) > 1.0, gaps


def test_pd_law_is_the_shared_clipped_formula(robot):
    q = np.zeros((1, 10))
    tau = pd_torque(robot, q + 0.1, q, np.ones((1, 10)))
    np.testing.assert_allclose(tau[0], robot.kp * 0.1 - robot.kd)


def test_reset_reports_the_pose_it_was_given(engine):
    pose = engine.hanging_pose(0, 0, 1)
    engine.reset([1], pose.base_pos[None], pose.base_quat[None], pose.q[None])
    s = engine.state
    np.testing.assert_allclose(s.base_pos[1], pose.base_pos, atol=1e-6)
    np.testing.assert_allclose(s.q[1], pose.q, atol=1e-6)


def test_quaternions_are_wxyz_in_both_engines(engine, robot):
    yaw = 0.3
    quat = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    engine.reset([0], [[0.0, 0.0, 1.0]], quat[None], robot.default_pose[None])
    s = engine.state
    np.testing.assert_allclose(s.base_quat[0], quat, atol=1e-6)
    R = quat_to_rot(s.base_quat[0])
    assert R[1, 0] == pytest.approx(np.sin(yaw))


def test_link_masses_change_what_the_hooks_carry(engine, robot):
    masses = np.array([[link.mass for link in robot.links]] * 3)
    masses[1, 0] += 2.0  # env 1: a 2 kg heavier torso
    engine.set_link_masses([0, 1, 2], masses)
    engine.reset_hanging([0, 1, 2], 0, 0)
    for _ in range(50):
        s = engine.step()
    carried = s.hook_force[:, :, 2].sum(axis=1)
    assert carried[1] - carried[0] == pytest.approx(2.0 * 9.81, rel=0.15)


def test_centre_of_mass_shift_moves_the_hanging_torso(engine, robot):
    coms = np.array([[link.com for link in robot.links]] * 3)
    coms[2, 0, 0] += 0.05  # env 2: torso centre of mass 5 cm forward
    engine.set_link_coms([0, 1, 2], coms)
    engine.reset_hanging([0, 1, 2], 0, 0)
    for _ in range(100):
        s = engine.step()
    # the body re-balances under the bar: the torso frame hangs further back
    assert s.base_pos[2, 0] < s.base_pos[0, 0] - 0.005


def test_friction_is_settable_per_env(engine):
    engine.set_friction([0, 1, 2], [0.8, 0.8, 0.05])
    if engine.name == "mujoco":
        hook = engine._hook_geoms[0]
        got = [m.geom_friction[hook, 0] for m in engine.models]
    elif engine.name == "mjx":  # the world's row on the device
        hook = engine._hook_geoms[0]
        got = [float(x) for x in engine._dfields["geom_friction"][:3, hook, 0]]
    else:
        hand = engine._hand_idx[0]
        pairs = zip(engine.clients, engine.robots, strict=True)
        got = [c.getDynamicsInfo(b, hand)[1] for c, b in pairs]
    assert got == pytest.approx([0.8, 0.8, 0.05])
    engine.reset_hanging([0, 1, 2], 0, 0)
    for _ in range(20):
        engine.step()
    assert engine.state.hook_engaged.all()  # a slippery hook still hangs from the bar


def test_fixture_holds_the_torso_and_lets_go(engine):
    engine.reset_hanging([0, 1, 2], 0, 0)
    engine.step()
    engine.set_fixture([0], True)
    start = engine.state.base_pos[0].copy()
    target = engine.q_target.copy()
    target[:, [1, 6]] -= 0.8  # arms swing back: with the stand the torso must stay
    for _ in range(50):
        s = engine.step(target)
    assert np.linalg.norm(s.base_pos[0] - start) < 0.01
    assert np.linalg.norm(s.base_pos[1] - start) > 0.02  # env 1 is free and moves
    engine.set_fixture([0], False)


def test_torso_energy_is_torso_only(robot, engine):
    engine.reset_hanging([0, 1, 2], 0, 0)
    s = engine.step()
    e = torso_energy(robot, s, 2.0)
    expected = robot.torso_mass * 9.81 * (s.base_pos[:, 2] - 2.0)
    np.testing.assert_allclose(e, expected + 0.5 * robot.torso_mass
                               * (s.base_lin_vel**2).sum(axis=1))


def test_a_bar_index_outside_the_course_is_a_clear_error(engine):
    with pytest.raises(BrachiaError, match="has 4 bars; no bar 7"):
        engine.reset_hanging([0], 0, 7)


def test_unknown_engine_lists_the_available_ones(robot):
    with pytest.raises(BrachiaError, match="available: mjx, mujoco, pybullet"):
        make_engine("gazebo", robot, resolve_course("hw4"))


def test_engine_config_is_policy_50hz_over_pd_200hz():
    cfg = EngineConfig()
    assert cfg.sim_dt == 0.005 and cfg.decimation == 4
    assert cfg.policy_dt == pytest.approx(0.02)
