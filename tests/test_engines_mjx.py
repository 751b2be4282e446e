"""The MJX engine against MuJoCo's C engine, on the CPU (JAX's CPU backend).

The interface and physics checks run for mjx as for every engine (tests/test_engines.py,
tests/test_physics.py). These pin that MJX (float32) and the C engine (float64) give the
same trajectories and contact read-back within stated bounds. Every test here uses at
most 4 worlds on courses of at most 4 bars: one compiled program (docs/gpu.md).
"""

import numpy as np
import pytest

from brachia_cli.course.resolve import resolve_course
from brachia_cli.engines import EngineConfig, make_engine
from brachia_cli.engines.mjx_engine import _PROGRAMS, MAX_CPU_WORLDS, MIN_WORLDS
from brachia_cli.errors import BrachiaError
from brachia_cli.evaluation import physics_checks as pc

#: float32 against float64 on the same model: the scripted 2 s swing, torso (m)
TRAJECTORY_BOUND = pc.MJX_BOUND
#: the hook a turned wrist freed, 0.8 s after (m)
RELEASE_BOUND = 5e-3
#: contact forces of the same hanging state: N, against ~100 N per hook
FORCE_BOUND = 0.5


def test_scripted_trajectory_agrees_with_the_c_engine(robot):
    r = pc.sim_to_sim(robot, engines=("mjx", "mujoco"), bound=TRAJECTORY_BOUND)
    assert r.figures["torso_swing_x_m"] > 0.08  # the trajectory really moves the robot
    assert r.figures["torso_diff_max_m"] <= TRAJECTORY_BOUND, r.figures
    assert r.figures["hook_diff_max_m"] <= TRAJECTORY_BOUND, r.figures
    assert r.figures["joint_diff_max_rad"] <= 0.01, r.figures
    assert r.passed


def _hang(name, robot):
    eng = make_engine(name, robot, resolve_course("hw4"), num_envs=3)
    # one bar, two adjacent bars, and the right wrist turning back (the paper's release)
    eng.reset_hanging([0, 1, 2], [0, 1, 2], [0, 2, 3])
    pose = eng.hanging_pose(2, 2, 3)
    q = pose.q.copy()
    q[9] -= 1.7
    for _ in range(40):
        eng.step(np.stack([eng.q_target[0], eng.q_target[1], q]))
    return eng


def test_contact_read_back_agrees_with_the_c_engine(robot):
    mjx, ref = _hang("mjx", robot), _hang("mujoco", robot)
    a, b = mjx.state, ref.state
    np.testing.assert_array_equal(a.hook_touch, b.hook_touch)
    np.testing.assert_array_equal(a.hook_engaged, b.hook_engaged)
    np.testing.assert_array_equal(a.hook_bar, b.hook_bar)
    np.testing.assert_allclose(a.hook_force, b.hook_force, atol=FORCE_BOUND)
    np.testing.assert_allclose(a.tau[:2], b.tau[:2], atol=0.05)
    np.testing.assert_allclose(a.hook_pos[:2], b.hook_pos[:2], atol=TRAJECTORY_BOUND)
    np.testing.assert_allclose(a.base_ang_vel[:2], b.base_ang_vel[:2], atol=0.005)
    # the release is a contact event: the freed hook's world agrees less closely
    np.testing.assert_allclose(a.tau[2], b.tau[2], atol=0.25)  # 1 % of the motor limit
    np.testing.assert_allclose(a.hook_pos[2], b.hook_pos[2], atol=RELEASE_BOUND)
    np.testing.assert_allclose(a.base_ang_vel[2], b.base_ang_vel[2], atol=0.05)
    assert a.hook_bar[1].tolist() == [1, 2]  # the hooks hold the bars they were put on
    assert a.q[2, 9] < mjx.hanging_pose(2, 2, 3).q[9] - 1.0  # world 2's right wrist turned
    assert np.abs(a.hook_force[0, :, 2]).sum() > 0.9 * 9.81 * robot.total_mass


