"""lab/scripts/episode_stats.py: a run's bars and episode statistics in window means."""

import json

import pytest
from lab_scripts import load_script


def test_window_means_of_the_metrics_and_their_episode_field(tmp_path, capsys):
    rows = [{"iteration": i, "bars_reached": float(i),
             **({"episode": {"falls": 0.5 if i < 2 else 0.0}} if i != 1 else {})}
            for i in range(5)]  # iteration 1 ended no episode
    (tmp_path / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    script = load_script("episode_stats")
    assert script.window_means([0, 1, 2, 3, 4], 2) == [0.5, 2.5, 4.0]
    assert script.from_metrics(tmp_path) == {"falls": [0.5, 0.0, 0.0, 0.0]}
    assert script.main([str(tmp_path), "--window", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == ["metrics/bars_reached 5 0.500 2.500 4.000", "Episode/falls 4 0.250 0.000"]
    (tmp_path / "metrics.jsonl").write_text(json.dumps({"bars_reached": 0.0}) + "\n")
    with pytest.raises(SystemExit, match="no episode statistics"):
        script.main([str(tmp_path)])
