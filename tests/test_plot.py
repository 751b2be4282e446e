"""Learning curves over seeds and the curriculum figure, from synthetic run directories."""

import json

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from brachia_cli.analysis.curves import (
    group_runs,
    learning_curves,
    load_metrics,
    moving_average,
    plot_curriculum,
    plot_learning_curves,
    resolve_run,
    summarize_run,
)
from brachia_cli.cli import cli
from brachia_cli.errors import BrachiaError

ITERATIONS = 20
STAGE2_START = 12


def bars_reached(group: int, seed: int, iteration: int) -> float:
    """A made-up learning curve: group 1 learns faster, seeds differ by a constant."""
    return (1.0 + group) * 0.1 * iteration + 0.5 * seed


def make_run(root, name, *, reward="wgrl-d", ablation=None, seed=0, group=0, iterations=ITERATIONS):
    run_dir = root / name
    run_dir.mkdir(parents=True)
    config = {"run_name": name, "seed": seed, "reward": reward, "ablation": ablation}
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config))
    rows = []
    for i in range(iterations):
        rows.append(
            {
                "iteration": i,
                "stage": 1 if i < STAGE2_START else 2,
                "bars_reached": bars_reached(group, seed, i),
                "waypoint_pass_rate": [min(1.0, 0.05 * i * (k + 1) / 5) for k in range(5)],
                "waypoint_threshold": [0.03 + 0.01 * i * (5 - k) / 5 for k in range(5)],
                "mean_reward": None if i == 0 else float(i),
                "samples_per_s": 8000.0,
            }
        )
    (run_dir / "metrics.jsonl").write_text("".join(json.dumps(row) + "\n" for row in rows))
    return run_dir


@pytest.fixture
def runs(tmp_path):
    """2 groups × 3 seeds: the full reward (wgrl-d) and an ablation of it."""
    root = tmp_path / "runs"
    full = [make_run(root, f"wgrl-d-s{seed}", seed=seed) for seed in range(3)]
    ablated = [
        make_run(root, f"pos+succ-s{seed}", ablation="pos+succ", seed=seed, group=1)
        for seed in range(3)
    ]
    return full + ablated


def test_runs_are_grouped_by_ablation_else_reward_with_seeds_as_members(runs):
    groups = group_runs(reversed(runs))
    assert list(groups) == ["pos+succ", "wgrl-d"]  # order of first appearance
    assert [run.seed for run in groups["wgrl-d"]] == [0, 1, 2]  # sorted by seed
    assert [run.name for run in groups["pos+succ"]] == ["pos+succ-s0", "pos+succ-s1", "pos+succ-s2"]


def test_the_same_run_given_twice_is_an_error(runs):
    with pytest.raises(BrachiaError, match="given twice"):
        group_runs([runs[0], runs[1], runs[0]])


def test_group_mean_and_std_are_over_seeds(runs):
    full, ablated = learning_curves(runs)
    assert full.label == "wgrl-d" and len(full.runs) == 3
    assert full.values.shape == (3, ITERATIONS)
    seeds = np.array([0.0, 1.0, 2.0])
    expected = 0.1 * 19 + 0.5 * seeds
    assert full.mean[-1] == pytest.approx(expected.mean())
    assert full.std[-1] == pytest.approx(expected.std())  # ddof=0
    assert ablated.mean[-1] == pytest.approx((0.2 * 19 + 0.5 * seeds).mean())
    assert full.stage2_start == STAGE2_START


def test_seeds_are_aligned_on_the_iterations_they_all_logged(tmp_path):
    root = tmp_path / "runs"
    dirs = [make_run(root, "a", seed=0), make_run(root, "b", seed=1, iterations=15)]
    (curve,) = learning_curves(dirs)
    assert curve.iterations.tolist() == list(range(15))


def test_null_values_are_left_out_of_mean_not_fatal(runs):
    full, _ = learning_curves(runs, metric="mean_reward")
    assert np.isnan(full.mean[0])  # every seed logged null at iteration 0
    assert full.mean[5] == pytest.approx(5.0)


def test_moving_average_is_trailing_and_ignores_nan():
    values = np.array([[1.0, np.nan, 3.0, 5.0, 7.0]])
    assert moving_average(values, 2)[0].tolist() == [1.0, 1.0, 3.0, 4.0, 6.0]
    assert moving_average(values, 1)[0, 2] == 3.0


def test_learning_curves_png_is_written_with_the_bar_panel(runs, tmp_path):
    out = tmp_path / "figs" / "comp2.png"
    result = plot_learning_curves(runs, out, smooth=3)
    assert out.stat().st_size > 10_000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert result.bars_iteration == ITERATIONS - 1
    assert [(group.label, len(group.runs)) for group in result.groups] == [
        ("wgrl-d", 3),
        ("pos+succ", 3),
    ]


