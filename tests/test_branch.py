"""``brachia train --recipe R --branch-from RUN``: a recipe whose first stages another run
has trained starts where that run ended them, and trains as the whole recipe from scratch
would, to the bit (one thread). Tiny runs: MuJoCo, 4 envs, 2 iterations per stage."""

from __future__ import annotations

import copy

import yaml
from test_recipe import TINY, brachia, checkpoint, metrics, one_line_error, same_tensors, write

FIRST = {"name": "first", "task": "quickstart_task", "rewards": "quickstart_rewards",
         "iterations": 2}
#: two ways to go on from the first stage, each built anew (another reward file)
SECOND = {"name": "second", "rewards": "wgrl", "reward_stage": 2, "iterations": 2,
          "learning_rate": 5e-4, "lr_schedule": "fixed", "init_std": 0.5,
          "carry": ["networks", "normalizers", "curriculum"]}
OTHER = {"name": "other", "rewards": "wgrl", "reward_stage": 1, "iterations": 2,
         "init_std": 0.3, "carry": ["networks", "normalizers", "optimizer", "curriculum"]}


def recipe(*stages, name="r"):
    return {"format": "brachia-recipe", "version": 1, "description": name,
            "stages": [copy.deepcopy(s) for s in stages]}


def run(tmp_path, name, recipe_file, *extra):
    return brachia("train", "--recipe", recipe_file, *TINY, "--runs-dir", tmp_path / "runs",
                   "--run-name", name, *extra)


def test_a_branch_trains_the_recipes_later_stages_as_a_run_from_scratch_would(tmp_path):
    source = write(tmp_path / "fs.yaml", recipe(FIRST, SECOND, name="fs"))
    target = write(tmp_path / "fo.yaml", recipe(FIRST, OTHER, name="fo"))
    assert run(tmp_path, "src", source).exit_code == 0
    result = run(tmp_path, "branch", target, "--branch-from", tmp_path / "runs" / "src")
    assert result.exit_code == 0, result.output
    assert "finished: 4/4 iterations (stage 2/2 other)" in result.output
    branch = tmp_path / "runs" / "branch"
    rows = metrics(branch)
    assert [(r["iteration"], r["stage_name"]) for r in rows] == \
        [(0, "first"), (1, "first"), (2, "other"), (3, "other")]
    assert rows[:2] == metrics(tmp_path / "runs" / "src")[:2]  # the shared stage's record
    config = yaml.safe_load((branch / "config.yaml").read_text())
    assert config["branch_from"] == str(tmp_path / "runs" / "src")
    assert config["resolved"]["branched"] == {
        "from": str(tmp_path / "runs" / "src"), "stages": 1, "iteration": 1,
        "checkpoint": str(tmp_path / "runs" / "src" / "checkpoints" / "model_1.pt")}
    assert config["stages"][1] == {"stage": 2, "name": "other", "start_iteration": 2,
                                   "start_checkpoint": "checkpoints/model_1.pt"}
    assert same_tensors(checkpoint(branch / "checkpoints" / "model_1.pt")["actor_state_dict"],
                        checkpoint(tmp_path / "runs" / "src" / "checkpoints" / "model_1.pt")
                        ["actor_state_dict"])
    # the whole recipe from scratch: the same policy, to the bit
    assert run(tmp_path, "scratch", target).exit_code == 0
    ours = checkpoint(branch / "checkpoints" / "latest.pt")
    theirs = checkpoint(tmp_path / "runs" / "scratch" / "checkpoints" / "latest.pt")
    for key in ("actor_state_dict", "critic_state_dict", "optimizer_state_dict"):
        assert same_tensors(ours[key], theirs[key]), key
    # and a branched run resumes as any run does, keeping its record
    assert brachia("train", "--resume", "branch", "--runs-dir", tmp_path / "runs",
                   "--iterations", "4").exit_code == 0
    again = yaml.safe_load((branch / "config.yaml").read_text())
    assert again["resolved"]["branched"] == config["resolved"]["branched"]


def test_a_branch_is_refused_in_one_line_where_it_cannot_go_on(tmp_path):
    source = write(tmp_path / "fs.yaml", recipe(FIRST, SECOND, name="fs"))
    assert run(tmp_path, "src", source, "--iterations", "1").exit_code == 0  # mid-stage 1
    src = tmp_path / "runs" / "src"
    target = write(tmp_path / "fo.yaml", recipe(FIRST, OTHER, name="fo"))
    line = one_line_error(run(tmp_path, "b1", target, "--branch-from", src))
    assert "has not ended its stage 1 (first) yet: at iteration 0" in line
    assert run(tmp_path, "full", source).exit_code == 0
    full = tmp_path / "runs" / "full"
    for stages, says in (
        ((dict(FIRST, name="longer", iterations=3), SECOND),
         "first stage (first) is not this recipe's (longer)"),
        ((FIRST, SECOND), "all stages"),
    ):
        line = one_line_error(run(tmp_path, "b2", write(tmp_path / "x.yaml", recipe(*stages)),
                                  "--branch-from", full))
        assert says in line, line
    line = one_line_error(run(tmp_path, "b3", target, "--branch-from", full, "--seed", "1"))
    assert "trained with seed 0, this run 1" in line
    in_place = dict(FIRST, name="column2", reward_stage=2,
                    carry=["networks", "normalizers", "optimizer", "curriculum"])
    line = one_line_error(run(tmp_path, "b4", write(tmp_path / "y.yaml",
                                                    recipe(FIRST, in_place)),
                              "--branch-from", full))
    assert "goes on in place" in line
    line = one_line_error(brachia("train", "--branch-from", full, "--runs-dir",
                                  tmp_path / "runs"))
    assert "give --recipe too" in line
    assert not any((tmp_path / "runs" / n).exists() for n in ("b1", "b2", "b3", "b4"))
