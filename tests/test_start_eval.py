"""The hardware start evaluated during training: logged, the best checkpoint kept."""

import json

import pytest
import torch
from click.testing import CliRunner

from brachia_cli.cli import cli
from brachia_cli.train import start_eval


def run(*args):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def rows(run_dir):
    return [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]


EVAL = ["--eval-every", "1", "--eval-episodes", "2", "--eval-seconds", "0.4"]


def test_every_evaluation_is_logged_and_the_best_checkpoint_kept(tmp_path):
    args = ["--engine", "mujoco", "--num-envs", "4", "--runs-dir", str(tmp_path),
            "--run-name", "e", *EVAL]
    result = run("train", *args, "--iterations", "3")
    assert result.exit_code == 0, result.output
    out = tmp_path / "e"
    logged = [r["start_eval"] for r in rows(out)]
    assert [e["iteration"] for e in logged] == [0, 1, 2]
    assert all(e["course"] == "flat400" and e["episodes"] == 2 and len(e["bars_reached"]) == 2
               for e in logged)
    best = json.loads((out / "checkpoints" / "best.json").read_text())
    first_best = max(logged, key=start_eval.score)  # max keeps the first of equals
    assert best == first_best
    assert torch.load(out / "checkpoints" / "best.pt", weights_only=True)["iter"] \
        == best["iteration"]
    assert f"best from the hardware start: iteration {best['iteration']}" in result.output

    # resume reads the best so far: a planted better one is not displaced
    planted = {**best, "iteration": 1, "bars_reached_mean": 99.0,
               "bars_before_stop_mean": 99.0}
    (out / "checkpoints" / "best.json").write_text(json.dumps(planted))
    result = run("train", "--resume", "e", "--runs-dir", str(tmp_path), "--iterations", "4")
    assert result.exit_code == 0, result.output
    assert rows(out)[-1]["start_eval"]["iteration"] == 3
    assert json.loads((out / "checkpoints" / "best.json").read_text()) == planted


def test_without_eval_every_nothing_is_evaluated(tmp_path):
    result = run("train", "--engine", "mujoco", "--num-envs", "4", "--iterations", "1",
                 "--runs-dir", str(tmp_path), "--run-name", "n")
    assert result.exit_code == 0, result.output
    assert "start_eval" not in rows(tmp_path / "n")[0]
    assert not (tmp_path / "n" / "checkpoints" / "best.pt").exists()


def test_an_unknown_eval_course_is_refused_before_training(tmp_path):
    result = run("train", "--engine", "mujoco", "--num-envs", "4", "--iterations", "1",
                 "--runs-dir", str(tmp_path), "--run-name", "u", "--eval-every", "1",
                 "--eval-course", "moonbars")
    assert result.exit_code == 2
    assert "moonbars" in result.output and "Traceback" not in result.output
    assert not (tmp_path / "u" / "checkpoints").exists()


def test_the_evaluation_is_brachia_evals(tmp_path):
    report = tmp_path / "eval.json"
    result = run("eval", "--policy", "default", "--course", "flat400", "--episodes", "2",
                 "--seconds", "6", "--json", str(report))
    assert result.exit_code == 0, result.output
    from brachia_cli.policy.runs import resolve_checkpoint

    ours = start_eval.evaluate_checkpoint(resolve_checkpoint("default"), "mujoco",
                                          "flat400", episodes=2, seconds=6)
    theirs = json.loads(report.read_text())
    assert ours["bars_reached"] == [e["bars_reached"] for e in theirs["per_episode"]]
    assert ours["falls"] == theirs["total"]["falls"]
    for key in ("overspeeds", "overspeeds_peak"):
        assert ours[key] == theirs["total"][key]
    assert ours["bars_reached_mean"] == pytest.approx(theirs["total"]["bars_reached_mean"])
    assert ours["bars_before_stop_mean"] == pytest.approx(
        theirs["total"]["bars_before_stop_mean"])
    assert ours["envelope_stopped"] == theirs["total"]["envelope_stopped"]


def result_of(bars, falls=0):
    return {"iteration": len(bars), "bars_reached_mean": sum(bars) / len(bars),
            "bars_reached": bars, "no_bar": sum(b == 0 for b in bars), "falls": falls}


