"""Recipes as data (``brachia train --recipe``): the file format and its one-line errors,
the bundled recipes, ``brachia info recipes``, a recipe's stages trained in one run, a stop
rule, and a run stopped mid-stage and resumed with its boundary, carried weights and
curriculum where an uninterrupted run has them. Tiny runs: MuJoCo, 4 envs, a few
iterations each, one thread (a run repeats bit for bit under one thread plan)."""

from __future__ import annotations

import copy
import json
import os
import signal
from dataclasses import replace
from pathlib import Path

import pytest
import torch
import yaml
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brachia_cli.cli import cli
from brachia_cli.errors import BrachiaError
from brachia_cli.resources import CHECKOUT
from brachia_cli.task.config import TaskConfig
from brachia_cli.task.rewards import DEFAULT_REWARDS
from brachia_cli.train import recipe as recipes
from brachia_cli.train import run as run_module

TINY = ["--engine", "mujoco", "--num-envs", "4", "--threads", "1", "--log-every", "100"]
#: two stages of 3 iterations: the second changes reward file, column and PPO, so it is
#: built anew from the first's last checkpoint, with a fresh optimiser
TWO_STAGES = {
    "format": "brachia-recipe", "version": 1, "description": "two tiny stages",
    "stages": [
        {"name": "first", "task": "quickstart_task", "rewards": "quickstart_rewards",
         "iterations": 3},
        {"name": "second", "rewards": "wgrl", "reward_stage": 2, "iterations": 3,
         "learning_rate": 5e-4, "lr_schedule": "fixed", "init_std": 0.5,
         "carry": ["networks", "normalizers", "curriculum"]},
    ],
}