def test_randomised_inertials_match_mujocos_derived_constants(robot):
    from brachia_cli.engines.mujoco_engine import MujocoEngine

    mjx = make_engine("mjx", robot, resolve_course("hw4"), num_envs=2)
    ref = MujocoEngine(robot, resolve_course("hw4"), num_envs=2)
    rng = np.random.default_rng(0)
    masses = np.array([[link.mass for link in robot.links]] * 2) * rng.uniform(0.8, 1.2, (2, 1))
    coms = np.array([[link.com for link in robot.links]] * 2) + 0.01
    for eng in (mjx, ref):
        eng.set_link_inertials([1], masses=masses[1:], coms=coms[1:])
    m = ref.models[1]
    body = mjx._link_body
    for name in ("body_mass", "body_ipos", "body_subtreemass"):
        np.testing.assert_allclose(mjx.fields[name][1][body], getattr(m, name)[body],
                                   rtol=1e-6, err_msg=name)
    np.testing.assert_allclose(mjx.fields["dof_invweight0"][1], m.dof_invweight0, rtol=1e-6)
    # world 0 kept the nominal robot, and the host model is left as it was built
    np.testing.assert_allclose(mjx.fields["body_mass"][0], mjx._nominal_mass)
    np.testing.assert_allclose(mjx._host_model.body_mass, mjx._nominal_mass)


def test_small_batches_share_one_compiled_program(robot):
    before = len(_PROGRAMS)
    engines = [make_engine("mjx", robot, resolve_course("hw4"), num_envs=n)
               for n in (1, MIN_WORLDS - 1)]
    assert len(_PROGRAMS) <= before + 1
    assert engines[0]._period is engines[1]._period
    for eng in engines:  # the padding worlds are not reported
        assert eng.state.q.shape == (eng.num_envs, 10)


@pytest.mark.parametrize("device, message", [
    ("tpu", "is not cpu, cuda or cuda:K"),
    ("cuda", "JAX sees no gpu device"),
    ("cpu:3", "only 1 cpu device"),
])
def test_a_device_it_cannot_use_is_a_clear_error(robot, device, message):
    with pytest.raises(BrachiaError, match=message):
        make_engine("mjx", robot, resolve_course("hw4"), config=EngineConfig(device=device))


def test_more_worlds_than_the_cpu_backend_runs_is_a_clear_error(robot):
    with pytest.raises(BrachiaError, match="use --engine mujoco on a CPU"):
        make_engine("mjx", robot, resolve_course("hw4"), num_envs=MAX_CPU_WORLDS + 1)


def test_the_python_pd_path_is_refused_with_the_engine_that_has_it(robot):
    with pytest.raises(BrachiaError, match="needs --engine mujoco"):
        make_engine("mjx", robot, resolve_course("hw4"), config=EngineConfig(pd="python"))


@pytest.mark.slow
def test_a_training_course_of_12_bars_agrees_with_the_c_engine(robot):
    """The broadphase (48 nearest pairs per type, 64 deepest contacts) on the training
    courses: the scripted swing from a hang in the middle of 12 bars."""
    from brachia_cli.task.config import TaskConfig
    from brachia_cli.task.env import training_courses

    course = training_courses(TaskConfig(), 1)[0]
    recs = {}
    for name in ("mjx", "mujoco"):
        eng = make_engine(name, robot, course, num_envs=1)
        eng.reset_hanging([0], 5, 6)
        recs[name] = pc._run(eng, pc.scripted_trajectory(robot, eng.config.policy_dt, 4.0))
    diff = np.linalg.norm(recs["mjx"]["base_pos"] - recs["mujoco"]["base_pos"], axis=1)
    assert diff.max() <= TRAJECTORY_BOUND, diff.max()
    np.testing.assert_array_equal(recs["mjx"]["bar"], recs["mujoco"]["bar"])
