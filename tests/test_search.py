"""``brachia search``: the base and its perturbed copies evaluated on the hardware start,
the best kept as a checkpoint that ships; resumable; bad input is one line."""

from __future__ import annotations

import json

import pytest
import torch
import yaml
from click.testing import CliRunner

from brachia_cli.cli import cli
from brachia_cli.policy import runs
from brachia_cli.policy.load import load_policy
from brachia_cli.train.search import SearchConfig, perturbed
from brachia_cli.train.search import search as run_search
from brachia_cli.train.start_eval import score

pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit.load` is deprecated:DeprecationWarning")

#: the run of the shipped default, which the searches here start from
BASE_RUN = "wgrl17-stop-s3"
QUICK = ["--episodes", "2", "--seconds", "3", "--seeds", "0,1", "--confirm-seeds", "2"]


@pytest.fixture(scope="module")
def base_checkpoint(tmp_path_factory) -> str:
    """A run to search around: the shipped default's checkpoint, with a training curve
    beside it. Its training is taken as from scratch (no ``init_from``), so that the
    searched policy ships with no start checkpoint to carry."""
    run = tmp_path_factory.mktemp("base") / BASE_RUN
    (run / "checkpoints").mkdir(parents=True)
    checkpoint = torch.load(runs.resolve_checkpoint(None), map_location="cpu",
                            weights_only=False)
    checkpoint["infos"]["train_config"]["init_from"] = None
    torch.save(checkpoint, run / "checkpoints" / "latest.pt")
    lines = [json.dumps({"iteration": i, "bars_reached": 0.1 * i}) for i in range(3)]
    (run / "metrics.jsonl").write_text("\n".join(lines) + "\n")
    return str(run / "checkpoints" / "latest.pt")


def brachia(*args: str):
    return CliRunner().invoke(cli, list(args))


def lines(run_dir):
    return [json.loads(line) for line in (run_dir / "search.jsonl").read_text().splitlines()]


def same_actor(a, b) -> bool:
    sa, sb = a.actor.state_dict(), b.actor.state_dict()
    return all(torch.equal(sa[k], sb[k]) for k in sa)


def test_a_search_keeps_the_best_candidate_and_ships(base_checkpoint, tmp_path, robot, monkeypatch):
    result = brachia("search", base_checkpoint, "--candidates", "2", *QUICK, "--run-name", "s",
                     "--runs-dir", str(tmp_path))
    assert result.exit_code == 0, result.output
    out = tmp_path / "s"
    rows = lines(out)
    assert [r["candidate"] for r in rows] == [-1, 0, 1]  # the base first
    assert all([p["seed"] for p in r["per_seed"]] == [0, 1] for r in rows)
    assert all(len(p["bars_reached"]) == 2 for r in rows for p in r["per_seed"])
    best = max(rows, key=score)
    kept = load_policy(out, robot)
    base = load_policy(base_checkpoint, robot)
    expected = base if best["candidate"] < 0 else perturbed(base, 1e-4, best["candidate"])
    assert same_actor(kept, expected)
    ckpt = torch.load(runs.latest_checkpoint(out), weights_only=True)
    assert ckpt["infos"]["search"]["candidate"] == best["candidate"]
    config = yaml.safe_load((out / "config.yaml").read_text())
    assert config["run_name"] == "s" and config["search"]["base_run"] == BASE_RUN
    assert config["search"]["seeds"] == [0, 1] and config["search"]["candidates"] == 2
    assert (out / "metrics.jsonl").is_file()  # the base's training curve
    assert "--seed 3" in result.output  # a seed neither chose nor checked it
    confirmed = json.loads((out / "confirm.json").read_text())
    assert confirmed["seeds"] == [2] and confirmed["candidate"] == best["candidate"]
    assert [p["seed"] for p in confirmed["base"]["per_seed"]] == [2]
    assert confirmed["holds"] == (best["candidate"] < 0 or confirmed["best"]
                                  ["bars_reached_mean"] > confirmed["base"]["bars_reached_mean"])

    # resume evaluates only the new candidates
    result = brachia("search", "--resume", "s", "--runs-dir", str(tmp_path),
                     "--candidates", "3")
    assert result.exit_code == 0, result.output
    assert [r["candidate"] for r in lines(out)] == [-1, 0, 1, 2]
    assert yaml.safe_load((out / "config.yaml").read_text())["search"]["candidates"] == 3

    # it ships, and the README names the search and gives its command
    monkeypatch.setenv(runs.POLICIES_ENV, str(tmp_path / "policies"))
    result = brachia("ship", str(out), "--name", "searched")
    assert result.exit_code == 0, result.output
    readme = (tmp_path / "policies" / "searched" / "README.md").read_text()
    assert "| searched |" in readme and "the best of a random search around" in readme
    assert f"--run-name {BASE_RUN}" in readme  # the base's training, then the search
    assert f"brachia search {base_checkpoint} --sigma 0.0001 --candidates 3" in readme
    assert "--run-name s\n" in readme


def test_perturbed_copies_differ_by_seed_and_leave_the_base_alone(base_checkpoint, robot):
    base = load_policy(base_checkpoint, robot)
    before = {k: v.clone() for k, v in base.actor.state_dict().items()}
    a, b = perturbed(base, 1e-4, 0), perturbed(base, 1e-4, 1)
    assert not same_actor(a, b) and same_actor(perturbed(base, 1e-4, 0), a)
    assert all(torch.equal(base.actor.state_dict()[k], v) for k, v in before.items())


def test_an_interrupted_search_keeps_what_it_evaluated(base_checkpoint, tmp_path, monkeypatch):
    import brachia_cli.train.search as search_module

    calls = []

    def evaluate(policy, robot, cfg, course):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return {"bars_reached_mean": 1.0, "no_bar": 0, "falls": 0, "per_seed": []}

    monkeypatch.setattr(search_module, "evaluate_candidate", evaluate)
    cfg = SearchConfig(base=base_checkpoint, candidates=3, episodes=1, seconds=1.0, seeds=(0,),
                       confirm_seeds=())
    result = run_search(cfg, "i", tmp_path)
    assert result["interrupted"] and result["evaluated"] == 1
    assert runs.latest_checkpoint(tmp_path / "i").is_file()
    result = run_search(None, "i", tmp_path, resume=True)
    assert not result["interrupted"] and [r["candidate"] for r in lines(tmp_path / "i")] \
        == [-1, 0, 1, 2]


@pytest.mark.parametrize("args, says", [
    (["--run-name", "x", "--seeds", "0,a"], "--seeds '0,a': comma-separated integers"),
    (["--run-name", "x", "--seeds", "1,1"], "none twice"),
    (["--run-name", "x", "--course", "moonbars"], "moonbars"),
    (["--run-name", "x", "--seeds", "0,1", "--confirm-seeds", "1,2"], "overlap the search's"),
])
def test_bad_input_is_one_line(base_checkpoint, tmp_path, args, says):
    result = brachia("search", base_checkpoint, "--candidates", "1", "--runs-dir", str(tmp_path),
                     *args)
    assert result.exit_code == 2, result.output
    assert says in result.output and "Traceback" not in result.output


def test_an_existing_run_or_a_missing_search_is_named(base_checkpoint, tmp_path):
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "x").write_text("")
    result = brachia("search", base_checkpoint, "--run-name", "taken", "--runs-dir", str(tmp_path))
    assert result.exit_code == 2 and "already exists" in result.output
    result = brachia("search", "--resume", "nothing", "--runs-dir", str(tmp_path))
    assert result.exit_code == 2 and "no search to resume" in result.output
    result = brachia("search", "--runs-dir", str(tmp_path))
    assert result.exit_code == 2 and "give POLICY and --run-name" in result.output


def test_sigterm_stops_a_search_with_what_it_evaluated_kept(base_checkpoint, tmp_path, monkeypatch):
    import os
    import signal

    import brachia_cli.train.search as search_module

    calls = []

    def evaluate(policy, robot, cfg, course):
        calls.append(1)
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGTERM)
        return {"bars_reached_mean": float(len(calls)), "no_bar": 0, "falls": 0,
                "per_seed": []}

    monkeypatch.setattr(search_module, "evaluate_candidate", evaluate)
    before = signal.getsignal(signal.SIGTERM)
    cfg = SearchConfig(base=base_checkpoint, candidates=3, episodes=1, seconds=1.0, seeds=(0,),
                       confirm_seeds=())
    result = run_search(cfg, "t", tmp_path)
    assert result["interrupted"] and result["evaluated"] == 1
    assert signal.getsignal(signal.SIGTERM) is before  # put back


def test_a_line_cut_by_a_crash_is_dropped_and_the_search_goes_on(base_checkpoint, tmp_path,
                                                                  monkeypatch):
    import brachia_cli.train.search as search_module

    def evaluate(policy, robot, cfg, course):
        return {"bars_reached_mean": 1.0, "no_bar": 0, "falls": 0, "per_seed": []}

    monkeypatch.setattr(search_module, "evaluate_candidate", evaluate)
    cfg = SearchConfig(base=base_checkpoint, candidates=1, episodes=1, seconds=1.0, seeds=(0,),
                       confirm_seeds=())
    run_search(cfg, "c", tmp_path)
    log = tmp_path / "c" / "search.jsonl"
    log.write_text(log.read_text() + '{"candidate": 1, "bars_re')  # cut mid-line
    run_search(None, "c", tmp_path, resume=True, candidates=2)
    assert [r["candidate"] for r in lines(tmp_path / "c")] == [-1, 0, 1]