def test_the_bar_panel_can_be_taken_at_a_chosen_iteration_or_left_out(runs, tmp_path):
    assert plot_learning_curves(runs, tmp_path / "at.png", bars_at=10).bars_iteration == 10
    assert plot_learning_curves(runs, tmp_path / "no.png", bars=False).bars_iteration is None
    with pytest.raises(BrachiaError, match="iteration 500 is not logged"):
        plot_learning_curves(runs, tmp_path / "bad.png", bars_at=500)


def test_unknown_metric_lists_the_numeric_ones(runs, tmp_path):
    with pytest.raises(BrachiaError, match="no metric 'bars'.*bars_reached"):
        plot_learning_curves(runs, tmp_path / "x.png", metric="bars")


def test_curriculum_png_is_written(runs, tmp_path):
    out = tmp_path / "curriculum.png"
    assert plot_curriculum(runs[0], out) == out
    assert out.stat().st_size > 10_000


def test_missing_metrics_file_is_an_error_naming_it(tmp_path):
    run_dir = tmp_path / "empty-run"
    run_dir.mkdir()
    with pytest.raises(BrachiaError, match=r"empty-run/metrics\.jsonl: missing"):
        load_metrics(run_dir)
    with pytest.raises(BrachiaError, match="no such run directory"):
        load_metrics(tmp_path / "nowhere")


def test_malformed_line_is_an_error_with_its_line_number(runs):
    path = runs[0] / "metrics.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    lines[2] = '{"iteration": 2, "bars_reached": \n'
    path.write_text("".join(lines))
    with pytest.raises(BrachiaError, match=r"metrics\.jsonl line 3: not valid JSON"):
        load_metrics(runs[0])


def test_a_line_without_an_integer_iteration_is_an_error(runs):
    path = runs[0] / "metrics.jsonl"
    path.write_text(path.read_text() + '{"iteration": "7"}\n')
    with pytest.raises(BrachiaError, match=f"line {ITERATIONS + 1}: 'iteration' must be"):
        load_metrics(runs[0])


def test_the_unfinished_last_line_of_a_live_run_is_skipped(runs):
    path = runs[0] / "metrics.jsonl"
    path.write_text(path.read_text() + '{"iteration": 20, "bars_')
    assert len(load_metrics(runs[0])) == ITERATIONS


def test_a_run_name_is_looked_up_under_runs(runs, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert resolve_run("wgrl-d-s1").resolve() == runs[1].resolve()
    assert resolve_run(runs[1]) == runs[1]
    with pytest.raises(BrachiaError, match="no such run directory"):
        resolve_run("nope")


@pytest.fixture
def invoke():
    runner = CliRunner()
    return lambda *args: runner.invoke(cli, [str(a) for a in args], catch_exceptions=False)


def test_cli_plot_curves_by_run_name_writes_the_figure(runs, tmp_path, monkeypatch, invoke):
    monkeypatch.chdir(tmp_path)
    names = [run.name for run in runs]
    result = invoke("plot", "curves", *names, "-o", "out/curves.png", "--smooth", "2")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "out" / "curves.png").stat().st_size > 0
    assert "out/curves.png" in result.output
    assert "wgrl-d" in result.output and "pos+succ" in result.output


def test_cli_plot_curriculum_writes_the_figure(runs, tmp_path, invoke):
    out = tmp_path / "curriculum.png"
    result = invoke("plot", "curriculum", runs[0], "-o", out)
    assert result.exit_code == 0, result.output
    assert out.stat().st_size > 0 and str(out) in result.output