def test_best_is_more_bars_then_fewer_trials_without_one_then_fewer_falls(tmp_path):
    checkpoint = tmp_path / "model.pt"
    checkpoint.write_bytes(b"first")
    best = start_eval.keep_if_best(result_of([2, 2], falls=1), checkpoint, tmp_path, None)
    assert (tmp_path / "best.pt").read_bytes() == b"first"
    checkpoint.write_bytes(b"second")
    # the same mean with a trial that reached no bar, or an equal result: not better
    assert start_eval.keep_if_best(result_of([4, 0]), checkpoint, tmp_path, best) == best
    assert start_eval.keep_if_best(result_of([2, 2], falls=1), checkpoint, tmp_path,
                                   best) == best
    assert (tmp_path / "best.pt").read_bytes() == b"first"
    # the same bars with fewer falls is better
    best = start_eval.keep_if_best(result_of([2, 2]), checkpoint, tmp_path, best)
    assert best["falls"] == 0 and (tmp_path / "best.pt").read_bytes() == b"second"
    assert start_eval.read_best(tmp_path) == best
    # more bars per trial beats everything else
    checkpoint.write_bytes(b"third")
    best = start_eval.keep_if_best(result_of([5, 0], falls=2), checkpoint, tmp_path, best)
    assert best["bars_reached"] == [5, 0] and (tmp_path / "best.pt").read_bytes() == b"third"
    (tmp_path / "best.json").write_text("{not json")
    assert start_eval.read_best(tmp_path) is None


def test_bars_the_envelope_would_have_stopped_do_not_count(tmp_path):
    """A checkpoint whose trials deploy would stop early loses to one with fewer bars in
    all that deploy lets it make; a record from before the envelope counted its bars."""
    checkpoint = tmp_path / "model.pt"
    checkpoint.write_bytes(b"fast")
    fast = dict(result_of([30, 30]), bars_before_stop_mean=6.0)
    best = start_eval.keep_if_best(fast, checkpoint, tmp_path, None)
    checkpoint.write_bytes(b"kept")
    kept = dict(result_of([22, 22]), bars_before_stop_mean=22.0)
    best = start_eval.keep_if_best(kept, checkpoint, tmp_path, best)
    assert best == kept and (tmp_path / "best.pt").read_bytes() == b"kept"
    old = result_of([25, 25])  # written before the field: 25 bars
    assert start_eval.score(old) > start_eval.score(kept)
    line = start_eval.describe(dict(fast, course="flat400", episodes=2, seconds=60.0), kept)
    assert "30.00 bars per trial" in line and "6.00 before the envelope's stop" in line
    assert "(best: iteration 2, 22.00)" in line


def test_a_stop_during_an_evaluation_still_logs_and_saves_the_iteration(tmp_path,
                                                                         monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(start_eval, "evaluate_checkpoint", interrupted)
    result = CliRunner().invoke(cli, ["train", "--engine", "mujoco", "--num-envs", "4",
                                      "--iterations", "3", "--runs-dir", str(tmp_path),
                                      "--run-name", "x", *EVAL])
    assert result.exit_code == 130, result.output
    out = tmp_path / "x"
    assert [r["iteration"] for r in rows(out)] == [0]
    assert "start_eval" not in rows(out)[0]
    assert torch.load(out / "checkpoints" / "latest.pt", weights_only=True)["iter"] == 0


def test_several_engines_count_the_worse_ones_bars_and_every_fall():
    from brachia_cli.train.start_eval import combined, score

    mujoco = {"engine": "mujoco", "episodes": 2, "seconds": 60.0, "seed": 0,
              "bars_reached_mean": 20.0, "bars_reached": [19, 21], "no_bar": 0, "falls": 1,
              "overspeeds": 0, "overspeeds_peak": 1}
    pybullet = dict(mujoco, engine="pybullet", bars_reached_mean=5.0, bars_reached=[1, 9],
                    falls=0, overspeeds_peak=0)
    both = combined({"mujoco": mujoco, "pybullet": pybullet})
    assert both["engine"] == "mujoco+pybullet" and both["bars_reached_mean"] == 5.0
    assert both["falls"] == 1 and both["overspeeds_peak"] == 1 and both["no_bar"] == 0
    assert both["bars_reached"] == [19, 21, 1, 9]
    assert both["engines"] == {"mujoco": mujoco, "pybullet": pybullet}
    # a checkpoint good in one engine only loses to one fair in both
    fair = combined({"mujoco": dict(mujoco, bars_reached_mean=12.0),
                     "pybullet": dict(pybullet, bars_reached_mean=11.0)})
    assert score(fair) > score(both)
