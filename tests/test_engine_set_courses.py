"""``Engine.set_courses``: an env's bars replaced between episodes, in every engine that
trains, and the robot then hangs from the new bars and finds nothing where the old were."""

import dataclasses
import importlib.util

import mujoco
import numpy as np
import pytest

from brachia_cli.builtin.courses import perturbed
from brachia_cli.course.model import Course, EndCaps
from brachia_cli.course.resolve import resolve_course
from brachia_cli.engines import EngineConfig, make_engine
from brachia_cli.engines.mujoco_engine import build_spec
from brachia_cli.errors import BrachiaError

#: (engine, pd) of every adapter that trains on the CPU
TRAINING = [("mujoco", "engine"), ("mujoco", "python"), ("pybullet", "engine")]


def _engine(robot, name, pd, courses, n, **kw):
    return make_engine(name, robot, courses, num_envs=n, config=EngineConfig(pd=pd, **kw))


def _moved(course: Course, shift, sizes=False) -> Course:
    """``course`` translated by ``shift``; with ``sizes`` its bars 25 to 40 mm thick, of
    other lengths and caps (the same bar count, so a fresh build has the same layout)."""
    bars = []
    for b, bar in enumerate(course.bars):
        bar = dataclasses.replace(bar, center=tuple(np.add(bar.center, shift).tolist()))
        if sizes:
            bar = dataclasses.replace(bar, diameter=0.025 + 0.005 * b, length=1.0 + 0.1 * b,
                                      end_caps=EndCaps(diameter=0.1, thickness=0.015))
        bars.append(bar)
    return Course(name=f"{course.name}-moved", bars=tuple(bars))


def _new_course(sizes=False) -> Course:
    """Four bars 0.7 m to the left, 0.3 m higher and 0.2 m on, each turned and spaced
    at random (the perturbed course's noise): nowhere near hw4's bars."""
    return _moved(perturbed(num_bars=4, seed=11), (0.2, 0.7, 0.3), sizes=sizes)