def test_a_waypoint_metric_is_plotted_by_element(runs, tmp_path):
    full, _ = learning_curves(runs, metric="waypoint_threshold[1]")
    # make_run: threshold of w(k+1) at iteration i is 0.03 + 0.01 i (5 - k) / 5
    assert full.mean[-1] == pytest.approx(0.03 + 0.01 * (ITERATIONS - 1) * 4 / 5)
    with pytest.raises(BrachiaError, match=r"has 5 elements, no \[7\]"):
        learning_curves(runs, metric="waypoint_threshold[7]")
    with pytest.raises(BrachiaError, match="not a number"):
        learning_curves(runs, metric="waypoint_threshold")
    out = tmp_path / "w2.png"
    result = CliRunner().invoke(cli, ["plot", "curves", *map(str, runs), "--metric",
                                      "waypoint_pass_rate[0]", "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert out.stat().st_size > 0


def test_run_summary_adds_up_the_wall_time_of_a_resumed_run(tmp_path):
    run_dir = make_run(tmp_path, "r", iterations=6)
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    for row, wall in zip(rows, [10.0, 20.0, 30.0, 5.0, 15.0, 25.0], strict=True):  # resumed
        row["wall_s"] = wall
    (run_dir / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    summary = summarize_run(run_dir)
    assert summary["wall_s"] == pytest.approx(55.0) and summary["segments"] == 2


def test_cli_bad_run_exits_2_with_one_line(runs, tmp_path, invoke):
    (runs[0] / "metrics.jsonl").unlink()
    result = invoke("plot", "curves", *runs, "-o", tmp_path / "x.png")
    assert result.exit_code == 2
    assert len(result.output.strip().splitlines()) == 1
    assert "metrics.jsonl: missing" in result.output
    assert "Traceback" not in result.output


def test_the_deploy_log_figure_has_a_legend_for_both_panels(robot):
    from brachia_cli.analysis.deploy_log import deploy_log_figure

    cycles = [{"t": 0.02 * i, "q": list(robot.default_pose), "imu_quat": [1.0, 0, 0, 0],
               "phase": int(i >= 50)} for i in range(100)]
    events = [{"event": "safety", "t": 1.5, "rule": "tilt"}]
    fig = deploy_log_figure({"header": True}, cycles, events, robot, "synthetic")
    top = [ax.get_legend() for ax in fig.axes[:2] if ax.get_legend() is not None]
    assert len(top) == 1  # one legend for the twin axes of the top panel
    assert {t.get_text() for t in top[0].get_texts()} == {
        "torso x (forward)", "torso pitch", "safety stop", "phase switch"}
    bottom = {t.get_text() for t in fig.axes[2].get_legend().get_texts()}
    assert {"torso energy", "e_ref", "phase switch"} <= bottom


def make_eval_run(root, name, evals, *, course="flat400", every=5, iterations=20):
    """A run whose every ``every``-th iteration has a start_eval: ``evals`` gives each
    one's (bars per trial, trials with no bar, falls)."""
    run_dir = root / name
    run_dir.mkdir(parents=True)
    (run_dir / "config.yaml").write_text(yaml.safe_dump({"run_name": name, "seed": 0}))
    rows = []
    for i in range(iterations):
        row = {"iteration": i, "stage": 1, "bars_reached": 0.1 * i,
               "episode": {"bars_reached": 0.05 * i} if i % 2 else {}}
        if (i + 1) % every == 0:
            bars, none, falls = evals[(i + 1) // every - 1]
            row["start_eval"] = {"iteration": i, "course": course, "episodes": 10,
                                 "seconds": 30.0, "bars_reached_mean": bars,
                                 "no_bar": none, "falls": falls}
        rows.append(row)
    (run_dir / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    return run_dir


def test_start_eval_curves_mark_the_best_evaluation(tmp_path):
    from brachia_cli.analysis.curves import start_eval_series

    run = make_eval_run(tmp_path, "a", [(3.0, 1, 0), (4.0, 2, 0), (4.0, 1, 1), (2.0, 0, 0)])
    s = start_eval_series(run)
    assert s.iterations.tolist() == [4, 9, 14, 19]
    assert s.best() == 2  # 4 bars, one trial with none beats two
    assert np.isnan(s.train_bars[0]) and s.train_bars[1] == pytest.approx(0.05)
    other = make_eval_run(tmp_path, "b", [(1.0, 0, 0)] * 4)
    result = CliRunner().invoke(cli, ["plot", "start-eval", str(run), str(other), "-o",
                                      str(tmp_path / "start.png")])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "start.png").stat().st_size > 0
    assert "4.00 (1) @14" in result.output and "3.00 (1) @4" in result.output


def test_start_eval_curves_refuse_runs_without_or_with_mixed_evaluations(tmp_path):
    plain = make_run(tmp_path, "plain")
    result = CliRunner().invoke(cli, ["plot", "start-eval", str(plain), "-o",
                                      str(tmp_path / "x.png")])
    assert result.exit_code == 2 and "no start_eval rows" in result.output
    a = make_eval_run(tmp_path, "a", [(1.0, 0, 0)] * 4)
    b = make_eval_run(tmp_path, "b", [(1.0, 0, 0)] * 4, course="circular36")
    result = CliRunner().invoke(cli, ["plot", "start-eval", str(a), str(b), "-o",
                                      str(tmp_path / "x.png")])
    assert result.exit_code == 2 and "evaluations differ" in result.output
