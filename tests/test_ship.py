"""``brachia ship``: a trained run becomes policies/<name>/ with everything to run it and
reproduce it; commands given no ``--policy`` run the shipped default, or say in one line
that none is shipped. Everything ships into a temporary $BRACHIA_POLICIES, never into the
repository's policies/."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
import torch
from click.testing import CliRunner

from brachia_cli.cli import cli
from brachia_cli.policy import runs
from brachia_cli.policy.load import load_exported_policy, load_policy
from brachia_cli.task.observations import ACTOR_DIM

# torch deprecates TorchScript, but a TorchScript file is what brachia exports
pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit.load` is deprecated:DeprecationWarning")

#: rsl-rl names the code-state diff after the checkout's folder ("main", a CI clone's, ...)
GIT_DIFF = f"git/{runs.PROJECT_ROOT.name}.diff"
SHIPPED_FILES = {"checkpoints/latest.pt", "config.yaml", "metrics.jsonl.gz", "rewards.yaml",
                 GIT_DIFF,
                 "policy.pt", "policy.pt.json", "policy.onnx", "policy.onnx.json",
                 "curves_bars_reached.png", "curves_mean_reward.png", "curriculum.png",
                 "README.md", "task.yaml"}


def brachia(*args: str):
    return CliRunner().invoke(cli, list(args))


def one_error_line(result) -> str:
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.output, result.output
    return lines[0]


def listing(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*")) if folder.exists() \
        else None


@pytest.fixture(scope="module")
def shipped(tmp_path_factory):
    """(run dir, policies dir) after a one-iteration run is shipped as the default policy;
    $BRACHIA_POLICIES points at the temporary policies dir for the whole module."""
    real = listing(runs.POLICIES_DIR)
    root = tmp_path_factory.mktemp("ship")
    policies = root / "policies"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(runs.POLICIES_ENV, str(policies))
        result = brachia("train", "--engine", "mujoco", "--num-envs", "2", "--iterations", "1",
                         "--runs-dir", str(root / "runs"), "--run-name", "tiny")
        assert result.exit_code == 0, result.output
        result = brachia("ship", str(root / "runs" / "tiny"))
        assert result.exit_code == 0, result.output
        yield root / "runs" / "tiny", policies
    assert listing(runs.POLICIES_DIR) == real  # the repository's policies/ untouched


def test_ship_writes_the_policy_folder_and_every_file_loads(shipped, robot):
    run, policies = shipped
    folder = policies / runs.DEFAULT_POLICY
    files = {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()}
    assert files == SHIPPED_FILES
    assert [p.name for p in policies.iterdir()] == ["default"]  # no staging folder left
    import gzip

    import yaml

    from brachia_cli.task.rewards import DEFAULT_REWARDS

    assert (folder / GIT_DIFF).read_bytes() == (run / GIT_DIFF).read_bytes()
    assert gzip.decompress((folder / "metrics.jsonl.gz").read_bytes()) == \
        (run / "metrics.jsonl").read_bytes()
    # the config as trained, its reward config named as the copy the folder carries
    config = yaml.safe_load((folder / "config.yaml").read_text())
    assert config == {**yaml.safe_load((run / "config.yaml").read_text()),
                      "reward_config": "rewards.yaml"}
    assert (folder / "rewards.yaml").read_bytes() == DEFAULT_REWARDS.read_bytes()
    assert (folder / "checkpoints/latest.pt").read_bytes() == \
        (run / "checkpoints/latest.pt").read_bytes()
    for figure in ("curves_bars_reached.png", "curves_mean_reward.png", "curriculum.png"):
        assert (folder / figure).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    policy = load_policy(folder, robot)
    assert policy.path == folder / "checkpoints" / "latest.pt" and policy.iteration == 0
    obs = torch.randn(4, ACTOR_DIM, generator=torch.Generator().manual_seed(0))
    for model in ("policy.pt", "policy.onnx"):
        if model.endswith(".onnx"):
            pytest.importorskip("onnxruntime")
        exported = load_exported_policy(folder / model, robot)
        # the sidecar names the shipped checkpoint, relative to the policy's folder
        assert exported.sidecar["source"]["checkpoint"] == "checkpoints/latest.pt"
        torch.testing.assert_close(exported.act(obs), policy.act(obs), atol=1e-5, rtol=1e-5)


def test_the_readme_says_where_it_came_from_and_how_to_reproduce_it(shipped):
    run, policies = shipped
    readme = (policies / "default" / "README.md").read_text()
    assert str(run) in readme and "iteration 0 (1 iteration trained of 1)" in readme
    assert re.search(r"brachia commit ([0-9a-f]{7}(-dirty)?|unknown)\.", readme)
    assert re.search(rf"\| training code \| {re.escape(runs.PROJECT_ROOT.name)} [0-9a-f]{{12}} "
                     r"\(`git/`\) \|", readme)
    assert f"From this folder (`cd {policies / 'default'}`)" in readme
    assert ("brachia train --engine mujoco --num-envs 2 --seed 0 --reward wgrl-d "
            "--reward-config rewards.yaml --task-config task.yaml "
            "--threshold-start 0.03 --iterations 1 --run-name tiny\n") in readme
    assert "brachia ship tiny --name default" in readme
    assert "\nbrachia eval --course flat400" in readme  # the default needs no --policy
    assert "has no option for these" not in readme  # nothing but the options differs


def test_the_shipped_task_file_is_the_runs_task_and_notes_go_into_the_readme(shipped,
                                                                           tmp_path):
    import yaml

    from brachia_cli.task.config import load_task_config
    from brachia_cli.train.run import TrainConfig

    run, policies = shipped
    saved = TrainConfig.from_dict({k: v for k, v in yaml.safe_load(
        (run / "config.yaml").read_text()).items() if k != "resolved"})
    assert load_task_config(policies / "default" / "task.yaml") == saved.task
    notes = tmp_path / "notes.md"
    notes.write_text("## What it does (measured)\n\nIt hangs: 0 bars in 10 trials.\n")
    result = brachia("ship", str(run), "--name", "noted", "--notes", str(notes))
    assert result.exit_code == 0, result.output
    readme = (policies / "noted" / "README.md").read_text()
    assert "## What it does (measured)\n\nIt hangs: 0 bars in 10 trials.\n" in readme
    assert readme.index("What it does") < readme.index("## Files")
    line = one_error_line(brachia("ship", str(run), "--name", "other", "--notes",
                                  str(tmp_path / "none.md")))
    assert "--notes" in line and "none.md" in line and "cannot read it" in line
    assert not (policies / "other").exists()
    shutil.rmtree(policies / "noted")  # the module's other tests count the shipped folders


def test_a_fine_tuned_run_on_its_own_task_is_reproduced_by_the_command(tmp_path):
    from brachia_cli.release.ship import train_command, unreproduced
    from brachia_cli.train.run import TrainConfig

    config = TrainConfig(engine="mujoco", num_envs=256, init_from=str(tmp_path / "base.pt"),
                         run_name="tuned").to_dict()
    config["ppo"].update(init_std=0.1, entropy_coef=0.0)
    config["task"]["episode_s"] = 8.0
    command = train_command(config, 500, "policies/tuned/task.yaml")
    assert (f"--task-config policies/tuned/task.yaml --threshold-start 0.03 --init-from "
            f"{tmp_path / 'base.pt'} --init-std 0.1 --entropy-coef 0.0 --iterations 500") \
        in command
    assert unreproduced(config) == []
    assert unreproduced(config, task_file_given=False) == [
        "`task.episode_s`: 8.0 (this brachia's default: 20.0)"]
    config["init_optimizer"] = True  # the fine-tune continued its source's optimiser
    config["reset_std"] = True
    assert f"{tmp_path / 'base.pt'} --init-optimizer --reset-std --init-std 0.1" in \
        train_command(config, 500, "policies/tuned/task.yaml")
    assert unreproduced(config) == []
    config["ppo"].update(learning_rate=1e-4, schedule="fixed")  # a fixed step size
    assert "--entropy-coef 0.0 --learning-rate 0.0001 --lr-schedule fixed --iterations" in \
        train_command(config, 500, "policies/tuned/task.yaml")
    assert unreproduced(config) == []
    config["ppo"].update(bound_coef=1.0, bound_margin=2.0)  # the bound loss
    assert "--lr-schedule fixed --bound-loss 1.0 --bound-margin 2.0 --iterations" in \
        train_command(config, 500, "policies/tuned/task.yaml")
    assert unreproduced(config) == []


def test_ship_refuses_to_replace_a_policy_without_force(shipped):
    run, policies = shipped
    folder = policies / "again"
    assert brachia("ship", str(run), "--name", "again").exit_code == 0
    (folder / "stale.txt").write_text("left from before")
    line = one_error_line(brachia("ship", str(run), "--name", "again"))
    assert "already exists" in line and "--force" in line
    assert (folder / "stale.txt").is_file()  # untouched
    result = brachia("ship", str(run), "--name", "again", "--force")
    assert result.exit_code == 0, result.output
    assert not (folder / "stale.txt").exists()  # replaced whole, not merged
    assert (folder / "checkpoints" / "latest.pt").is_file()
    assert sorted(p.name for p in policies.iterdir()) == ["again", "default"]


@pytest.mark.parametrize("name", ["a/b", "..", "../escape", ""])
def test_a_name_that_is_not_a_plain_folder_name_is_one_line(shipped, name):
    run, policies = shipped
    before = listing(policies)
    line = one_error_line(brachia("ship", str(run), "--name", name))
    assert "plain folder name" in line
    assert listing(policies) == before


def test_eval_and_export_without_policy_run_the_shipped_default(shipped, tmp_path):
    _, policies = shipped
    checkpoint = policies / "default" / "checkpoints" / "latest.pt"
    report = tmp_path / "eval.json"
    result = brachia("eval", "--course", "hw4", "--episodes", "1", "--seconds", "0.2",
                     "--json", str(report))
    assert result.exit_code == 0, result.output
    assert json.loads(report.read_text())["policy"] == str(checkpoint)
    out = tmp_path / "p.pt"
    result = brachia("export", "--format", "torchscript", "-o", str(out))
    assert result.exit_code == 0, result.output
    source = json.loads((tmp_path / "p.pt.json").read_text())["source"]
    assert source["checkpoint"] == str(checkpoint.resolve())


@pytest.mark.parametrize("command", [["eval"], ["sim2sim"], ["experiment", "hw4"],
                                     ["export", "--format", "onnx", "-o", "x.onnx"]])
def test_without_policy_and_nothing_shipped_is_one_line_saying_how(command, tmp_path,
                                                                   monkeypatch):
    monkeypatch.setenv(runs.POLICIES_ENV, str(tmp_path / "none"))
    monkeypatch.chdir(tmp_path)
    line = one_error_line(brachia(*command))
    assert "no --policy given" in line and f"{tmp_path / 'none'}/default/" in line
    assert "--policy RUN" in line and "brachia ship RUN" in line
    assert not (tmp_path / "x.onnx").exists()


def test_ship_help_says_the_default_and_loads_no_heavy_library():
    import subprocess
    import sys

    from test_startup import HEAVY, PROBE

    result = brachia("ship", "--help")
    assert result.exit_code == 0 and "--force" in result.output and "default" in result.output
    out = subprocess.run([sys.executable, "-c", PROBE.format(heavy=HEAVY), "ship", "--help"],
                         capture_output=True, text=True, check=True).stdout
    assert json.loads(out.strip().splitlines()[-1]) == []
    for command in (["eval"], ["export"]):
        text = " ".join(brachia(*command, "--help").output.split())  # unwrapped
        assert "shipped default policy" in text and "policies/default/" in text


def test_a_task_field_added_after_the_run_is_written_as_the_run_had_it(tmp_path):
    """``load_task_config`` fills a field the file does not name with today's default;
    the shipped task.yaml names every field, as loading the run's config gives it."""
    import yaml

    from brachia_cli.release.ship import write_task_file
    from brachia_cli.task.config import TaskConfig, load_task_config

    saved = json.loads(json.dumps(TaskConfig().to_dict()))
    del saved["lost_support_s"]  # a run from before the swap existed
    write_task_file(tmp_path / "task.yaml", saved)
    assert load_task_config(tmp_path / "task.yaml").lost_support_s == 0.0
    assert load_task_config(tmp_path / "task.yaml") == TaskConfig.from_dict(saved)
    # the shipped default's task file is its run's task
    default = runs.PROJECT_ROOT / "policies" / "default"
    config = yaml.safe_load((default / "config.yaml").read_text())
    assert load_task_config(default / "task.yaml") == TaskConfig.from_dict(config["task"])


