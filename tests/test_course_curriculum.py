"""The training courses' curriculum: its config, the parameters drawn at each level, the
levels' moves (legged_gym's rule), its log and its state for a resume."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import yaml

from brachia_cli.errors import BrachiaError
from brachia_cli.task.config import TaskConfig, load_task_config
from brachia_cli.task.course_curriculum import (
    LOWEST_BAR_M,
    CourseCurriculum,
    CourseCurriculumConfig,
)

CFG = CourseCurriculumConfig(levels=5)


def curriculum(cfg=CFG, n=8, seed=0):
    return CourseCurriculum(cfg, n, num_bars=12, bar_spacing=0.4, seed=seed)


def test_level_zero_is_the_specs_straight_perturbed_course_and_the_top_its_bounds():
    c = curriculum()
    low = [c.params(0) for _ in range(50)]
    assert all(p["turn"] == 0 and p["climb"] == 0 and p["spacing"] == 0.4
               for p in low)
    assert {p["spacing_noise"] for p in low} == {0.02}
    assert {p["height_noise"] for p in low} == {0.04} and {p["yaw_noise"] for p in low} == {0.2}
    top = [c.params(4) for _ in range(400)]
    turns = np.array([p["turn"] for p in top])
    climbs = np.array([p["climb"] for p in top])
    assert np.abs(turns).max() <= CFG.turn_per_bar and np.abs(climbs).max() <= CFG.climb_per_bar
    # both directions, and near the bounds
    assert turns.min() < -0.9 * CFG.turn_per_bar and turns.max() > 0.9 * CFG.turn_per_bar
    assert climbs.min() < -0.9 * CFG.climb_per_bar and climbs.max() > 0.9 * CFG.climb_per_bar
    assert {p["height_noise"] for p in top} == {0.06} and {p["yaw_noise"] for p in top} == {0.3}
    diameters = [p["bar_diameter"] for p in top]
    assert 0.025 <= min(diameters) < 0.027 and 0.038 < max(diameters) <= 0.040
    assert len({p["seed"] for p in top}) == len(top)
    # each env's courses keep the diameter drawn for it
    assert {b.diameter for b in c.draw([3, 3])[0].bars} == {c.diameters[3]}
    assert len(set(c.diameters)) == len(c.diameters)


def test_a_descending_course_starts_high_enough_for_its_last_bar():
    c = curriculum()
    for p in (c.params(4) for _ in range(200)):
        last = p["height"] + math.tan(p["climb"]) * p["spacing"] * 11
        assert min(p["height"], last) == pytest.approx(LOWEST_BAR_M, abs=1e-9)
    # and the course drawn from them: its lowest bar within the noise of it
    for course in c.draw(range(8)):
        assert min(b.center[2] for b in course.bars) > LOWEST_BAR_M - 0.1


def test_levels_move_up_on_a_traverse_down_on_a_failure_and_from_the_top_at_random():
    c = curriculum(n=6)
    c.levels[:] = [0, 2, 2, 2, 4, 0]
    # reached 9 of 10 (up), 5 of 10 failed (stays: above demote), 2 of 10 failed (down),
    # 3 of 10 timed out (stays), 10 of 10 at the top (random level), 0 failed at 0 (stays)
    c.update(np.arange(6), bars_reached=[9, 5, 2, 3, 10, 0], bars_ahead=[10] * 6,
             failed=[False, True, True, False, False, True])
    assert c.levels[:4].tolist() == [1, 2, 1, 2] and c.levels[5] == 0
    assert 0 <= c.levels[4] <= 4
    record = c.record()
    assert record["course_moves"] == {"up": 1, "down": 1, "top": 1}
    assert len(record["course_levels"]) == 5 and sum(record["course_levels"]) == 1.0
    assert record["course_level_mean"] == pytest.approx(c.levels.mean())
    assert c.record()["course_moves"]["up"] == 0  # counted since the last record


def test_the_top_does_not_empty_the_lower_levels():
    """Envs that always traverse climb to the top and are sent back at random: every
    level keeps at least 5 % of them instead of all piling up at the top (they climb
    back, so the higher levels hold more)."""
    c = curriculum(n=400)
    for _ in range(60):
        c.update(np.arange(400), [10] * 400, [10] * 400, [False] * 400)
    counts = np.bincount(c.levels, minlength=5)
    assert (counts >= 0.05 * 400).all() and counts[-1] < 0.5 * 400, counts


def test_its_state_resumes_the_levels_and_the_draws():
    a = curriculum(seed=3)
    a.update(np.arange(8), [10] * 8, [10] * 8, [False] * 8)
    a.params(2)
    b = curriculum(seed=3)
    b.load_state_dict(yaml.safe_load(yaml.safe_dump(a.state_dict())))
    assert b.levels.tolist() == a.levels.tolist()
    assert b.params(3) == a.params(3)
    with pytest.raises(BrachiaError, match="the checkpoint has 8 envs' levels, this run 4"):
        curriculum(n=4).load_state_dict(a.state_dict())


def _task_file(tmp_path, fields):
    path = tmp_path / "task.yaml"
    path.write_text(yaml.safe_dump({"format": "brachia-task", "version": 1,
                                    "task": {"course_curriculum": fields}}))
    return path


def test_a_task_file_sets_the_curriculum_and_a_saved_config_without_it_has_it_off(tmp_path):
    cfg = load_task_config(_task_file(tmp_path, {"levels": 10, "diameter": [0.03, 0.035]}))
    assert cfg.course_curriculum == replace(CourseCurriculumConfig(), levels=10,
                                            diameter=(0.03, 0.035))
    saved = TaskConfig().to_dict()
    saved.pop("course_curriculum")
    assert TaskConfig.from_dict(saved).course_curriculum.levels == 0


@pytest.mark.parametrize("fields, message", [
    ({"levels": -1}, "'course_curriculum.levels': -1 must be a whole number >= 0"),
    ({"levels": 4, "start_level": 4}, "must be below levels (4)"),
    ({"climb_per_bar": 0.9}, "must be under 45 degrees"),
    ({"diameter": [0.04, 0.03]}, "'course_curriculum.diameter'"),
    ({"demote": 0.9}, "must not exceed promote"),
    ({"levels": 3, "generator": "nope"}, "is not a course generator; available:"),
])
def test_a_bad_curriculum_field_is_a_one_line_error_naming_it(tmp_path, fields, message):
    path = _task_file(tmp_path, fields)
    with pytest.raises(BrachiaError) as err:
        load_task_config(path)
    assert message in str(err.value) and str(path) in str(err.value)
    assert "\n" not in str(err.value)


# --------------------------------------------------------------- in the training env
@pytest.fixture(scope="module")
def rewards():
    from brachia_cli.task.rewards import load_reward_config

    return load_reward_config(reward="wgrl-d")


@pytest.mark.parametrize("engine", ["mujoco", "pybullet"])
def test_the_training_env_redraws_each_reset_envs_course_and_hangs_on_it(robot, rewards,
                                                                           engine):
    """Every env starts on a course drawn at its level; an env that is reset gets a new
    one, in the engine and in the task's tables, and hangs from its new bars; the others
    keep theirs; its level moves with its episode, and the log carries the levels."""
    import torch

    from brachia_cli.task.env import BrachiationEnv

    cfg = TaskConfig(observation_noise=False, mid_reach_prob=0.0,
                     course_curriculum=CourseCurriculumConfig(levels=3, start_level=2))
    env = BrachiationEnv(robot, rewards, cfg, num_envs=4, engine=engine)
    try:
        assert env.course_curriculum is not None
        names = [c.name for c in env.engine.courses]
        assert all(n.startswith("curriculum-l") for n in names)
        before = env.bar_centre.clone()
        env.course_curriculum.levels[:] = [2, 2, 2, 2]
        env.bars_reached[:] = torch.tensor([0.0, 0.0, 9.0, 9.0])
        env.terminated[:] = torch.tensor([True, False, False, False])
        env._move_course_levels(torch.tensor([0, 2]))  # a failure (down), a traverse (top)
        assert env.course_curriculum.levels[0] == 1
        env.terminated[:] = False
        env.reset_idx(torch.tensor([0, 2]))
        after = env.bar_centre
        assert not torch.allclose(after[0], before[0]) and not torch.allclose(after[2], before[2])
        assert torch.equal(after[1], before[1]) and torch.equal(after[3], before[3])
        for e in (0, 2):  # the task's tables are the engine's new course
            bars = env.engine.courses[e].bars
            assert env.engine.courses[e].name != names[e]
            assert after[e, :len(bars)].numpy() == pytest.approx(
                np.array([b.center for b in bars]), abs=1e-6)
            assert env.bar_diameter[e, 0].item() == pytest.approx(bars[0].diameter, abs=1e-6)
            # each env keeps its diameter (PyBullet cannot resize a bar)
            assert bars[0].diameter == pytest.approx(env.course_curriculum.diameters[e])
        for _ in range(25):  # the hooks settle onto the new bars
            env.step(torch.zeros(4, 10))
        assert env.hook_engaged.all() and not env.terminated.any()
        assert (env.hook_bar[0] == env.start_bar[0]).any()
        log = env._episode_log(torch.tensor([0]))
        assert log["Episode/course_level"] == env.course_curriculum.levels[0]
    finally:
        env.close()


def test_evaluation_courses_are_never_redrawn(robot, rewards):
    from brachia_cli.course.resolve import resolve_course
    from brachia_cli.task.env import BrachiationEnv

    cfg = TaskConfig(course_curriculum=CourseCurriculumConfig(levels=3))
    env = BrachiationEnv(robot, rewards, cfg, num_envs=2, engine="mujoco",
                         courses=resolve_course("flat400"))
    try:
        assert env.course_curriculum is None
    finally:
        env.close()


def test_brachia_train_with_the_curriculum_logs_the_levels_and_brachia_plot_draws_them(
        tmp_path):
    """End to end from the CLI: a task file turns the curriculum on; the run's metrics
    carry the level distribution, its config records the curriculum, and `brachia plot
    course-levels` draws it. A run without it is a one-line error."""
    import json

    from click.testing import CliRunner

    from brachia_cli.cli import cli

    task = tmp_path / "task.yaml"
    task.write_text(yaml.safe_dump({"format": "brachia-task", "version": 1, "task": {
        "course_curriculum": {"levels": 4, "start_level": 1}}}))
    runs = tmp_path / "runs"
    for name, extra in (("levels", ["--task-config", str(task)]), ("plain", [])):
        r = CliRunner().invoke(cli, ["train", "--engine", "mujoco", "--num-envs", "4",
                                     "--iterations", "2", "--runs-dir", str(runs),
                                     "--run-name", name, *extra], catch_exceptions=False)
        assert r.exit_code == 0, r.output
    rows = [json.loads(x) for x in (runs / "levels" / "metrics.jsonl").read_text().splitlines()]
    assert rows and all(len(row["course_levels"]) == 4 for row in rows)
    assert all(sum(row["course_levels"]) == pytest.approx(1.0) for row in rows)
    config = yaml.safe_load((runs / "levels" / "config.yaml").read_text())
    assert config["task"]["course_curriculum"]["levels"] == 4
    out = tmp_path / "levels.png"
    r = CliRunner().invoke(cli, ["plot", "course-levels", str(runs / "levels"), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert out.stat().st_size > 10_000
    r = CliRunner().invoke(cli, ["plot", "course-levels", str(runs / "plain"), "-o", str(out)])
    assert r.exit_code != 0 and "did not train with the course curriculum" in r.output
    assert "Traceback" not in r.output
