"""Policies and runs resolve predictably, in one place (brachia_cli/policy/runs.py): a checkpoint
file, a run directory in either layout, a run name along the search path, a shipped
policy by name; the notebook's runs only when asked for; outputs about a notebook run
never go into the repository."""

import os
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
    """cwd outside the repository, no $BRACHIA_RUNS, the notebook's runs and the policies
    in tmp."""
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


def test_a_run_name_is_found_under_runs_dir_brachia_runs_then_runs(elsewhere, monkeypatch):
    _, local = _run(elsewhere / "cwd" / "runs", "r")
    assert runs.resolve_checkpoint("r").resolve() == local.resolve()
    _, env = _run(elsewhere / "env", "r")
    monkeypatch.setenv(runs.RUNS_ENV, str(elsewhere / "env"))
    assert runs.resolve_checkpoint("r") == env
    _, given = _run(elsewhere / "given", "r")
    assert runs.resolve_checkpoint("r", runs_dir=elsewhere / "given") == given
    assert runs.resolve_run("r") == elsewhere / "env" / "r"


def test_the_notebooks_runs_are_found_only_when_asked_for(elsewhere, monkeypatch):
    _, committed = _run(elsewhere / "committed", "n", layout="old")
    assert runs.COMMITTED_RUNS not in runs.search_path()
    with pytest.raises(BrachiaError, match="no policy 'n'"):
        runs.resolve_checkpoint("n")
    assert runs.resolve_checkpoint("n", runs_dir=runs.COMMITTED_RUNS) == committed
    monkeypatch.setenv(runs.RUNS_ENV, str(runs.COMMITTED_RUNS))
    assert runs.resolve_checkpoint("n") == committed
    # asked for, it is read; what is written about it goes to the first writable runs dir
    assert runs.results_dir(committed) == Path("runs") / "n" / "results"
    monkeypatch.setenv(runs.RUNS_ENV,
                       os.pathsep.join([str(runs.COMMITTED_RUNS), str(elsewhere / "mine")]))
    assert runs.results_dir(committed, runs_dir=runs.COMMITTED_RUNS) == \
        elsewhere / "mine" / "n" / "results"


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


def test_the_readme_policies_are_found_from_any_folder(tmp_path, monkeypatch):
    """Each ``--policy`` the README's commands give resolves from outside the checkout
    (a shipped policy's name, or a path in it), with nothing else on the search path."""
    monkeypatch.delenv(runs.RUNS_ENV, raising=False)
    monkeypatch.delenv(runs.POLICIES_ENV, raising=False)
    readme = (runs.PROJECT_ROOT / "README.md").read_text()
    names = {line.split("--policy ")[1].split()[0] for line in readme.splitlines()
             if line.startswith("brachia ") and "--policy " in line}
    monkeypatch.chdir(tmp_path)
    for name in names:
        path = Path(name)
        given = name if path.name == name else runs.PROJECT_ROOT / path
        assert runs.is_read_only(runs.resolve_checkpoint(given)), name


def test_the_readme_commands_without_a_policy_have_a_shipped_default(monkeypatch):
    """README's 'Then' commands give no --policy: the repository ships policies/default/."""
    from brachia_cli.policy.load import load_policy
    from brachia_cli.robot.model import load_robot

    monkeypatch.delenv(runs.POLICIES_ENV, raising=False)
    ckpt = runs.default_policy()
    assert ckpt.is_relative_to(runs.POLICIES_DIR / runs.DEFAULT_POLICY)
    assert runs.is_read_only(ckpt)
    assert load_policy(None, load_robot()).path == ckpt


def test_a_runs_checkpoint_is_found_as_its_notebook_copy(elsewhere):
    """A fresh clone has no runs/: a checkpoint saved under runs/ is found in the notebook's
    copy of the run, ``lab/runs/<run>/<file>``."""
    assert runs.committed_copy("x") == Path("x")
    committed = runs.COMMITTED_RUNS / "r" / "model_999.pt"
    committed.parent.mkdir(parents=True)
    committed.write_bytes(b"checkpoint")
    for local in ("runs/r/checkpoints/model_999.pt", "/elsewhere/runs/r/model_999.pt"):
        assert runs.committed_copy(local) == committed
    for other in ("runs/r/checkpoints/model_12345.pt", "model_999.pt", "runs/model_999.pt"):
        assert runs.committed_copy(other) == Path(other)  # no notebook copy: as it is


def test_the_notebooks_runs_are_lab_runs_and_off_the_default_search_path():
    assert runs.COMMITTED_RUNS == runs.PROJECT_ROOT / "lab" / "runs"
    assert all(not folder.resolve().is_relative_to(runs.PROJECT_ROOT / "lab")
               for folder in runs.search_path())
    assert "the notebook's: --runs-dir lab/runs" in " ".join(
        CliRunner().invoke(cli, ["eval", "--help"]).output.split())