def test_a_policy_shipped_with_a_swap_rule_is_evaluated_under_it(shipped, tmp_path, robot):
    """``--lost-support-s`` writes rules.yaml: eval runs the policy under it (the report
    says so), the README names it and its ship command, and task.yaml stays as trained;
    shipping the shipped policy again keeps the rule."""
    import yaml

    run, policies = shipped
    trained = yaml.safe_load((run / "config.yaml").read_text())["task"]["lost_support_s"]
    result = brachia("ship", str(run), "--name", "swap", "--lost-support-s", "0.3")
    assert result.exit_code == 0, result.output
    folder = policies / "swap"
    assert load_policy(folder, robot).task_rules == {"lost_support_s": 0.3}
    assert load_policy(folder, robot).task_config().lost_support_s == 0.3
    assert load_policy(run, robot).task_rules == {}  # the run itself: as trained
    readme = (folder / "README.md").read_text()
    assert f"| runs under | `lost_support_s` 0.3 (`rules.yaml`; trained with {trained}) |" \
        in readme
    assert "brachia ship tiny --name swap --lost-support-s 0.3" in readme
    report = tmp_path / "eval.json"
    result = brachia("eval", "--policy", str(folder), "--course", "hw4", "--episodes", "1",
                     "--seconds", "0.1", "--json", str(report))
    assert result.exit_code == 0, result.output
    assert json.loads(report.read_text())["lost_support_s"] == 0.3
    result = brachia("ship", str(folder), "--name", "reshipped")
    assert result.exit_code == 0, result.output
    assert load_policy(policies / "reshipped", robot).task_rules == {"lost_support_s": 0.3}
    for name in ("swap", "reshipped"):
        shutil.rmtree(policies / name)  # the module's other tests count the shipped folders


