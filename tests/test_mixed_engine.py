"""A mix of engines (``mujoco=3+pybullet=1``): each engine's share of the envs in a worker
process of its own, one batch for the task; each slice steps exactly as that engine alone
does, and ``brachia train --engine A=3+B=1`` trains on it end to end."""

import json

import numpy as np
import pytest
import torch
from click.testing import CliRunner

from brachia_cli.cli import cli
from brachia_cli.course.resolve import resolve_course
from brachia_cli.engines import make_engine
from brachia_cli.engines.mixed import mix_counts, parse_mix
from brachia_cli.engines.workers import WorkerEngine
from brachia_cli.errors import BrachiaError


def test_a_mix_names_engines_and_shares_and_splits_the_envs_by_them():
    assert parse_mix("mujoco=3+pybullet=1") == [("mujoco", 3), ("pybullet", 1)]
    assert parse_mix("mujoco+pybullet") == [("mujoco", 1), ("pybullet", 1)]
    assert mix_counts([("mujoco", 3), ("pybullet", 1)], 256) == [192, 64]
    assert mix_counts([("mujoco", 3), ("pybullet", 1)], 5) == [4, 1]
    assert mix_counts([("mujoco", 99), ("pybullet", 1)], 4) == [3, 1]  # each at least one
    for n in range(2, 40):
        counts = mix_counts([("mujoco", 2), ("pybullet", 1)], n)
        assert sum(counts) == n and min(counts) >= 1
    for bad, says in (("mujoco=0+pybullet", "not ENGINE or ENGINE=SHARE"),
                      ("mujoco+mujoco", "two or more different engines"),
                      ("mujoco+bullet", "unknown engine 'bullet'"),
                      ("mujoco=x+pybullet", "not ENGINE or ENGINE=SHARE")):
        with pytest.raises(BrachiaError, match=says):
            parse_mix(bad)
    with pytest.raises(BrachiaError, match="1 envs cannot give each of its 2 engines one"):
        mix_counts([("mujoco", 1), ("pybullet", 1)], 1)


def _states_equal(a, b, rows, when):
    for name in a.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(a, name)[rows], getattr(b, name),
                                      err_msg=f"{name} at {when}")


def test_each_slice_of_a_mix_steps_exactly_as_its_engine_alone(robot):
    course = resolve_course("hw4")
    mix = make_engine("mujoco=1+pybullet=1", robot, course, num_envs=4)
    alone = {"mujoco": make_engine("mujoco", robot, course, num_envs=2),
             "pybullet": make_engine("pybullet", robot, course, num_envs=2)}
    try:
        assert isinstance(mix, WorkerEngine) and mix.name == "mujoco=1+pybullet=1"
        assert [mix.engine_of(e) for e in range(4)] == ["mujoco"] * 2 + ["pybullet"] * 2
        rows = {"mujoco": slice(0, 2), "pybullet": slice(2, 4)}
        mix.reset_hanging(np.arange(4), [0, 1, 0, 1], [0, 1, 1, 1])
        mix.set_friction([1, 3], [0.6, 0.6])
        alone["mujoco"].reset_hanging(np.arange(2), [0, 1], [0, 1])
        alone["pybullet"].reset_hanging(np.arange(2), [0, 1], [1, 1])
        for eng in alone.values():
            eng.set_friction([1], [0.6])
        for name, eng in alone.items():
            _states_equal(mix.state, eng.state, rows[name], f"{name} reset")
        rng = np.random.default_rng(3)
        base = mix.q_target.copy()
        for step in range(10):
            target = base + rng.uniform(-0.2, 0.2, base.shape)
            mix.step(target)
            for name, eng in alone.items():
                eng.step(target[rows[name]])
                _states_equal(mix.state, eng.state, rows[name], f"{name} step {step}")
        with pytest.raises(BrachiaError, match=r"env 4 outside 0-3"):
            mix.engine_of(4)
    finally:
        mix.close()
        for eng in alone.values():
            eng.close()


def test_brachia_train_on_a_mix_of_engines(tmp_path):
    runs = tmp_path / "runs"
    result = CliRunner().invoke(cli, [
        "train", "--engine", "mujoco=1+pybullet=1", "--num-envs", "4", "--iterations", "1",
        "--runs-dir", str(runs), "--run-name", "mixed", "--threads", "1"],
        catch_exceptions=False)
    assert result.exit_code == 0, result.output
    rows = [json.loads(x) for x in (runs / "mixed" / "metrics.jsonl").read_text().splitlines()]
    assert len(rows) == 1 and rows[0]["samples_per_s"] > 0
    saved = torch.load(runs / "mixed" / "checkpoints" / "latest.pt", weights_only=True)
    assert saved["infos"]["train_config"]["engine"] == "mujoco=1+pybullet=1"
    bad = CliRunner().invoke(cli, ["train", "--engine", "mujoco+bullet", "--iterations", "1"])
    assert bad.exit_code == 2 and "unknown engine 'bullet'" in bad.output
    assert "Traceback" not in bad.output
