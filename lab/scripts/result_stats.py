"""Summary statistics of a search's log or of a run's hardware-start evaluations, as
``lab/gap.md`` and ``lab/training.md`` quote them.

    python lab/scripts/result_stats.py search SEARCH.jsonl [OTHER.jsonl]
    python lab/scripts/result_stats.py start-eval RUN [--window 6]
    python lab/scripts/result_stats.py evals EVAL.json [EVAL.json ...] [--within 7.5]

``search``: the base's bars per trial, the candidates' mean ± sd and range, the standard
deviation of one trial's bars (over every trial of the log) and so of a candidate's mean,
and the correlation of the candidates' first-seed and second-seed means; with OTHER (the
same search under another release, say), the correlation of the candidates' means
between the two.

``start-eval``: a run's ``start_eval`` rows (``brachia train --eval-every``): how many,
their bars per trial as mean ± sd, the mean of the first and of the last WINDOW, and the
trials that reached no bar over all of them.

``evals``: ``brachia eval --json`` reports of one policy (one per seed, say): each one's
seed, bars per trial and falls (from its ``total``) and trials with no bar; then the mean
of their means, the trials, the trials with no bar and the falls over all of them, the
standard error of that mean from the trials' spread (every trial weighed alike), and the
trials in which a joint passed its motor's speed limit (``overspeed_s``, at the policy
steps), in all and within their first second; and the same at every physics step, as
deploy's velocity rule reads the motors (``overspeed_peak_s``), where every report has it
(reports written before it was measured do not), in all, within their first second, and
within their first ``--within`` seconds (7.5 unless told: the paper table's HIL run, which
deploy's velocity rule ends at a 200 Hz overspeed); and, where every report has the
torso's tilt (``tilt_s``), the trials whose torso passed deploy's tilt limit, and those in
which either deploy rule (the 200 Hz speed or the tilt) would have stopped the robot
within the first ``--within`` seconds.

    python lab/scripts/result_stats.py evals EVAL.json [EVAL.json ...] [--within 7.5]
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from run_record import metrics_rows  # noqa: E402  (a sibling script, not a package)


def _lines(path: str | Path) -> list[dict]:
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def search_stats(path: str | Path, other: str | Path | None = None) -> dict:
    rows = {r["candidate"]: r for r in _lines(path)}
    if -1 not in rows or len(rows) < 3:
        raise SystemExit(f"{path}: needs the base (candidate -1) and two candidates or more")
    copies = sorted(k for k in rows if k >= 0)
    means = [rows[k]["bars_reached_mean"] for k in copies]
    trials = [b for r in rows.values() for s in r["per_seed"] for b in s["bars_reached"]]
    per_candidate = len(trials) // len(rows)
    trial_sd = statistics.stdev(trials)
    out = {"base": rows[-1]["bars_reached_mean"], "candidates": len(copies),
           "candidates_mean": statistics.mean(means), "candidates_sd": statistics.stdev(means),
           "candidates_min": min(means), "candidates_max": max(means),
           "trial_sd": trial_sd, "mean_sd": trial_sd / per_candidate ** 0.5,
           "trials_per_candidate": per_candidate}
    if all(len(rows[k]["per_seed"]) >= 2 for k in rows):
        first = [rows[k]["per_seed"][0]["bars_reached_mean"] for k in sorted(rows)]
        second = [rows[k]["per_seed"][1]["bars_reached_mean"] for k in sorted(rows)]
        out["seed_correlation"] = statistics.correlation(first, second)
    if other is not None:
        theirs = {r["candidate"]: r for r in _lines(other)}
        shared = [k for k in copies if k in theirs]
        out["release_correlation"] = statistics.correlation(
            [rows[k]["bars_reached_mean"] for k in shared],
            [theirs[k]["bars_reached_mean"] for k in shared])
    return out


def start_eval_stats(run: str | Path, window: int = 6) -> dict:
    rows = metrics_rows(Path(run))
    evals = [r["start_eval"] for r in rows if isinstance(r.get("start_eval"), dict)]
    if len(evals) < 2:
        raise SystemExit(f"{run}: fewer than two start_eval rows")
    bars = [e["bars_reached_mean"] for e in evals]
    return {"evaluations": len(evals), "mean": statistics.mean(bars),
            "sd": statistics.stdev(bars), "first": statistics.mean(bars[:window]),
            "last": statistics.mean(bars[-window:]),
            "no_bar": sum(e["no_bar"] for e in evals), "window": window}


#: seconds of the paper table's HIL run (scripts/paper_table.py: --duration 7.5)
HIL_S = 7.5


def evals_stats(paths: list[str | Path], within: float = HIL_S) -> dict:
    if not paths:
        raise SystemExit("evals: name one brachia eval --json report or more")
    out: dict = {}
    means, trials, no_bar, falls, overspeeds, early = [], [], 0, 0, 0, 0
    peaks, early_peaks, with_peaks = 0, 0, 0  # at 200 Hz: reports since it was measured
    hil_peaks = 0
    tilts, hil_stops, with_tilts = 0, 0, 0  # reports since the tilt was measured
    for path in paths:
        try:
            report = json.loads(Path(path).read_text())
            total = report["total"]  # brachia eval's own summary of the trials
            mean, fell, fast = total["bars_reached_mean"], total["falls"], total["overspeeds"]
            bars = [e["bars_reached"] for e in report["per_episode"]]
            starts = [e.get("overspeed_s") for e in report["per_episode"]]
            peak = total.get("overspeeds_peak")
            peak_starts = [e.get("overspeed_peak_s") for e in report["per_episode"]]
            tilt_starts = [e.get("tilt_s") for e in report["per_episode"]]
            has_tilt = all("tilt_max_deg" in e for e in report["per_episode"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise SystemExit(f"{path}: not a brachia eval --json report ({exc})") from None
        if not bars:
            raise SystemExit(f"{path}: no trials")
        none = sum(b == 0 for b in bars)
        out[str(path)] = (f"seed {report.get('seed')}: {mean:.2f} bars per trial, {none} with "
                          f"no bar, {fell} falls, {len(bars)} trials")
        means.append(mean)
        trials += bars
        no_bar += none
        falls += fell
        overspeeds += fast
        early += sum(t is not None and t < 1.0 for t in starts)
        if peak is not None:
            with_peaks += 1
            peaks += peak
            early_peaks += sum(t is not None and t < 1.0 for t in peak_starts)
            hil_peaks += sum(t is not None and t < within for t in peak_starts)
        if peak is not None and has_tilt:
            with_tilts += 1
            tilts += sum(t is not None for t in tilt_starts)
            hil_stops += sum(any(t is not None and t < within for t in pair)
                             for pair in zip(peak_starts, tilt_starts, strict=True))
    out["mean"] = statistics.mean(means)
    out["trials"] = len(trials)
    out["no_bar"] = no_bar
    out["falls"] = falls
    out["overspeed_trials"] = overspeeds
    out["overspeed_in_first_s"] = early
    if with_peaks == len(paths):  # every report has the 200 Hz counts
        out["overspeed_peak_trials"] = peaks
        out["overspeed_peak_in_first_s"] = early_peaks
        out[f"overspeed_peak_within_{within:g}_s"] = hil_peaks
    if with_tilts == len(paths):  # every report has the tilt too
        out["tilt_trials"] = tilts
        out[f"deploy_stop_within_{within:g}_s"] = hil_stops
    if len(trials) > 1:
        out["standard_error"] = statistics.stdev(trials) / len(trials) ** 0.5
    return out


def main(argv: list[str]) -> None:
    if len(argv) >= 2 and argv[0] == "search" and len(argv) <= 3:
        result = search_stats(*argv[1:])
    elif len(argv) >= 2 and argv[0] == "start-eval":
        window = int(argv[argv.index("--window") + 1]) if "--window" in argv else 6
        result = start_eval_stats(argv[1], window)
    elif len(argv) >= 2 and argv[0] == "evals":
        files, within = list(argv[1:]), HIL_S
        if "--within" in files:
            at = files.index("--within")
            try:
                within = float(files[at + 1])
            except (IndexError, ValueError):
                raise SystemExit("evals: --within takes a number of seconds") from None
            del files[at:at + 2]
        result = evals_stats(files, within)
    else:
        raise SystemExit(__doc__)
    for key, value in result.items():
        print(f"{key}: {value:.3f}" if isinstance(value, float) else f"{key}: {value}")


if __name__ == "__main__":
    main(sys.argv[1:])
