"""What a run learned, read back from its ``metrics.jsonl``: the means of its first and its
last iterations of the numbers that move first in WGRL's stage 1 (each waypoint's pass
rate and curriculum threshold, the episode length, the bars reached).

A progress line shows only the latest values, and the pass rates of one curriculum
interval are noisy; the two means side by side say whether anything moved.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import yaml

from brachia_cli.policy import runs

#: iterations averaged at each end (fewer when the run is short: at most half of it)
WINDOW = 10


@dataclass(frozen=True)
class Change:
    """One quantity's mean over the first and the last iterations of a run."""

    first: tuple[float, ...]
    last: tuple[float, ...]


@dataclass(frozen=True)
class Learning:
    first_iterations: tuple[int, int]  # (from, to), 0-based, inclusive
    last_iterations: tuple[int, int]
    #: None where neither end logged it (an episode length: none ended yet)
    pass_rate: Change | None  # per waypoint w1..w5
    threshold: Change | None  # per waypoint w1..w5
    episode_s: Change | None  # one value, in seconds
    bars: Change | None  # bars reached per env, at the iteration's end


def _mean(rows: list[dict], key: str) -> tuple[float, ...] | None:
    """Element-wise mean of ``key`` over ``rows`` (a number or a list per row), skipping
    rows where it is missing or None; None if no row has it."""
    values = [r[key] if isinstance(r[key], list) else [r[key]]
              for r in rows if r.get(key) is not None]
    if not values:
        return None
    return tuple(sum(column) / len(values) for column in zip(*values, strict=True))


def _policy_dt(run: Path) -> float | None:
    try:
        config = yaml.safe_load((run / runs.CONFIG_FILE).read_text())
        return float(config["resolved"]["policy_dt"])
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError):
        return None


def learning(run: Path, window: int = WINDOW) -> Learning | None:
    """The first and last ``window`` iterations of ``run`` side by side; None if it has
    fewer than two iterations logged (nothing to compare)."""
    path = Path(run) / runs.METRICS_FILE
    if not path.exists():
        return None
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    if len(rows) < 2:
        return None
    n = max(1, min(window, len(rows) // 2))
    first, last = rows[:n], rows[-n:]

    def change(key: str, scale: float = 1.0) -> Change | None:
        a, b = _mean(first, key), _mean(last, key)
        if a is None or b is None:
            return None
        return Change(tuple(v * scale for v in a), tuple(v * scale for v in b))

    dt = _policy_dt(Path(run))
    return Learning(
        first_iterations=(first[0]["iteration"], first[-1]["iteration"]),
        last_iterations=(last[0]["iteration"], last[-1]["iteration"]),
        pass_rate=change("waypoint_pass_rate"), threshold=change("waypoint_threshold"),
        episode_s=change("mean_episode_length", dt) if dt else None,
        bars=change("bars_reached"),
    )


def describe(result: Learning) -> list[str]:
    """The comparison as short lines (each under 80 columns)."""

    def numbers(values: tuple[float, ...], unit: str = "") -> str:
        return " ".join(f"{v:.2f}{unit}" for v in values)

    (a0, a1), (b0, b1) = result.first_iterations, result.last_iterations
    lines = [f"learning: mean of iterations {a0 + 1}-{a1 + 1} -> {b0 + 1}-{b1 + 1}"]
    for label, change, unit in (("waypoint pass w1-w5", result.pass_rate, ""),
                                ("thresholds w1-w5", result.threshold, ""),
                                ("episode length", result.episode_s, " s"),
                                ("bars reached", result.bars, "")):
        if change is not None:
            lines.append(f"  {label:<20} {numbers(change.first, unit)} -> "
                         f"{numbers(change.last, unit)}")
    return lines
