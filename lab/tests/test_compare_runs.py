"""lab/scripts/compare_runs.py: runs side by side at the same iterations."""

import json

from lab_scripts import load_script


def write_run(path, n, beyond=None):
    path.mkdir()
    lines = []
    for it in range(n):
        row = {"iteration": it, "bars_reached": 0.1 * it, "waypoint_pass_rate": [0.5] * 5,
               "mean_episode_length": 100.0, "action_std": [0.02] * 10}
        if beyond is not None:
            row["mean_beyond_limit"] = [beyond] * 10
        lines.append(json.dumps(row))
    (path / "metrics.jsonl").write_text("\n".join(lines) + "\n")


def test_runs_are_compared_over_the_iterations_they_share_with_the_rolls_past_limits(
        tmp_path, capsys):
    compare = load_script("compare_runs")
    write_run(tmp_path / "a", 20, beyond=0.25)
    write_run(tmp_path / "b", 10, beyond=0.75)
    compare.main([str(tmp_path / "a"), str(tmp_path / "b"), "--window", "5"])
    out = capsys.readouterr().out
    assert "iterations 0..9" in out and "roll means past their limit" in out
    rows = [line for line in out.splitlines() if "|" in line and line[:5].strip().isdigit()]
    assert len(rows) == 2  # 0-4 and 5-9: b stops at 9
    a, b = (cell.split() for cell in rows[0].split("|")[1:])
    assert a[0] == "0.200" and b[0] == "0.200"  # bars: the mean of 0.0..0.4
    assert a[-4:] == ["0.25", "0.25", "0.0100", "0.0100"]  # std 0.02 actions = 0.01 rad
    assert b[-4:-2] == ["0.75", "0.75"]


def test_runs_from_before_the_limit_share_compare_without_it(tmp_path, capsys):
    compare = load_script("compare_runs")
    write_run(tmp_path / "old", 4)
    write_run(tmp_path / "new", 4, beyond=0.5)
    compare.main([str(tmp_path / "old"), str(tmp_path / "new"), "--window", "4"])
    out = capsys.readouterr().out
    assert "roll means past" not in out
    row = next(line for line in out.splitlines() if line.startswith("    0-3"))
    assert len(row.split("|")[2].split()) == 7  # bars, five passes, length


def test_the_rolls_and_the_scale_are_read_from_the_runs_config(tmp_path, capsys):
    compare = load_script("compare_runs")
    write_run(tmp_path / "a", 4, beyond=0.5)
    (tmp_path / "a" / "config.yaml").write_text("task: {action_scale: 0.25}\n")
    compare.main([str(tmp_path / "a"), "--window", "4"])
    row = next(line for line in capsys.readouterr().out.splitlines()
               if line.startswith("    0-3"))
    assert row.split("|")[1].split()[-2:] == ["0.0050", "0.0050"]  # 0.02 actions * 0.25