def brachia(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def write(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def metrics(run: Path) -> list[dict]:
    return [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]


def checkpoint(path: Path) -> dict:
    return torch.load(path, map_location="cpu", weights_only=True)


def one_line_error(result) -> str:
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.output, result.output
    return lines[0]


def same_tensors(a, b) -> bool:
    """Equal to the bit: nested dicts, lists and tensors."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same_tensors(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(same_tensors(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, torch.Tensor):
        return torch.equal(a, b)
    return a == b


# --------------------------------------------------------------------------- the files


def test_the_bundled_recipes_load_and_the_paper_is_table_iii_as_printed():
    assert {"default", "paper"} <= set(recipes.bundled_recipes())
    paper = recipes.resolve_recipe("paper")
    table_iii = yaml.safe_load(DEFAULT_REWARDS.read_text())
    assert [(s.name, s.iterations, s.reward_stage) for s in paper.stages] == \
        [("stage1", 4000, 1), ("stage2", 9000, 2)]
    assert all(s.rewards == table_iii for s in paper.stages)
    assert all(s.task == TaskConfig() for s in paper.stages)  # thresholds from 0.03
    assert paper.stages[0].task.waypoints.threshold_start == 0.03
    assert paper.stages[1].carry == recipes.CARRY and paper.most_iterations == 13000
    # the paper's stages train with the motors' line and the delay (the task defaults)
    for stage in paper.stages:
        assert stage.task.motors.torque_speed and stage.task.motors.command_delay == 1


def test_the_default_recipe_is_the_shipped_defaults_seven_runs_then_the_papers_stage_2():
    default = recipes.resolve_recipe("default")
    assert default.defaults == {"engine": "mujoco", "num_envs": 256}
    assert [s.iterations for s in default.stages] == [850, 2650, 1700, 2500, 1066, 1000,
                                                      1500, 9000]
    last = default.stages[-1]
    assert last.reward_stage == 2 and last.iterations == 9000
    # stage 8: stages 4-7's file with one change, the energy term's scale (10 J -> 30 J)
    refine, seven = last.rewards["terms"], default.stages[3].rewards["terms"]
    assert refine["mechanical_energy"]["params"] == {"scale": 30.0}
    assert seven["mechanical_energy"]["params"] == {"scale": 10.0}
    assert {k: v for k, v in refine.items() if k != "mechanical_energy"} == \
        {k: v for k, v in seven.items() if k != "mechanical_energy"}
    assert refine["mechanical_energy"]["weight"] == seven["mechanical_energy"]["weight"]
    # stages 1-7: the runs' motors (no line, no delay); stage 8: the motors on, its task
    # otherwise stage 7's
    for stage in default.stages[:7]:
        assert not stage.task.motors.torque_speed and stage.task.motors.command_delay == 0
        assert stage.task.randomization.command_delay is None
    assert last.task.motors.torque_speed and last.task.motors.command_delay == 1
    assert last.task.randomization.command_delay == (0, 2)
    assert replace(last.task, motors=default.stages[6].task.motors,
                   randomization=default.stages[6].task.randomization) == default.stages[6].task
    lineage = ["wgrl14-scratch-s0", "wgrl14-ft-s0", "wgrl15-swap-s3", "wgrl15-vel5lr-s0",
               "wgrl16-bound05-s0", "wgrl17-lr2e4-s1", "wgrl17-stop-s3"]
    if CHECKOUT is None or not (CHECKOUT / "lab" / "runs" / lineage[0]).is_dir():
        pytest.skip("the lineage's records are in the checkout's lab/")
    from brachia_cli.task.rewards import parse_reward_config

    for stage, name in zip(default.stages, lineage, strict=False):
        ran = yaml.safe_load((CHECKOUT / "lab" / "runs" / name / "config.yaml").read_text())
        # the runs predate the motor model: read back with the motors they had (no
        # line, no delay), and stages 1-7 train the same task, their motors included
        trained = TaskConfig.from_dict(ran["task"]).to_dict()
        assert stage.task.to_dict() == trained, name
        assert parse_reward_config(stage.rewards, name).to_dict() == ran["rewards"], name
        scfg = run_module.stage_config(
            run_module.TrainConfig(recipe=default.to_dict()), stage)
        for key in ("learning_rate", "schedule", "entropy_coef", "init_std"):
            assert getattr(scfg.ppo, key) == ran["ppo"][key], (name, key)
        carried_optimizer = "optimizer" in stage.carry
        assert carried_optimizer == bool(ran["init_optimizer"]), name
        assert ("networks" in stage.carry) == bool(ran["init_from"]), name


def test_a_recipe_file_names_its_files_relative_to_itself_or_bundled(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "task.yaml").write_text(
        "format: brachia-task\nversion: 1\ntask: {episode_s: 5.0}\n")
    data = copy.deepcopy(TWO_STAGES)
    data["stages"][0]["task"] = "mine/task.yaml"
    data["stages"][1]["until"] = {"metric": "episode.bars_reached", "at_least": 0.5,
                                  "over": 10}
    data["stages"][1]["max_iterations"] = 50
    del data["stages"][1]["iterations"]
    recipe = recipes.load_recipe(write(tmp_path / "r.yaml", data))
    first, second = recipe.stages
    assert recipe.name == "r" and first.task.episode_s == 5.0 and first.carry == ()
    assert second.until == recipes.StopRule("episode.bars_reached", 0.5, 10)
    assert second.most_iterations == 50 and recipe.most_iterations == 53
    assert recipes.Recipe.from_dict(json.loads(json.dumps(recipe.to_dict()))) == recipe


BAD_STAGES = [
    ({"stages": []}, "field 'stages'"),
    ({"version": 2}, "field 'version'"),
    ({"steps": 1}, "unknown field(s) steps"),
    ({"defaults": {"seed": 1}}, "field 'defaults.seed'"),
    ({"defaults": {"num_envs": 0}}, "field 'defaults.num_envs'"),
    ({0: {"name": "a b"}}, "field 'name'"),
    ({1: {"name": "first"}}, "names an earlier stage too"),
    ({0: {"rewards": "nowhere"}}, "field 'rewards': 'nowhere': no such file"),
    ({0: {"task": "nowhere.yaml"}}, "field 'task'"),
    ({0: {"reward_stage": 3}}, "field 'reward_stage'"),
    ({0: {"iterations": 0}}, "field 'iterations'"),
    ({0: {"iterations": None}}, "give 'iterations' or 'until'"),
    ({0: {"until": {"metric": "bars_reached", "at_least": 1, "over": 5}}},
     "give 'iterations' or 'until'"),
    ({0: {"iterations": None, "until": {"metric": "bars", "at_least": 1, "over": 5},
          "max_iterations": 9}}, "field 'until.metric'"),
    ({0: {"iterations": None, "until": {"metric": "bars_reached", "at_least": 1,
                                        "over": 5}}}, "needs its cap"),
    ({0: {"iterations": None, "until": {"metric": "waypoint_pass_rate.w6", "at_least": 1,
                                        "over": 5}, "max_iterations": 9}}, "until.metric"),
    ({0: {"iterations": None, "until": {"metric": "bars_reached", "at_least": 1,
                                        "over": 10}, "max_iterations": 9}},
     "field 'max_iterations'"),
    ({0: {"learning_rate": -1}}, "field 'learning_rate'"),
    ({0: {"lr_schedule": "cosine"}}, "field 'lr_schedule'"),
    ({0: {"lr_schedule": "fixed"}}, "fixed needs the stage's 'learning_rate'"),
    ({0: {"carry": ["networks"]}}, "the first stage has no stage before it"),
    ({1: {"carry": ["weights"]}}, "field 'carry'"),
    ({1: {"carry": ["optimizer"]}}, "carry networks too"),
    ({1: {"carry": ["curriculum"], "reset_std": True}}, "field 'reset_std'"),
    ({1: {"entropy": 0.0}}, "unknown field(s) entropy"),
    ({1: {"keep_best": 100}}, "field 'keep_best': must be a mapping with 'every'"),
    ({1: {"keep_best": {"episodes": 3}}}, "field 'keep_best': must be a mapping with 'every'"),
    ({1: {"keep_best": {"every": 0}}}, "field 'keep_best.every'"),
    ({1: {"keep_best": {"every": 5, "seconds": -1}}}, "field 'keep_best.seconds'"),
    ({1: {"keep_best": {"every": 5, "trials": 3}}}, "unknown field(s) trials"),
    ({1: {"keep_best": {"every": 5, "engines": ["mujoco", "gazebo"]}}},
     "field 'keep_best.engines'"),
    ({1: {"keep_best": {"every": 5, "engines": "mujoco"}}}, "field 'keep_best.engines'"),
    ({1: {"engine": "gazebo"}}, "field 'engine': unknown engine 'gazebo'"),
    ({1: {"engine": "mujoco=3+mujoco=1"}}, "field 'engine': engine mix"),
    ({1: {"engine": 3}}, "field 'engine': 3 must be an engine"),
]


@pytest.mark.parametrize("change, says", BAD_STAGES)
def test_a_malformed_recipe_is_one_line_naming_the_file_and_the_field(tmp_path, change, says):
    data = copy.deepcopy(TWO_STAGES)
    for key, value in change.items():
        if isinstance(key, int):
            data["stages"][key].update(value)
            data["stages"][key] = {k: v for k, v in data["stages"][key].items()
                                   if v is not None}
        else:
            data[key] = value
    path = write(tmp_path / "bad.yaml", data)
    with pytest.raises(BrachiaError) as err:
        recipes.load_recipe(path)
    message = str(err.value)
    assert message.startswith(str(path)) and says in message and "\n" not in message, message
    # and through the command: one red line, nothing written
    line = one_line_error(brachia("train", "--recipe", path, "--runs-dir", tmp_path / "runs"))
    assert says in line and not (tmp_path / "runs").exists()


VALUES = st.one_of(st.none(), st.booleans(), st.integers(-3, 5000),
                   st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
                   st.lists(st.sampled_from(list(recipes.CARRY) + ["x"]), max_size=5),
                   st.dictionaries(st.sampled_from(["metric", "at_least", "over", "x"]),
                                   st.one_of(st.integers(-1, 20), st.text(max_size=12),
                                             st.sampled_from(["bars_reached",
                                                              "episode.falls"])),
                                   max_size=4))


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(stage=st.integers(0, 1), key=st.sampled_from(list(recipes.STAGE_FIELDS) + ["oops"]),
       value=VALUES)
def test_any_field_value_parses_or_is_one_line_naming_the_file(tmp_path, stage, key, value):
    """Whatever one field of a stage holds, the parser gives a recipe or a one-line
    BrachiaError naming the file and the stage, never another exception."""
    data = copy.deepcopy(TWO_STAGES)
    data["stages"][stage][key] = value
    path = write(tmp_path / "any.yaml", data)
    try:
        parsed = recipes.load_recipe(path)
    except BrachiaError as exc:
        message = str(exc)
        assert message.startswith(f"{path}: stage {stage + 1}") and "\n" not in message, \
            message
        return
    assert len(parsed.stages) == 2 and all(s.most_iterations >= 1 for s in parsed.stages)


def test_info_recipes_lists_each_recipe_its_stages_and_total_iterations():
    result = brachia("info", "recipes")
    assert result.exit_code == 0, result.output
    out = " ".join(result.output.split())
    for words in ("paper", "default", "stage1", "stage2", "scratch", "refine",
                  "13000", "20266", "wgrl",
                  "stage 8 (refine) keeps its best checkpoint: 10 x 60 s on flat400 every 250",
                  "in mujoco and pybullet (the worse counts)"):
        assert words in out, words


# --------------------------------------------------------------------------- training


def train(tmp_path, name, recipe_file, *extra, stop_at=None, monkeypatch=None):
    """``brachia train --recipe`` into tmp_path/runs/NAME; with ``stop_at`` (and
    ``monkeypatch``), a SIGTERM is sent as iteration ``stop_at`` of this invocation
    completes (counted from its first), as a user's kill would arrive."""
    if stop_at is not None:
        real, calls = run_module._episode_means, []

        def stopping(extras):
            calls.append(1)
            if len(calls) == stop_at + 1:
                os.kill(os.getpid(), signal.SIGTERM)
            return real(extras)

        monkeypatch.setattr(run_module, "_episode_means", stopping)
    result = brachia("train", "--recipe", recipe_file, *TINY, "--runs-dir", tmp_path / "runs",
                     "--run-name", name, *extra)
    if stop_at is not None:
        monkeypatch.setattr(run_module, "_episode_means", real)
    return result


def resume(tmp_path, name, *extra):
    return brachia("train", "--resume", name, "--runs-dir", tmp_path / "runs", *extra)


@pytest.fixture
def carried(monkeypatch):
    """Every stage start's state right after its carry: (networks and optimiser as saved,
    the curriculum), in order."""
    seen = []
    real = run_module._carry

    def recording(runner, env, boundary, stage, cfg):
        real(runner, env, boundary, stage, cfg)
        seen.append({"alg": copy.deepcopy(runner.alg.save()),
                     "curriculum": copy.deepcopy(env.waypoints.state_dict()),
                     "boundary_iter": boundary["iter"], "stage": stage.name})

    monkeypatch.setattr(run_module, "_carry", recording)
    return seen


def test_a_two_stage_recipe_trains_in_one_run_folder_naming_each_stage(tmp_path, carried):
    recipe_file = write(tmp_path / "two.yaml", TWO_STAGES)
    result = train(tmp_path, "two", recipe_file)
    assert result.exit_code == 0, result.output
    assert "recipe two: 2 stages, 6 iterations" in result.output
    assert "finished: 6/6 iterations (stage 2/2 second)" in result.output
    run = tmp_path / "runs" / "two"
    rows = metrics(run)
    assert [(r["iteration"], r["stage_index"], r["stage_name"], r["stage"]) for r in rows] == \
        [(0, 1, "first", 1), (1, 1, "first", 1), (2, 1, "first", 1),
         (3, 2, "second", 2), (4, 2, "second", 2), (5, 2, "second", 2)]
    assert [r["learning_rate"] for r in rows[3:]] == [5e-4] * 3  # the stage's, fixed
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert config["recipe"]["name"] == "two" and len(config["recipe"]["stages"]) == 2
    assert config["stages"] == [
        {"stage": 1, "name": "first", "start_iteration": 0, "start_checkpoint": None},
        {"stage": 2, "name": "second", "start_iteration": 3,
         "start_checkpoint": "checkpoints/model_2.pt"}]
    # the top of config.yaml is the stage trained last: its reward file and PPO
    assert config["ppo"]["learning_rate"] == 5e-4 and config["ppo"]["init_std"] == 0.5
    assert Path(config["reward_config"]).name == "wgrl.yaml"
    assert config["rewards"]["terms"]["termination"]["weight"] == [-70.0, -70.0]
    # the first stage's task in the first stage's checkpoint, the second's in the last
    first = checkpoint(run / "checkpoints" / "model_2.pt")
    assert first["infos"]["train_config"]["task"]["episode_s"] == 8.0
    assert first["infos"]["stages"] == {"index": 0, "starts": [0], "window": []}
    last = checkpoint(run / "checkpoints" / "latest.pt")
    assert last["infos"]["train_config"]["task"]["episode_s"] == 20.0
    assert last["iter"] == 5 and last["infos"]["stages"]["starts"] == [0, 3]
    # what stage 2 carried: the networks and normalisers (the noise std capped at its
    # init_std), the curriculum; not the optimiser
    (start,) = carried
    assert start["boundary_iter"] == 2 and start["stage"] == "second"
    actor, before = start["alg"]["actor_state_dict"], first["actor_state_dict"]
    for key in before:
        if key == "distribution.std_param":
            assert torch.equal(actor[key], before[key].clamp(max=0.5))
            assert before[key].max() > 0.5
        else:
            assert torch.equal(actor[key], before[key]), key
    assert start["alg"]["optimizer_state_dict"]["state"] == {}  # a fresh Adam
    assert same_tensors(start["curriculum"], first["infos"]["env"]["waypoints"])


def test_a_stage_that_keeps_its_best_evaluates_the_hardware_start_in_that_stage_only(
        tmp_path):
    """``keep_best`` evaluates the stage's checkpoints from the hardware start every
    ``every`` iterations, logs each as ``start_eval`` and keeps the best as best.pt; the
    stage before it evaluates nothing. The run's record and a written recipe keep it."""
    data = copy.deepcopy(TWO_STAGES)
    data["stages"][1]["keep_best"] = {"every": 2, "episodes": 1, "seconds": 0.5,
                                      "course": "hw4", "engines": ["mujoco", "pybullet"]}
    recipe_file = write(tmp_path / "best.yaml", data)
    assert recipes.load_recipe(recipe_file).stages[1].keep_best == {
        "every": 2, "episodes": 1, "seconds": 0.5, "course": "hw4",
        "engines": ["mujoco", "pybullet"]}
    assert recipes.load_recipe(recipe_file).stages[0].keep_best is None
    result = train(tmp_path, "best", recipe_file)
    assert result.exit_code == 0, result.output
    run = tmp_path / "runs" / "best"
    evaluated = [(r["iteration"], r["stage_name"]) for r in metrics(run) if "start_eval" in r]
    assert evaluated == [(3, "second"), (5, "second")]  # (it + 1) % 2 == 0, stage 2 only
    rows = {r["iteration"]: r["start_eval"] for r in metrics(run) if "start_eval" in r}
    assert all(e["course"] == "hw4" and e["episodes"] == 1 and e["seconds"] == 0.5
               for e in rows.values())
    # both engines ran the trials; the worse engine's bars count
    for e in rows.values():
        assert set(e["engines"]) == {"mujoco", "pybullet"} and e["engine"] == "mujoco+pybullet"
        assert e["bars_reached_mean"] == min(r["bars_reached_mean"]
                                             for r in e["engines"].values())
        assert e["falls"] == sum(r["falls"] for r in e["engines"].values())
    best = json.loads((run / "checkpoints" / "best.json").read_text())
    assert best["iteration"] in (3, 5)
    assert checkpoint(run / "checkpoints" / "best.pt")["iter"] == best["iteration"]
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert config["recipe"]["stages"][1]["keep_best"]["every"] == 2
    assert "keep_best" not in config["recipe"]["stages"][0]
    again = recipes.Recipe.from_dict(config["recipe"])
    assert again.same_training(recipes.load_recipe(recipe_file))
    written = recipes.load_recipe(recipes.write_recipe(tmp_path / "out", again))
    assert written.stages[1].keep_best == again.stages[1].keep_best


def test_a_stage_trains_in_its_own_engine_and_the_stage_before_in_the_runs(tmp_path):
    """A stage's ``engine`` (here a mix) builds that stage's environment in it, the run's
    engine trains the stages without one, and the record, a written recipe and the
    hardware-start evaluation (each engine of the mix) keep it."""
    data = copy.deepcopy(TWO_STAGES)
    data["stages"][1]["engine"] = "mujoco=1+pybullet=1"
    data["stages"][1]["keep_best"] = {"every": 3, "episodes": 1, "seconds": 0.3,
                                      "course": "hw4"}
    recipe_file = write(tmp_path / "mixed.yaml", data)
    loaded = recipes.load_recipe(recipe_file)
    assert [s.engine for s in loaded.stages] == [None, "mujoco=1+pybullet=1"]
    built = []
    real = run_module.build_env

    def recording(cfg, *args, **kwargs):
        built.append(cfg.engine)
        return real(cfg, *args, **kwargs)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(run_module, "build_env", recording)
        result = train(tmp_path, "mixed", recipe_file)
    assert result.exit_code == 0, result.output
    assert built == ["mujoco", "mujoco=1+pybullet=1"]
    run = tmp_path / "runs" / "mixed"
    (evaluated,) = [r["start_eval"] for r in metrics(run) if "start_eval" in r]
    assert set(evaluated["engines"]) == {"mujoco", "pybullet"}
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert config["engine"] == "mujoco=1+pybullet=1"  # the top: the stage trained last
    assert "engine" not in config["recipe"]["stages"][0]
    again = recipes.Recipe.from_dict(config["recipe"])
    assert again.stages[1].engine == "mujoco=1+pybullet=1"
    written = recipes.load_recipe(recipes.write_recipe(tmp_path / "out", again))
    assert [s.engine for s in written.stages] == [None, "mujoco=1+pybullet=1"]
    # the same stages in place but for the engine are not in place
    same = replace(loaded.stages[1], engine=None, carry=tuple(recipes.CARRY))
    cfg = run_module.TrainConfig(recipe={"stages": []})
    assert run_module.in_place(cfg, same, same)
    assert not run_module.in_place(cfg, same, replace(same, engine="mujoco=1+pybullet=1"))


def test_the_stage_boundary_carried_weights_and_curriculum_survive_a_stop_and_resume(
        tmp_path, carried, monkeypatch):
    """An uninterrupted run A against the same run stopped by SIGTERM and resumed:
    B mid-stage 2, D on stage 1's last iteration (before the switch), C mid-stage 1."""
    recipe_file = write(tmp_path / "two.yaml", TWO_STAGES)
    assert train(tmp_path, "A", recipe_file).exit_code == 0
    (carry_a,) = carried
    runs = tmp_path / "runs"

    def stopped_then_resumed(name: str, stop_at: int) -> list:
        carried.clear()
        result = train(tmp_path, name, recipe_file, stop_at=stop_at, monkeypatch=monkeypatch)
        assert result.exit_code == 130 and "interrupted, saved" in result.output, \
            result.output
        assert checkpoint(runs / name / "checkpoints" / "latest.pt")["iter"] == stop_at
        result = resume(tmp_path, name)
        assert result.exit_code == 0 and "finished: 6/6 iterations" in result.output, \
            result.output
        return list(carried)

    rows_a = metrics(runs / "A")
    stages_a = yaml.safe_load((runs / "A" / "config.yaml").read_text())["stages"]
    for name, stop_at in (("B", 4), ("D", 2), ("C", 1)):
        carry = stopped_then_resumed(name, stop_at)
        rows = metrics(runs / name)
        # the boundary where A has it: every line's stage, and the stages' starts
        assert [(r["iteration"], r["stage_name"]) for r in rows] == \
            [(r["iteration"], r["stage_name"]) for r in rows_a], name
        assert yaml.safe_load((runs / name / "config.yaml").read_text())["stages"] == \
            stages_a, name
        assert len(carry) == 1 and carry[0]["boundary_iter"] == 2, name
        if name in ("B", "D"):  # stage 1 ran whole: stage 2 starts from A's very state
            assert same_tensors(carry[0]["alg"], carry_a["alg"]), name
            assert same_tensors(carry[0]["curriculum"], carry_a["curriculum"]), name
            end, end_a = (checkpoint(runs / r / "checkpoints" / "model_2.pt") for r in (name, "A"))
            for ckpt in (end, end_a):  # the run's name is in its config
                ckpt["infos"].pop("train_config")
            assert same_tensors(end, end_a), name
            for row, row_a in zip(rows[:stop_at + 1], rows_a, strict=False):
                assert {k: v for k, v in row.items() if k not in ("wall_s", "samples_per_s")} \
                    == {k: v for k, v in row_a.items() if k not in ("wall_s", "samples_per_s")}
        else:  # C resumed mid-stage 1 (episodes restart): its own stage 1 end, carried alike
            end = checkpoint(runs / name / "checkpoints" / "model_2.pt")
            actor = carry[0]["alg"]["actor_state_dict"]
            assert all(torch.equal(actor[k], end["actor_state_dict"][k].clamp(max=0.5)
                                   if k == "distribution.std_param"
                                   else end["actor_state_dict"][k]) for k in actor)
            assert carry[0]["alg"]["optimizer_state_dict"]["state"] == {}
            assert same_tensors(carry[0]["curriculum"], end["infos"]["env"]["waypoints"])


def test_a_stop_rule_ends_its_stage_and_its_window_survives_a_resume(tmp_path, monkeypatch):
    """Stage 1 ends once its learning rate (logged every iteration) has averaged >= 0 over
    3 iterations, i.e. after 3; stage 2's rule can never hold and runs to its cap. Stopped
    after stage 1's second iteration, the resumed run ends stage 1 after one more."""
    data = copy.deepcopy(TWO_STAGES)
    data["stages"][0].pop("iterations")
    data["stages"][0].update(until={"metric": "learning_rate", "at_least": 0.0, "over": 3},
                             max_iterations=20)
    data["stages"][1].pop("iterations")
    data["stages"][1].update(until={"metric": "bars_reached", "at_least": 1e9, "over": 1},
                             max_iterations=2)
    recipe_file = write(tmp_path / "until.yaml", data)
    result = train(tmp_path, "u", recipe_file)
    assert result.exit_code == 0, result.output
    assert "recipe until: 2 stages, 22 iterations" in result.output
    assert "finished: 5/5 iterations (stage 2/2 second)" in result.output
    names = [r["stage_name"] for r in metrics(tmp_path / "runs" / "u")]
    assert names == ["first"] * 3 + ["second"] * 2

    result = train(tmp_path, "v", recipe_file, stop_at=1, monkeypatch=monkeypatch)
    assert result.exit_code == 130, result.output
    saved = checkpoint(tmp_path / "runs" / "v" / "checkpoints" / "latest.pt")
    assert len(saved["infos"]["stages"]["window"]) == 2
    assert resume(tmp_path, "v").exit_code == 0
    assert [r["stage_name"] for r in metrics(tmp_path / "runs" / "v")] == names
    again = resume(tmp_path, "v")
    assert again.exit_code == 0 and "its recipe's last stage ended at iteration 4" in \
        again.output


def test_iterations_caps_a_recipe_run_and_a_resume_with_more_goes_on(tmp_path):
    recipe_file = write(tmp_path / "two.yaml", TWO_STAGES)
    result = train(tmp_path, "cap", recipe_file, "--iterations", "3")
    assert result.exit_code == 0 and "the first 3 of its 6 iterations" in result.output
    assert "finished: 3/3 iterations (stage 1/2 first)" in result.output
    result = resume(tmp_path, "cap", "--iterations", "5")
    assert result.exit_code == 0 and "finished: 5/5 iterations (stage 2/2 second)" in \
        result.output
    assert [r["stage_name"] for r in metrics(tmp_path / "runs" / "cap")] == \
        ["first"] * 3 + ["second"] * 2


def test_the_paper_recipes_stage_switch_is_in_place_as_a_run_without_one(tmp_path):
    """The paper's two stages differ in the weight column only: the run goes on across
    the boundary (as `brachia train` without a recipe does), and the two give the same
    run, line for line."""
    paper = recipes.resolve_recipe("paper")
    assert run_module.in_place(run_module.TrainConfig(recipe=paper.to_dict()), *paper.stages)
    data = yaml.safe_load((recipes.RECIPES_DIR / "paper.yaml").read_text())
    data["stages"][0]["iterations"], data["stages"][1]["iterations"] = 2, 2
    small = write(tmp_path / "paper.yaml", data)
    assert train(tmp_path, "recipe", small).exit_code == 0
    plain = brachia("train", *TINY, "--runs-dir", tmp_path / "runs", "--run-name", "plain",
                    "--stage1-iterations", "2", "--iterations", "4")
    assert plain.exit_code == 0, plain.output
    drop = ("wall_s", "samples_per_s", "stage_name", "stage_index")
    rows = [{k: v for k, v in r.items() if k not in drop}
            for r in metrics(tmp_path / "runs" / "recipe")]
    assert rows == [{k: v for k, v in r.items() if k not in drop}
                    for r in metrics(tmp_path / "runs" / "plain")]
    assert [r["stage"] for r in rows] == [1, 1, 2, 2]


# --------------------------------------------------------------------------- the command


def test_without_a_recipe_or_a_config_option_brachia_train_runs_the_default_recipe(
        tmp_path, monkeypatch):
    seen = []

    def capture(cfg, **kwargs):
        seen.append(cfg)
        return {"run_dir": str(tmp_path / cfg.run_name), "completed_iterations": 0,
                "total_iterations": 0, "interrupted": False, "finished_before": True,
                "recipe_done": True, "checkpoint": None}

    monkeypatch.setattr(run_module, "train", capture)
    result = brachia("train", "--reward", "wgrl-d", "--runs-dir", tmp_path)
    assert result.exit_code == 0, result.output
    assert "recipe default (brachia train's default without --recipe" in result.output
    cfg = seen[-1]
    assert cfg.recipe["name"] == "default" and cfg.engine == "mujoco" and cfg.num_envs == 256
    assert cfg.run_name == "default-s0" and cfg.iterations is None
    # the run's own options apply; a reward, task, length or PPO option means no recipe
    assert brachia("train", "--num-envs", "8", "--seed", "2", "--runs-dir", tmp_path
                   ).exit_code == 0
    assert seen[-1].recipe["name"] == "default" and seen[-1].num_envs == 8 and \
        seen[-1].run_name == "default-s2"
    for option in (["--iterations", "2"], ["--learning-rate", "1e-4"],
                   ["--task-config", str(recipes.RECIPES_DIR / "default" / "task_swap.yaml")]):
        assert brachia("train", *option, "--runs-dir", tmp_path).exit_code == 0
        assert seen[-1].recipe is None, option
    assert brachia("train", "--quick", "--runs-dir", tmp_path).exit_code == 0
    assert seen[-1].recipe is None and seen[-1].run_name == "quick-s0"
    assert brachia("train", "--recipe", "paper", "--runs-dir", tmp_path).exit_code == 0
    assert seen[-1].recipe["name"] == "paper" and seen[-1].engine == "pybullet"


@pytest.mark.parametrize("args, says", [
    (["--recipe", "nothing-here"], "no bundled recipe of that name (bundled: default, paper"),
    (["--recipe", "paper", "--learning-rate", "1e-4"], "--learning-rate with --recipe"),
    (["--recipe", "paper", "--task-config", "x.yaml"], "--task-config with --recipe"),
    (["--recipe", "paper", "--quick"], "--quick with --recipe"),
    (["--recipe", "paper", "--resume", "r"], "--recipe starts a new run"),
    (["--recipe", "paper", "--reward", "wgrl-z"], "unknown --reward 'wgrl-z'"),
])
def test_recipe_options_that_cannot_go_together_are_one_line(tmp_path, args, says):
    line = one_line_error(brachia("train", *args, "--runs-dir", tmp_path / "runs"))
    assert says in line and not (tmp_path / "runs").exists()


def test_a_shipped_recipe_run_gives_the_recipe_command_that_reproduces_it(tmp_path,
                                                                         monkeypatch):
    from brachia_cli.policy import runs

    policies = tmp_path / "policies"
    monkeypatch.setenv(runs.POLICIES_ENV, str(policies))
    recipe_file = write(tmp_path / "two.yaml", TWO_STAGES)
    assert train(tmp_path, "two", recipe_file).exit_code == 0
    result = brachia("ship", tmp_path / "runs" / "two", "--name", "tiny")
    assert result.exit_code == 0, result.output
    folder = policies / "tiny"
    readme = (folder / "README.md").read_text()
    assert "| recipe | `two` (`recipe/recipe.yaml`), stage 2/2 (second), which began at " \
        "iteration 3" in readme and "the recipe's end" in readme
    (command,) = [line for line in readme.splitlines() if line.startswith("brachia train")]
    assert command.startswith("brachia train --recipe recipe/recipe.yaml --engine mujoco "
                              "--num-envs 4 --seed 0"), command
    assert "--iterations" not in command  # the recipe's end
    shipped = recipes.load_recipe(folder / "recipe" / "recipe.yaml")
    assert shipped.same_training(recipes.resolve_recipe(recipe_file))
    # the command, run from the policy's folder, trains the same policy
    monkeypatch.chdir(folder)
    args = command.split()[2:]
    args[args.index("--run-name") + 1] = "again"
    runs_dir = tmp_path / "again-runs"
    result = brachia("train", *args, "--threads", "1", "--runs-dir", runs_dir)
    assert result.exit_code == 0, result.output
    assert same_tensors(checkpoint(runs_dir / "again" / "checkpoints" / "latest.pt")
                        ["actor_state_dict"],
                        checkpoint(tmp_path / "runs" / "two" / "checkpoints" / "latest.pt")
                        ["actor_state_dict"])


def test_a_bundled_recipe_ships_by_its_name():
    from brachia_cli.release.ship import recipe_command

    config = {"recipe": recipes.resolve_recipe("paper").to_dict(), "engine": "mujoco",
              "num_envs": 256, "seed": 1, "reward": "wgrl-d", "run_name": "p-s1"}
    assert recipe_command(config, 100, finished=False) == (
        "brachia train --recipe paper --engine mujoco --num-envs 256 --seed 1 "
        "--iterations 100 --run-name p-s1")
    changed = copy.deepcopy(config)
    changed["recipe"]["stages"][0]["iterations"] = 10
    assert recipe_command(changed, 100, finished=True).startswith(
        "brachia train --recipe recipe/recipe.yaml ")


def test_a_recipe_runs_under_torchrun_each_stage_in_the_runs_process_group(tmp_path,
                                                                          monkeypatch):
    """Rank 0 of 2 (a real gloo group of one, as tests/test_distributed.py fakes it): the
    second stage's runner joins the group the first made, a stop rule's end is rank 0's
    decision, broadcast; rank 1 trains the same stages and writes nothing."""
    for name in ("RANK", "LOCAL_RANK", "WORLD_SIZE"):
        monkeypatch.delenv(name, raising=False)

    def one_process_group(backend, ranks):
        store = torch.distributed.FileStore(str(tmp_path / f"store-{ranks.rank}"), 1)
        torch.distributed.init_process_group("gloo", store=store, rank=0, world_size=1)

    monkeypatch.setattr(run_module, "init_process_group", one_process_group)
    data = copy.deepcopy(TWO_STAGES)
    data["stages"][1].pop("iterations")
    data["stages"][1].update(until={"metric": "learning_rate", "at_least": 0.0, "over": 2},
                             max_iterations=5)
    recipe_file = write(tmp_path / "dist.yaml", data)
    for rank in (1, 0):
        monkeypatch.setenv("RANK", str(rank))
        monkeypatch.setenv("LOCAL_RANK", str(rank))
        monkeypatch.setenv("WORLD_SIZE", "2")
        result = train(tmp_path, "d", recipe_file, "--distributed")
        assert result.exit_code == 0, result.output
        assert not torch.distributed.is_initialized()
        if rank == 1:
            assert not (tmp_path / "runs" / "d").exists() or \
                not list((tmp_path / "runs" / "d").rglob("*.pt"))
    rows = metrics(tmp_path / "runs" / "d")
    assert [r["stage_name"] for r in rows] == ["first"] * 3 + ["second"] * 2