@pytest.mark.parametrize("text, says", [
    ("format: brachia-rules\ntask: {episode_s: 8}\n", "task.episode_s is not a rule"),
    ("format: brachia-rules\ntask: {lost_support_s: -1}\n", "must be a number >= 0"),
    ("format: brachia-rules\ntask: {lost_support_s: yes}\n", "must be a number >= 0"),
    ("task: {lost_support_s: 0.5}\n", "not a brachia rules file"),
    ("format: brachia-rules\ntask: [1]\n", "'task' must be a mapping"),
    ("{{", "not a readable rules file"),
])
def test_a_bad_rules_file_is_one_line_naming_it(shipped, tmp_path, text, says):
    run, _ = shipped
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    (copy / "rules.yaml").write_text(text)
    line = one_error_line(brachia("eval", "--policy", str(copy), "--course", "hw4",
                                  "--episodes", "1", "--seconds", "0.1"))
    assert str(copy / "rules.yaml") in line and says in line, line


def test_ship_refuses_a_negative_swap_time(shipped):
    run, policies = shipped
    result = brachia("ship", str(run), "--name", "neg", "--lost-support-s", "-1")
    assert result.exit_code == 2 and "--lost-support-s" in result.output
    assert not (policies / "neg").exists()


def test_a_fine_tune_ships_every_input_and_reproduces_from_its_own_folder(shipped, tmp_path,
                                                                         monkeypatch):
    """A fine-tune of ``tiny`` with its own reward config ships self-contained: the reward
    config and the start checkpoint are copied into the folder, config.yaml names them
    relative to it, and the README's train command runs from the folder with the
    originals gone (a fresh clone has neither)."""
    import shlex

    import yaml

    from brachia_cli.release.ship import carry_inputs
    from brachia_cli.task.rewards import DEFAULT_REWARDS, load_reward_config

    run, policies = shipped
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    rewards = yaml.safe_load(DEFAULT_REWARDS.read_text())
    rewards["terms"]["joint_vel_limit"]["weight"] = [-5.0, -5.0]
    (work / "mine.yaml").write_text(yaml.safe_dump(rewards, sort_keys=False))
    shutil.copytree(run, work / "start")
    result = brachia("train", "--engine", "mujoco", "--num-envs", "2", "--iterations", "1",
                     "--reward-config", "mine.yaml", "--init-from", "start",
                     "--runs-dir", "runs", "--run-name", "tuned")
    assert result.exit_code == 0, result.output
    assert brachia("ship", "runs/tuned", "--name", "tuned").exit_code == 0

    folder = policies / "tuned"
    config = yaml.safe_load((folder / "config.yaml").read_text())
    assert config["reward_config"] == "rewards.yaml" and config["init_from"] == "init.pt"
    assert (folder / "rewards.yaml").read_bytes() == (work / "mine.yaml").read_bytes()
    assert (folder / "init.pt").read_bytes() == \
        (work / "start" / "checkpoints" / "latest.pt").read_bytes()
    for name in ("config.yaml", "policy.pt.json", "policy.onnx.json"):
        assert str(work) not in (folder / name).read_text(), name  # nothing points outside
    readme = (folder / "README.md").read_text()
    assert "| started from | run `tiny`, iteration 0 (`init.pt`) |" in readme
    command = next(line for line in readme.splitlines() if line.startswith("brachia train"))
    assert "--reward-config rewards.yaml --task-config task.yaml" in command
    assert "--init-from init.pt" in command

    # a reward config that gives other weights by the time of shipping: the weights trained
    # with are what ships
    rewards["terms"]["joint_vel_limit"]["weight"] = [-50.0, -50.0]
    (work / "mine.yaml").write_text(yaml.safe_dump(rewards, sort_keys=False))
    edited = tmp_path / "edited"
    edited.mkdir()
    shutil.copy(work / "runs" / "tuned" / "config.yaml", edited / "config.yaml")
    carry_inputs(edited, work / "runs" / "tuned")
    assert load_reward_config(edited / "rewards.yaml").to_dict() == config["rewards"]
    assert (edited / "init.pt").is_file()

    # a start checkpoint that is gone stops the ship, in one line naming it
    shutil.copytree(work / "runs" / "tuned", work / "orphan")
    (work / "orphan" / "config.yaml").write_text(
        yaml.safe_dump({**config, "init_from": "gone/model_7.pt"}, sort_keys=False))
    line = one_error_line(brachia("ship", "orphan", "--name", "orphan"))
    assert "gone/model_7.pt" in line and "start checkpoint" in line
    assert not (policies / "orphan").exists()

    for original in ("start", "runs", "orphan"):
        shutil.rmtree(work / original)
    (work / "mine.yaml").unlink()
    monkeypatch.chdir(folder)
    args = shlex.split(command)[1:] + ["--runs-dir", str(tmp_path / "again")]
    result = brachia(*args)
    assert result.exit_code == 0, result.output
    again = yaml.safe_load((tmp_path / "again" / "tuned" / "config.yaml").read_text())
    assert again["rewards"] == config["rewards"] and again["init_from"] == "init.pt"
    shutil.rmtree(folder)  # the module's other tests count the shipped folders