def _model_arrays(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    """Every array field of a model but the name tables (the model's name has the
    course's in it)."""
    out = {}
    for name in dir(model):
        value = getattr(model, name)
        if isinstance(value, np.ndarray) and not name.startswith(("_", "name", "paths")):
            out[name] = value
    return out


def test_mujoco_model_after_set_courses_is_the_model_a_build_on_that_course_has(robot):
    hw4, new = resolve_course("hw4"), _new_course(sizes=True)
    eng = _engine(robot, "mujoco", "engine", hw4, 2)
    before = {k: v.copy() for k, v in _model_arrays(eng.models[0]).items()}
    eng.set_courses([1], [new])
    fresh = _model_arrays(build_spec(robot, new, eng.config, num_bars=4).compile())
    moved = _model_arrays(eng.models[1])
    changed = []
    for name, want in fresh.items():
        assert moved[name].shape == want.shape, name
        np.testing.assert_allclose(moved[name], want, rtol=0, atol=1e-12, err_msg=name)
        changed += [name] if not np.array_equal(before[name], want) else []
    # the fields a course changes, the bounding-volume hierarchy among them
    assert {"geom_pos", "geom_quat", "geom_size", "geom_aabb", "geom_rbound",
            "bvh_aabb"} <= set(changed)
    for name, value in _model_arrays(eng.models[0]).items():  # env 0 is left alone
        np.testing.assert_array_equal(value, before[name], err_msg=name)
    eng.close()


@pytest.mark.parametrize("name, pd", TRAINING)
def test_a_moved_course_steps_as_an_engine_built_on_it(robot, name, pd):
    new = _new_course(sizes=name == "mujoco")  # PyBullet keeps its bars' sizes
    built = _engine(robot, name, pd, new, 1)
    moved = _engine(robot, name, pd, resolve_course("hw4"), 1)
    moved.set_courses(0, new)
    rng = np.random.default_rng(2)
    for eng in (built, moved):
        eng.reset_hanging([0], 1, 2)
    base = built.q_target.copy()
    for _ in range(25):
        target = base + rng.normal(0.0, 0.1, base.shape)
        a, b = built.step(target), moved.step(target)
        for field in a.__dataclass_fields__:  # bit for bit
            np.testing.assert_array_equal(getattr(b, field), getattr(a, field), err_msg=field)
    assert b.hook_engaged.all()
    built.close()
    moved.close()


@pytest.mark.parametrize("name, pd", TRAINING)
def test_the_robot_hangs_from_the_new_bars_and_not_where_the_old_were(robot, name, pd):
    hw4, new = resolve_course("hw4"), _new_course(sizes=name == "mujoco")
    eng = _engine(robot, name, pd, hw4, 2)
    old_pose = eng.hanging_pose(1, 1, 2)  # seated on hw4's bars 1 and 2
    eng.set_courses([1], new)
    assert eng.courses[1] is new and eng.courses[0] is hw4
    np.testing.assert_array_equal(eng.bar_centre[1], [bar.center for bar in new.bars])
    np.testing.assert_array_equal(eng.bar_radius[1], [bar.radius for bar in new.bars])
    eng.reset_hanging([0, 1], [1, 1], [2, 2])
    start = eng.state.base_pos.copy()
    for _ in range(25):  # the targets stay the hanging pose
        s = eng.step()
    assert s.hook_engaged.all()
    np.testing.assert_array_equal(s.hook_bar, [[1, 2], [1, 2]])
    assert np.all(start[:, 2] - s.base_pos[:, 2] < 0.05)  # hanging (0.5 s falling: 1.2 m)
    assert np.linalg.norm(s.base_pos[1, :2] - s.base_pos[0, :2]) > 0.6  # on the new bars
    # the old pose in both envs: env 0 (hw4) still hangs, env 1 finds no bar there
    eng.reset([0, 1], np.stack([old_pose.base_pos] * 2), np.stack([old_pose.base_quat] * 2),
              np.stack([old_pose.q] * 2))
    for _ in range(10):
        s = eng.step()
    assert s.hook_engaged[0].all() and not s.hook_touch[1].any()
    np.testing.assert_array_equal(s.hook_bar[1], [-1, -1])
    assert start[0, 2] - s.base_pos[1, 2] > 0.05  # 0.2 s of free fall: 0.2 m
    eng.close()


@pytest.mark.parametrize("name, pd", [("mujoco", "engine"), ("pybullet", "engine")])
def test_a_course_may_use_the_padding_an_engine_was_built_with(robot, name, pd):
    """Env 0 is built on hw4 (4 bars) beside flat400 (40): a 6-bar course fills two of
    its padding slots, which hold the robot; a 3-bar course then leaves bars 3-5 inert."""
    hw4, flat = resolve_course("hw4"), resolve_course("flat400")
    eng = _engine(robot, name, pd, [hw4, flat], 2)
    six = _moved(perturbed(num_bars=6, seed=4), (0.0, -0.5, 0.1))
    eng.set_courses(0, six)
    eng.reset_hanging([0, 1], [4, 4], [5, 5])
    for _ in range(25):
        s = eng.step()
    assert s.hook_engaged.all()
    np.testing.assert_array_equal(s.hook_bar, [[4, 5], [4, 5]])
    pose = eng.hanging_pose(0, 4, 5)
    eng.set_courses([0], [Course(name="three", bars=six.bars[:3])])
    assert eng.bar_radius[0, 3:].max() == 0.0  # padding rows, as at build
    eng.reset([0], pose.base_pos[None], pose.base_quat[None], pose.q[None])
    for _ in range(10):
        s = eng.step()
    assert not s.hook_touch[0].any() and s.base_pos[0, 2] < pose.base_pos[2] - 0.05
    eng.close()


@pytest.mark.parametrize("name", ["mujoco", "pybullet"])
def test_setting_the_same_courses_changes_no_trajectory(robot, name):
    hw4 = resolve_course("hw4")
    plain, reset = (make_engine(name, robot, hw4, num_envs=2) for _ in range(2))
    reset.set_courses([0, 1], hw4)
    rng = np.random.default_rng(5)
    for eng in (plain, reset):
        eng.reset_hanging([0, 1], [0, 1], [1, 2])
    base = plain.q_target.copy()
    for _ in range(20):
        target = base + rng.normal(0.0, 0.1, base.shape)
        a, b = plain.step(target), reset.step(target)
        for field in a.__dataclass_fields__:
            np.testing.assert_array_equal(getattr(b, field), getattr(a, field), err_msg=field)
    plain.close()
    reset.close()


def test_set_courses_through_worker_processes(robot):
    hw4, new = resolve_course("hw4"), _new_course()
    one = make_engine("pybullet", robot, hw4, num_envs=4)
    two = make_engine("pybullet", robot, hw4, num_envs=4, config=EngineConfig(workers=2))
    try:
        for eng in (one, two):
            eng.set_courses([1, 2], [new, new])  # one env in each worker
            eng.reset_hanging(np.arange(4), 1, 2)
        np.testing.assert_array_equal(two.bar_centre, one.bar_centre)
        assert [c.name for c in two.courses] == ["hw4", new.name, new.name, "hw4"]
        for _ in range(15):
            a, b = one.step(), two.step()
            for field in a.__dataclass_fields__:
                np.testing.assert_array_equal(getattr(b, field), getattr(a, field),
                                              err_msg=field)
        assert b.hook_engaged.all()
        assert np.linalg.norm(b.base_pos[1, :2] - b.base_pos[0, :2]) > 0.6
        # the worker's own engine names its env by its local id
        with pytest.raises(BrachiaError, match=r"worker 1 \(envs 2-3, .* env 1 bar 0: course"):
            two.set_courses([3], _moved(hw4, (0.0, 0.0, 0.0), sizes=True))
    finally:
        one.close()
        two.close()


@pytest.mark.parametrize("name", ["mujoco", "pybullet"])
def test_more_bars_than_the_engine_was_built_for_is_one_clear_error(robot, name):
    eng = make_engine(name, robot, resolve_course("hw4"), num_envs=2)
    with pytest.raises(BrachiaError) as err:
        eng.set_courses([1], [perturbed(num_bars=5)])
    message = str(err.value)
    assert "\n" not in message
    assert "env 1" in message and "'perturbed' has 5 bars" in message and "1 to 4" in message
    with pytest.raises(BrachiaError, match="2 courses given for 1 environments"):
        eng.set_courses([0], [resolve_course("hw4")] * 2)
    with pytest.raises(BrachiaError, match=r"env ids \[2\] outside 0-1"):
        eng.set_courses([2], resolve_course("hw4"))
    assert eng.courses[1].name == "hw4"  # nothing changed
    eng.close()


def test_pybullet_refuses_a_bar_of_another_size_before_moving_anything(robot):
    hw4 = resolve_course("hw4")
    eng = make_engine("pybullet", robot, hw4, num_envs=2)
    thick = _moved(hw4, (0.0, 1.0, 0.0))
    thick = dataclasses.replace(thick, bars=(*thick.bars[:3],
                                             dataclasses.replace(thick.bars[3], diameter=0.04)))
    with pytest.raises(BrachiaError, match=r"env 0 bar 3: course 'hw4-moved' has a bar of "
                                           r"0\.04/1\.2/0\.09/0\.02 m .* engine's is "
                                           r"0\.03/1\.2/0\.09/0\.02 m; PyBullet cannot resize"):
        eng.set_courses([0, 1], thick)
    assert [c.name for c in eng.courses] == ["hw4", "hw4"]
    eng.reset_hanging([0, 1], 1, 2)  # env 0's bars did not move either
    for _ in range(10):
        s = eng.step()
    assert s.hook_engaged.all()
    eng.close()


@pytest.mark.skipif(importlib.util.find_spec("jax") is None, reason="jax is not installed")
@pytest.mark.slow  # building the MJX model compiles JAX: about 20 s
def test_mjx_refuses_set_courses(robot):
    eng = make_engine("mjx", robot, resolve_course("hw4"), num_envs=2)
    with pytest.raises(BrachiaError, match="engine mjx cannot change an env's course"):
        eng.set_courses([0], _new_course())
    eng.close()
