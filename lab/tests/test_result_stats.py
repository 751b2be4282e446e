"""lab/scripts/result_stats.py: the statistics gap.md quotes, on made-up logs."""

import json

import pytest
from lab_scripts import load_script


def write_search(path, means):
    """A search log: candidate k (base -1) with two seeds of two trials each."""
    rows = []
    for k, (a, b) in enumerate(means, start=-1):
        rows.append({"candidate": k, "bars_reached_mean": (a + b) / 2,
                     "per_seed": [{"bars_reached": [a, a], "bars_reached_mean": a},
                                  {"bars_reached": [b, b], "bars_reached_mean": b}]})
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return path


def test_search_statistics(tmp_path):
    stats = load_script("result_stats")
    log = write_search(tmp_path / "a.jsonl", [(4, 4), (2, 3), (4, 5), (6, 7)])
    other = write_search(tmp_path / "b.jsonl", [(1, 1), (1, 1), (2, 2), (3, 3)])
    out = stats.search_stats(log, other)
    assert out["base"] == 4 and out["candidates"] == 3
    assert out["candidates_mean"] == pytest.approx(4.5)
    assert (out["candidates_min"], out["candidates_max"]) == (2.5, 6.5)
    assert out["trials_per_candidate"] == 4
    assert out["mean_sd"] == pytest.approx(out["trial_sd"] / 2)
    # seeds [4, 2, 4, 6] and [4, 3, 5, 7], the base included: 8 / sqrt(8 * 8.75)
    assert out["seed_correlation"] == pytest.approx(8 / (8 * 8.75) ** 0.5)
    assert out["release_correlation"] == pytest.approx(1.0)


def test_start_eval_statistics(tmp_path):
    stats = load_script("result_stats")
    run = tmp_path / "run"
    run.mkdir()
    rows = [{"iteration": i} for i in range(10)]
    for i, bars in zip((1, 3, 5, 7, 9), (4.0, 3.0, 2.0, 1.0, 0.0), strict=True):
        rows[i]["start_eval"] = {"bars_reached_mean": bars, "no_bar": int(bars == 0)}
    (run / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    out = stats.start_eval_stats(run, window=2)
    assert out["evaluations"] == 5 and out["mean"] == pytest.approx(2.0)
    assert (out["first"], out["last"], out["no_bar"]) == (3.5, 0.5, 1)


def write_eval(path, seed, bars, fell, peaks=False):
    episodes = [{"bars_reached": b, "fell": f, "overspeed_s": 0.5 if f else None}
                for b, f in zip(bars, fell, strict=True)]
    episodes[0]["overspeed_s"] = 3.0
    total = {"bars_reached_mean": sum(bars) / len(bars), "falls": sum(fell),
             "overspeeds": sum(e["overspeed_s"] is not None for e in episodes)}
    if peaks:  # every trial passes at 200 Hz; the first at 2 s, the rest at 0.1 s
        for k, e in enumerate(episodes):
            e["overspeed_peak_s"] = 2.0 if k == 0 else 0.1
        total["overspeeds_peak"] = len(episodes)
    path.write_text(json.dumps({"seed": seed, "per_episode": episodes, "total": total}))
    return path


def test_evals_statistics(tmp_path, capsys):
    stats = load_script("result_stats")
    a = write_eval(tmp_path / "a.json", 0, [0, 2, 4, 6], [False, True, False, False])
    b = write_eval(tmp_path / "b.json", 1, [1, 1, 0, 2], [True, True, False, False])
    out = stats.evals_stats([a, b])
    assert out["mean"] == pytest.approx((3 + 1) / 2)
    assert (out["trials"], out["no_bar"], out["falls"]) == (8, 2, 3)
    assert (out["overspeed_trials"], out["overspeed_in_first_s"]) == (4, 2)  # 3.0 s: not early
    sd = (sum((x - 2) ** 2 for x in [0, 2, 4, 6, 1, 1, 0, 2]) / 7) ** 0.5
    assert out["standard_error"] == pytest.approx(sd / 8 ** 0.5)
    assert out[str(a)].startswith("seed 0: 3.00 bars per trial, 1 with no bar, 1 falls")
    # two reports of one seed (another policy, say) are both listed
    c = write_eval(tmp_path / "c.json", 0, [5], [False])
    assert len(stats.evals_stats([a, b, c])) == len(out) + 1
    stats.main(["evals", str(a)])
    assert "falls: 1" in capsys.readouterr().out
    assert "overspeed_peak_trials" not in out  # reports from before the 200 Hz counts
    d = write_eval(tmp_path / "d.json", 2, [1, 2, 3], [False] * 3, peaks=True)
    e = write_eval(tmp_path / "e.json", 3, [4, 5], [False] * 2, peaks=True)
    both = stats.evals_stats([d, e])
    assert (both["overspeed_peak_trials"], both["overspeed_peak_in_first_s"]) == (5, 3)
    assert both["overspeed_peak_within_7.5_s"] == 5  # 2.0 s and 0.1 s: both within
    assert stats.evals_stats([d, e], within=1.5)["overspeed_peak_within_1.5_s"] == 3
    stats.main(["evals", str(d), "--within", "0.05", str(e)])
    assert "overspeed_peak_within_0.05_s: 0" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="--within takes a number"):
        stats.main(["evals", str(d), "--within"])
    assert "tilt_trials" not in both  # reports from before the tilt was measured
    for path, tilts in ((d, [None, 3.0, 9.0]), (e, [0.5, None])):
        report = json.loads(path.read_text())
        for episode, t in zip(report["per_episode"], tilts, strict=True):
            episode.update(tilt_s=t, tilt_max_deg=80.0 if t else 20.0)
            episode["overspeed_peak_s"] = 8.0  # each trial's 200 Hz overspeed: after 7.5 s
        path.write_text(json.dumps(report))
    tilted = stats.evals_stats([d, e])
    assert tilted["tilt_trials"] == 3
    assert tilted["deploy_stop_within_7.5_s"] == 2  # tilted at 3.0 and 0.5 s
    assert stats.evals_stats([d, e], within=10)["deploy_stop_within_10_s"] == 5
    assert "overspeed_peak_trials" not in stats.evals_stats([a, d])  # not in every one


def test_evals_names_a_bad_report(tmp_path):
    stats = load_script("result_stats")
    bad = tmp_path / "bad.json"
    bad.write_text('{"seed": 0}')
    with pytest.raises(SystemExit, match="bad.json: not a brachia eval --json report"):
        stats.evals_stats([bad])