def test_eval_given_an_exported_model_says_in_one_line_which_file_to_give(shipped, tmp_path,
                                                                          monkeypatch):
    """eval reads checkpoints; an exported model (policy.pt, policy.onnx: only deploy runs
    them) is named as such, with the checkpoint to give and the shipped policy's name."""
    _, policies = shipped
    monkeypatch.chdir(policies)
    for model in ("policy.pt", "policy.onnx"):
        line = one_error_line(brachia("eval", "--policy", f"default/{model}", "--course", "hw4"))
        assert (f"default/{model} is a model exported by `brachia export` (its sidecar "
                f"{model}.json), which only `brachia deploy` runs: give the checkpoint "
                "default/checkpoints/latest.pt or the policy name 'default'") in line, line
    loose = tmp_path / "loose"
    loose.mkdir()
    for name in ("policy.pt", "policy.pt.json"):
        shutil.copy(policies / "default" / name, loose / name)
    line = one_error_line(brachia("eval", "--policy", str(loose / "policy.pt")))
    assert "is a model exported by" in line and "give the checkpoint it was exported from" \
        in line and "policy name" not in line


def test_the_shipped_default_carries_every_input_of_its_recipe(monkeypatch):
    """policies/default/ reproduces from its own folder: config.yaml names its reward config
    and start checkpoint as files beside it, nothing names the notebook or another
    machine's path, and the README's train command parses there and reads only files in
    the folder."""
    import shlex

    import yaml

    from brachia_cli.commands.train import train
    from brachia_cli.release.ship import _flat
    from brachia_cli.task.rewards import load_reward_config

    default = runs.PROJECT_ROOT / "policies" / "default"
    config = yaml.safe_load((default / "config.yaml").read_text())
    assert config["reward_config"] == "rewards.yaml" and config["init_from"] == "init.pt"
    assert _flat(load_reward_config(default / "rewards.yaml", config["reward"]).to_dict()) == \
        _flat(config["rewards"])
    start = torch.load(default / "init.pt", map_location="cpu", weights_only=True)
    assert (start["infos"]["train_config"]["run_name"], start["iter"]) == ("wgrl17-lr2e4-s1", 999)
    for name in ("config.yaml", "policy.pt.json", "policy.onnx.json", "rewards.yaml"):
        text = (default / name).read_text()
        assert "docs/results" not in text and "lab/" not in text and "/work/" not in text, name
    assert not (default / "metrics.jsonl").exists()  # the run's log is the notebook's copy
    readme = (default / "README.md").read_text()
    assert "docs/results" not in readme
    command = next(line for line in readme.splitlines() if line.startswith("brachia train"))
    monkeypatch.chdir(default)
    params = train.make_context("train", shlex.split(command)[2:]).params
    for option in ("reward_config", "task_config", "init_from"):
        assert Path(params[option]).parent == Path(".") and Path(params[option]).is_file()
    assert params["iterations"] == 1500 and params["run_name"] == "wgrl17-stop-s3"
