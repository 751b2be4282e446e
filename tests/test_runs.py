"""Policies and runs resolve predictably, in one place (brachia_cli/policy/runs.py): a checkpoint
file, a run directory in either layout, a run name along the search path, a shipped
policy by name; outputs about a committed run never go into the repository."""

import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from brachia_cli.cli import cli
from brachia_cli.errors import BrachiaError
from brachia_cli.policy import runs


def _run(root, name, layout="new"):
    run = root / name
    (run / "checkpoints").mkdir(parents=True)
    (run / "config.yaml").write_text("run_name: x\n")
    ckpt = run / "checkpoints" / "latest.pt" if layout == "new" else run / "latest.pt"
    if layout == "old":
        shutil.rmtree(run / "checkpoints")
    ckpt.write_bytes(b"checkpoint")
    return run, ckpt


@pytest.fixture
def elsewhere(tmp_path, monkeypatch):
    """cwd outside the repository, no $BRACHIA_RUNS, committed runs and policies in tmp."""
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    monkeypatch.delenv(runs.RUNS_ENV, raising=False)
    monkeypatch.delenv(runs.POLICIES_ENV, raising=False)
    monkeypatch.setattr(runs, "COMMITTED_RUNS", tmp_path / "committed")
    monkeypatch.setattr(runs, "POLICIES_DIR", tmp_path / "policies")
    return tmp_path


def test_a_checkpoint_file_and_a_run_directory_of_either_layout(elsewhere):
    new, new_ckpt = _run(elsewhere, "new")
    old, old_ckpt = _run(elsewhere, "old", layout="old")
    assert runs.resolve_checkpoint(new_ckpt) == new_ckpt
    assert runs.resolve_checkpoint(new) == new_ckpt
    assert runs.resolve_checkpoint(old) == old_ckpt
    assert runs.run_of_checkpoint(new_ckpt) == new and runs.run_of_checkpoint(old_ckpt) == old


def test_a_run_name_is_found_under_brachia_runs_then_runs_then_the_committed_runs(
        elsewhere, monkeypatch):
    _, committed = _run(elsewhere / "committed", "r", layout="old")
    assert runs.resolve_checkpoint("r") == committed
    _, local = _run(elsewhere / "cwd" / "runs", "r")
    assert runs.resolve_checkpoint("r").resolve() == local.resolve()
    _, env = _run(elsewhere / "env", "r")
    monkeypatch.setenv(runs.RUNS_ENV, str(elsewhere / "env"))
    assert runs.resolve_checkpoint("r") == env
    assert runs.resolve_checkpoint("r", runs_dir=elsewhere / "committed") == committed
    assert runs.resolve_run("r") == elsewhere / "env" / "r"


def test_a_shipped_policy_by_name_and_the_default_one(elsewhere):
    with pytest.raises(BrachiaError, match="brachia ships no default policy yet"):
        runs.resolve_checkpoint(runs.DEFAULT_POLICY)
    _, shipped = _run(elsewhere / "policies", runs.DEFAULT_POLICY, layout="old")
    assert runs.resolve_checkpoint("default") == shipped
    assert runs.is_read_only(shipped)


def test_unknown_names_and_runs_without_a_checkpoint_are_one_line(elsewhere):
    with pytest.raises(BrachiaError, match="no policy 'nope': not a checkpoint file") as err:
        runs.resolve_checkpoint("nope")
    assert "\n" not in str(err.value)
    (elsewhere / "cwd" / "runs" / "bare").mkdir(parents=True)
    (elsewhere / "cwd" / "runs" / "bare" / "metrics.jsonl").write_text("")
    with pytest.raises(BrachiaError, match="no checkpoint in it"):
        runs.resolve_checkpoint("bare")


def test_the_cli_says_so_when_no_default_policy_is_shipped(elsewhere):
    result = CliRunner().invoke(cli, ["eval", "--policy", "default"])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "ships no default policy yet" in lines[0]


def test_results_go_under_the_run_or_out_and_never_into_a_committed_run(elsewhere,
                                                                         monkeypatch):
    run, ckpt = _run(elsewhere / "mine", "m")
    assert runs.results_dir(ckpt) == run / "results"
    assert runs.results_dir(ckpt, out=elsewhere / "o") == elsewhere / "o"
    _, committed = _run(elsewhere / "committed", "c", layout="old")
    assert runs.results_dir(committed) == runs.Path("runs") / "c" / "results"
    monkeypatch.setenv(runs.RUNS_ENV, str(elsewhere / "env"))
    assert runs.results_dir(committed) == elsewhere / "env" / "c" / "results"


def test_the_readme_policy_names_a_committed_run_with_a_checkpoint():
    readme = (runs.PROJECT_ROOT / "README.md").read_text()
    names = {line.split("--policy ")[1].split()[0] for line in readme.splitlines()
             if line.startswith("brachia ") and "--policy " in line}
    assert names, "the README's 'Then' commands name a policy"
    for name in names:
        ckpt = runs.resolve_checkpoint(name, runs_dir=runs.COMMITTED_RUNS)
        assert runs.is_read_only(ckpt)


def test_the_readme_commands_without_a_policy_have_a_shipped_default(monkeypatch):
    """README's 'Then' commands give no --policy: the repository ships policies/default/."""
    from brachia_cli.policy.load import load_policy
    from brachia_cli.robot.model import load_robot

    monkeypatch.delenv(runs.POLICIES_ENV, raising=False)
    ckpt = runs.default_policy()
    assert ckpt.is_relative_to(runs.POLICIES_DIR / runs.DEFAULT_POLICY)
    assert runs.is_read_only(ckpt)
    assert load_policy(None, load_robot()).path == ckpt


def test_a_runs_checkpoint_is_shown_as_its_committed_copy():
    """A fresh clone has no runs/: ship's reproduce command names the committed copy."""
    from brachia_cli.release.ship import train_command

    committed = runs.COMMITTED_RUNS / "wgrl17-lr2e4-s1" / "model_999.pt"
    assert committed.is_file()
    for local in ("runs/wgrl17-lr2e4-s1/checkpoints/model_999.pt",
                  "/elsewhere/runs/wgrl17-lr2e4-s1/model_999.pt"):
        assert runs.committed_copy(local) == committed
    for other in ("runs/wgrl17-lr2e4-s1/checkpoints/model_12345.pt", "model_999.pt",
                  "runs/model_999.pt"):
        assert runs.committed_copy(other) == Path(other)  # no committed copy: as it is
    command = train_command({"init_from": "runs/wgrl17-lr2e4-s1/checkpoints/model_999.pt",
                             "init_optimizer": True}, 10)
    assert "--init-from docs/results/runs/wgrl17-lr2e4-s1/model_999.pt --init-optimizer" in command
