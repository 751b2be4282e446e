"""Learning curves (mean ± std over seeds) and the WGRL waypoint curriculum of training runs.

The paper's Fig. comp2 shows, per reward variant, the mean learning curve of *bars reached per
episode* over three seeds and, on the right, the mean ± std at one iteration (8000 there).
:func:`plot_learning_curves` draws that figure for any set of runs: runs are grouped by their
label (the config's ``ablation`` if set, else its ``reward``), the seeds of a group are its
members, and each group's seeds are aligned on the iterations they all logged.

Choices the paper leaves open, written down here:

- the std is over seeds with ``ddof=0`` (one seed has std 0, so no band);
- smoothing (off by default) is a trailing moving average over logged iterations, applied per
  seed *before* the mean and std, so the band shows the spread between seeds and not the
  iteration-to-iteration noise;
- the right panel is taken at the last iteration that *every* run in the figure logged, so all
  groups are compared at the same point of training; ``bars_at`` picks another one.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg  # no global backend switch
from matplotlib.figure import Figure

from brachia_cli.errors import BrachiaError
from brachia_cli.policy.runs import CONFIG_FILE, METRICS_FILE, resolve_run  # noqa: F401 - re-exported
from brachia_cli.train.start_eval import score

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")

#: Axis labels for the metrics the trainer logs; any other numeric key is labelled by name.
METRIC_LABELS = {
    "bars_reached": "bars reached per episode (mean over envs)",
    "mean_reward": "mean episode reward",
    "samples_per_s": "samples / s",
}

STAGE_LINE_COLOR = "#777777"


@dataclass(frozen=True)
class Run:
    """One training run directory, identified for grouping."""

    path: Path
    name: str  # the config's run_name, else the directory name
    label: str  # the group it belongs to: config ablation if set, else reward
    seed: int | None


@dataclass(frozen=True)
class GroupCurve:
    """One group's seeds of ``metric``, aligned on the iterations they all logged."""

    label: str
    runs: tuple[Run, ...]
    iterations: np.ndarray  # (T,) ascending, common to every run of the group
    values: np.ndarray  # (num_seeds, T), smoothed if asked; NaN where a run logged null
    stage2_start: int | None  # first iteration logged with stage 2 (weight switch), if any

    @property
    def mean(self) -> np.ndarray:
        return _seed_mean_std(self.values)[0]

    @property
    def std(self) -> np.ndarray:
        return _seed_mean_std(self.values)[1]

    def at(self, iteration: int) -> np.ndarray:
        """The seeds' values at ``iteration``, (num_seeds,)."""
        index = np.searchsorted(self.iterations, iteration)
        if index >= len(self.iterations) or self.iterations[index] != iteration:
            raise BrachiaError(
                f"group {self.label!r}: iteration {iteration} is not logged by all of its runs "
                f"(common iterations {self.iterations[0]}–{self.iterations[-1]})"
            )
        return self.values[:, index]

    def stats_at(self, iteration: int) -> tuple[float, float]:
        """Mean and std over seeds at ``iteration`` (NaN values of a seed left out)."""
        mean, std = _seed_mean_std(self.at(iteration)[:, None])
        return float(mean[0]), float(std[0])


@dataclass(frozen=True)
class CurvesPlot:
    """What :func:`plot_learning_curves` drew and where."""

    path: Path
    metric: str
    groups: tuple[GroupCurve, ...]
    bars_iteration: int | None  # iteration of the right panel; None without it


# --------------------------------------------------------------------------- reading runs


def load_metrics(run_dir: str | Path) -> list[dict]:
    """The rows of ``run_dir/metrics.jsonl``, one dict per logged iteration, in file order.

    Blank lines are skipped. A last line without its newline that does not parse is taken to
    be the one a live training run is writing and is left out; any other bad line is an error
    naming the file and line number.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise BrachiaError(f"{run_dir}: no such run directory")
    path = run_dir / METRICS_FILE
    if not path.is_file():
        raise BrachiaError(f"{path}: missing (training writes one line per iteration there)")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise BrachiaError(f"{path}: cannot read: {exc}") from None

    lines = text.split("\n")
    rows = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError as exc:
            if number == len(lines):  # no newline after it: still being written
                break
            raise BrachiaError(
                f"{path} line {number}: not valid JSON ({exc.msg}, column {exc.colno})"
            ) from None
        if not isinstance(row, dict):
            raise BrachiaError(
                f"{path} line {number}: expected a JSON object, got {type(row).__name__}"
            )
        iteration = row.get("iteration")
        if isinstance(iteration, bool) or not isinstance(iteration, int):
            raise BrachiaError(
                f"{path} line {number}: 'iteration' must be an integer, got {iteration!r}"
            )
        rows.append(row)
    if not rows:
        raise BrachiaError(f"{path}: no iterations logged yet")
    return rows


def load_run_config(run_dir: str | Path) -> dict:
    """``run_dir/config.yaml`` as a dict."""
    path = Path(run_dir) / CONFIG_FILE
    if not path.is_file():
        raise BrachiaError(f"{path}: missing (every training run writes its full config there)")
    try:
        config = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise BrachiaError(f"{path}: cannot read: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or "syntax error"
        raise BrachiaError(f"{path}{where}: not valid YAML ({problem})") from None
    if not isinstance(config, dict):
        raise BrachiaError(f"{path}: expected a mapping, got {type(config).__name__}")
    return config


def run_label(config: dict, fallback: str) -> str:
    """The group a run belongs to: its ``ablation`` if set, else its ``reward``."""
    for key in ("ablation", "reward"):
        value = config.get(key)
        if value is not None and str(value).strip():
            return str(value)
    return fallback


def describe_run(run_dir: str | Path) -> Run:
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise BrachiaError(f"{run_dir}: no such run directory")
    config = load_run_config(run_dir)
    name = str(config.get("run_name") or run_dir.name)
    seed = config.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
        raise BrachiaError(f"{run_dir / CONFIG_FILE}: 'seed' must be an integer, got {seed!r}")
    return Run(path=run_dir, name=name, label=run_label(config, name), seed=seed)


def group_runs(run_dirs: Iterable[str | Path]) -> dict[str, list[Run]]:
    """Runs grouped by label, groups in order of first appearance, members sorted by seed."""
    groups: dict[str, list[Run]] = {}
    seen: dict[Path, Path] = {}
    for run_dir in run_dirs:
        run = describe_run(run_dir)
        key = run.path.resolve()
        if key in seen:
            raise BrachiaError(f"{run.path}: given twice (also as {seen[key]})")
        seen[key] = run.path
        groups.setdefault(run.label, []).append(run)
    if not groups:
        raise BrachiaError("no runs given")
    for members in groups.values():
        members.sort(key=lambda run: (run.seed is None, run.seed or 0, run.name))
    return groups


# --------------------------------------------------------------------------- curves


def _numeric_keys(row: dict) -> list[str]:
    return sorted(
        key
        for key, value in row.items()
        if key != "iteration" and isinstance(value, (int, float)) and not isinstance(value, bool)
    )


_MISSING = object()


def _scalar_series(rows: list[dict], metric: str, path: Path) -> dict[int, float]:
    """iteration -> value of ``metric`` (null -> NaN); a repeated iteration keeps the last."""
    key, element = _split_metric(metric)
    if key not in rows[0]:
        keys = ", ".join(_numeric_keys(rows[0])) or "(none)"
        raise BrachiaError(f"{path}: no metric {metric!r}; numeric metrics there: {keys} "
                           "(a list, e.g. waypoint_threshold, by element: NAME[0] is w1)")
    series = {}
    for row in rows:
        value = row.get(key, _MISSING)
        if element is not None and isinstance(value, list):
            if element >= len(value):
                raise BrachiaError(f"{path}: iteration {row['iteration']}: {key!r} has "
                                   f"{len(value)} elements, no [{element}]")
            value = value[element]
        if value is _MISSING:
            raise BrachiaError(f"{path}: iteration {row['iteration']} has no {metric!r}")
        if value is None:
            value = math.nan
        elif isinstance(value, bool) or not isinstance(value, (int, float)):
            raise BrachiaError(
                f"{path}: iteration {row['iteration']}: {metric!r} is not a number "
                f"({type(value).__name__})"
            )
        series[row["iteration"]] = float(value)
    return series


def _split_metric(metric: str) -> tuple[str, int | None]:
    """``"waypoint_threshold[0]"`` -> ("waypoint_threshold", 0); a plain name -> (name, None)."""
    match = re.fullmatch(r"(\w+)\[(\d+)\]", metric)
    return (match[1], int(match[2])) if match else (metric, None)


def _stage2_start(rows: list[dict]) -> int | None:
    starts = [row["iteration"] for row in rows if row.get("stage") == 2]
    return min(starts) if starts else None


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over the last ``window`` points of the last axis, ignoring NaN.

    The first points average what exists so far; a window of only NaN stays NaN.
    """
    values = np.asarray(values, dtype=float)
    if window <= 1:
        return values.copy()
    valid = ~np.isnan(values)
    sums = np.cumsum(np.where(valid, values, 0.0), axis=-1)
    counts = np.cumsum(valid, axis=-1)
    sums[..., window:] = sums[..., window:] - sums[..., :-window].copy()
    counts[..., window:] = counts[..., window:] - counts[..., :-window].copy()
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, sums / counts, np.nan)


def _seed_mean_std(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std (ddof=0) over seeds (axis 0), ignoring NaN, without warnings."""
    valid = ~np.isnan(values)
    count = valid.sum(axis=0)
    filled = np.where(valid, values, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count > 0, filled.sum(axis=0) / count, np.nan)
        spread = np.where(valid, (values - mean) ** 2, 0.0).sum(axis=0)
        std = np.where(count > 0, np.sqrt(spread / count), np.nan)
    return mean, std


def learning_curves(
    run_dirs: Iterable[str | Path], metric: str = "bars_reached", smooth: int = 1
) -> list[GroupCurve]:
    """Each group's seeds of ``metric`` on their common iterations (see the module doc)."""
    if smooth < 1:
        raise BrachiaError(f"smooth={smooth}: the moving-average window is at least 1")
    curves = []
    for label, runs in group_runs(run_dirs).items():
        series, stage2 = [], []
        for run in runs:
            rows = load_metrics(run.path)
            series.append(_scalar_series(rows, metric, run.path / METRICS_FILE))
            stage2.append(_stage2_start(rows))
        common = sorted(set.intersection(*(set(s) for s in series)))
        if not common:
            spans = "; ".join(
                f"{run.path}: {min(s)}–{max(s)}" for run, s in zip(runs, series, strict=True)
            )
            raise BrachiaError(f"group {label!r}: its runs share no logged iteration ({spans})")
        values = np.array([[s[i] for i in common] for s in series])  # (seeds, T)
        starts = [s for s in stage2 if s is not None]
        curves.append(
            GroupCurve(
                label=label,
                runs=tuple(runs),
                iterations=np.array(common),
                values=moving_average(values, smooth),
                stage2_start=min(starts) if starts else None,
            )
        )
    return curves


def last_common_iteration(curves: Sequence[GroupCurve]) -> int | None:
    """The last iteration logged by every run of every group, None if there is none."""
    common = set.intersection(*(set(curve.iterations.tolist()) for curve in curves))
    return max(common) if common else None


# --------------------------------------------------------------------------- drawing


def _metric_label(metric: str) -> str:
    key, element = _split_metric(metric)
    if element is not None and key.startswith("waypoint_"):
        return f"{key.replace('_', ' ')} of w{element + 1}"
    return METRIC_LABELS.get(metric, metric.replace("_", " "))


def _seeds_text(count: int) -> str:
    return f"{count} seed" if count == 1 else f"{count} seeds"


def _draw_stage_lines(ax, starts: Iterable[int | None]) -> None:
    """Dashed line where the reward weights switch to stage 2 (Table III's 2nd stage)."""
    for start in sorted({s for s in starts if s is not None}):
        ax.axvline(start, color=STAGE_LINE_COLOR, ls=":", lw=1.0, zorder=1)
        ax.annotate(
            "stage 2",
            xy=(start, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(3, -10),
            textcoords="offset points",
            fontsize=7,
            color=STAGE_LINE_COLOR,
        )


def _check_suffix(path: Path) -> None:
    if path.suffix.lower() not in FIGURE_SUFFIXES:
        raise BrachiaError(f"{path}: a figure file name ends in {', '.join(FIGURE_SUFFIXES)}")


def _save(fig: Figure, path: Path, what: str) -> Path:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, format=path.suffix.lower().lstrip("."))
    except OSError as exc:
        raise BrachiaError(f"{path}: cannot write the {what}: {exc.strerror or exc}") from None
    return path


def plot_learning_curves(
    run_dirs: Iterable[str | Path],
    out_png: str | Path,
    metric: str = "bars_reached",
    smooth: int = 1,
    bars: bool = True,
    bars_at: int | None = None,
) -> CurvesPlot:
    """Draw one mean ± std curve per group vs iteration; with ``bars``, a right panel with
    each group's mean ± std (and its seeds as dots) at ``bars_at`` (default: the last iteration
    every run logged), like the paper's Fig. comp2.
    """
    out_png = Path(out_png)
    _check_suffix(out_png)
    curves = learning_curves(run_dirs, metric, smooth)
    bars_iteration = None
    if bars:
        bars_iteration = bars_at if bars_at is not None else last_common_iteration(curves)
        if bars_iteration is None:
            raise BrachiaError(
                "the groups share no logged iteration for the right panel; "
                "pick one that they all have or leave the panel out"
            )
        for curve in curves:
            curve.at(bars_iteration)  # every group must have it: fail before drawing

    fig = Figure(figsize=(11.5, 4.8) if bars else (8.5, 4.8), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    if bars:
        ax, bar_ax = fig.subplots(1, 2, width_ratios=[3, 1])
    else:
        ax = fig.subplots()
    for index, curve in enumerate(curves):
        color = f"C{index % 10}"
        mean, std = curve.mean, curve.std
        ax.plot(
            curve.iterations,
            mean,
            color=color,
            lw=1.4,
            label=f"{curve.label} ({_seeds_text(len(curve.runs))})",
        )
        ax.fill_between(curve.iterations, mean - std, mean + std, color=color, alpha=0.2, lw=0)
    _draw_stage_lines(ax, (curve.stage2_start for curve in curves))
    ax.set_xlabel("iteration")
    ax.set_ylabel(_metric_label(metric))
    smoothed = f", moving average over {smooth} iterations" if smooth > 1 else ""
    ax.set_title(f"mean ± std over seeds{smoothed}", fontsize=10)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8, loc="best")

    if bars:
        positions = np.arange(len(curves))
        stats = [curve.stats_at(bars_iteration) for curve in curves]
        bar_ax.bar(
            positions,
            [mean for mean, _ in stats],
            yerr=[std for _, std in stats],
            color=[f"C{i % 10}" for i in positions],
            alpha=0.75,
            capsize=4,
            zorder=2,
        )
        for position, curve in zip(positions, curves, strict=True):
            seeds = curve.at(bars_iteration)  # (num_seeds,)
            bar_ax.scatter(np.full(len(seeds), position), seeds, s=10, color="black", zorder=3)
        bar_ax.set_xticks(positions, [curve.label for curve in curves], rotation=30, ha="right")
        bar_ax.set_ylabel(_metric_label(metric))
        bar_ax.set_title(f"at iteration {bars_iteration} (dots: seeds)", fontsize=10)
        bar_ax.grid(True, axis="y", lw=0.3)

    fig.suptitle(f"learning curves: {_metric_label(metric)}")
    _save(fig, out_png, "learning-curve figure")
    return CurvesPlot(
        path=out_png, metric=metric, groups=tuple(curves), bars_iteration=bars_iteration
    )


def _vector_series(rows: list[dict], key: str, path: Path) -> np.ndarray:
    """``key`` of every row as a (T, K) array (null entries -> NaN), one K for all rows."""
    table = []
    for row in rows:
        value = row.get(key)
        if not isinstance(value, list) or not all(
            v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in value
        ):
            raise BrachiaError(
                f"{path}: iteration {row['iteration']}: {key!r} must be a list of numbers "
                f"(one per waypoint), got {value!r}"
            )
        if table and len(value) != len(table[0]):
            raise BrachiaError(
                f"{path}: iteration {row['iteration']}: {key!r} has {len(value)} values, "
                f"earlier iterations have {len(table[0])}"
            )
        table.append([math.nan if v is None else float(v) for v in value])
    return np.array(table, dtype=float)


def plot_course_levels(run_dir: str | Path, out_png: str | Path) -> Path:
    """The training courses' curriculum (:mod:`brachia_cli.task.course_curriculum`): each
    level's share of the envs vs iteration, stacked (top), and the mean level (bottom).
    The iterations that logged no levels (a stage before the curriculum, or none) are
    left out; a run that never logged them is a one-line error."""
    run_dir, out_png = Path(run_dir), Path(out_png)
    _check_suffix(out_png)
    path = run_dir / METRICS_FILE
    by_iteration = {row["iteration"]: row for row in load_metrics(run_dir)
                    if row.get("course_levels") is not None}
    if not by_iteration:
        raise BrachiaError(f"{path}: no 'course_levels' in any iteration: the run did not "
                           "train with the course curriculum (task field course_curriculum)")
    rows = [by_iteration[i] for i in sorted(by_iteration)]
    iterations = np.array(sorted(by_iteration))
    shares = _vector_series(rows, "course_levels", path)  # (T, L)
    mean = np.array([float(row.get("course_level_mean", math.nan)) for row in rows])
    fig = Figure(figsize=(9, 6.5), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    share_ax, mean_ax = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    levels = shares.shape[1]
    colors = [_level_colour(k / max(levels - 1, 1)) for k in range(levels)]
    share_ax.stackplot(iterations, shares.T, colors=colors,
                       labels=[f"level {k}" for k in range(levels)])
    share_ax.set_ylim(0.0, 1.0)
    share_ax.set_ylabel("share of the envs")
    share_ax.set_title("each level's share (level 0: straight, SPEC noise; the top: the "
                       "config's bounds)", fontsize=10)
    share_ax.legend(fontsize=8, ncol=min(levels, 6), loc="upper left")
    mean_ax.plot(iterations, mean, color="C0", lw=1.2)
    mean_ax.set_ylim(-0.1, levels - 0.9)
    mean_ax.set_ylabel("mean level")
    mean_ax.set_xlabel("iteration")
    for ax in (share_ax, mean_ax):
        ax.grid(True, lw=0.3)
    fig.suptitle(f"course curriculum: {run_dir.name}")
    return _save(fig, out_png, "course-levels figure")


def _level_colour(x: float):
    """A colour from viridis for ``x`` in [0, 1] (low levels dark, the top bright)."""
    from matplotlib import colormaps

    return colormaps["viridis"](x)


def plot_curriculum(run_dir: str | Path, out_png: str | Path) -> Path:
    """Waypoint pass rates (top) and thresholds ℓ̃_th (bottom) vs iteration, one line per
    waypoint: the WGRL curriculum, where a threshold grows while more environments have passed
    its waypoint than have not.
    """
    run_dir, out_png = Path(run_dir), Path(out_png)
    _check_suffix(out_png)
    rows = load_metrics(run_dir)
    path = run_dir / METRICS_FILE
    # a repeated iteration (a resumed run) keeps its last row, as for the learning curves
    by_iteration = {row["iteration"]: row for row in rows}
    rows = [by_iteration[i] for i in sorted(by_iteration)]
    iterations = np.array(sorted(by_iteration))
    pass_rates = _vector_series(rows, "waypoint_pass_rate", path)  # (T, K)
    thresholds = _vector_series(rows, "waypoint_threshold", path)  # (T, K)
    if pass_rates.shape[1] != thresholds.shape[1]:
        raise BrachiaError(
            f"{path}: {pass_rates.shape[1]} waypoint pass rates but "
            f"{thresholds.shape[1]} thresholds per iteration"
        )
    title = run_dir.name
    if (run_dir / CONFIG_FILE).is_file():
        run = describe_run(run_dir)
        seed = f", seed {run.seed}" if run.seed is not None else ""
        title = f"{run.name} ({run.label}{seed})"

    fig = Figure(figsize=(9, 6.5), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    rate_ax, threshold_ax = fig.subplots(2, 1, sharex=True)
    for k in range(pass_rates.shape[1]):
        color = f"C{k % 10}"
        rate_ax.plot(iterations, pass_rates[:, k], color=color, lw=1.2, label=f"w{k + 1}")
        threshold_ax.plot(iterations, thresholds[:, k], color=color, lw=1.2, label=f"w{k + 1}")
    rate_ax.axhline(0.5, color=STAGE_LINE_COLOR, ls="--", lw=0.8)
    finite = pass_rates[np.isfinite(pass_rates)]
    if finite.size and finite.min() >= 0.0 and finite.max() <= 1.0:
        rate_ax.set_ylim(-0.02, 1.02)
    # runs from issue 9 on record the share of ended phases; older runs the share of envs
    rate_ax.set_ylabel("waypoint pass rate\n(share of phases or envs)")
    rate_ax.set_title("pass rate (dashed: 0.5, above it the threshold grows)", fontsize=10)
    rate_ax.legend(fontsize=8, ncol=pass_rates.shape[1], loc="best")
    threshold_ax.set_ylabel(r"waypoint threshold $\tilde{\ell}_{th}$")
    threshold_ax.set_xlabel("iteration")
    threshold_ax.set_title("threshold (normalized distance)", fontsize=10)
    threshold_ax.legend(fontsize=8, ncol=thresholds.shape[1], loc="best")
    stage2 = _stage2_start(rows)
    for ax in (rate_ax, threshold_ax):
        ax.grid(True, lw=0.3)
        _draw_stage_lines(ax, [stage2])
    fig.suptitle(f"WGRL waypoint curriculum: {title}")
    return _save(fig, out_png, "curriculum figure")


def summarize_run(run_dir: str | Path, window: int = 10) -> dict:
    """The figures lab/training.md quotes, computed from one run's metrics."""
    path = Path(run_dir)
    rows = load_metrics(path)
    rates = _vector_series(rows, "waypoint_pass_rate", path / METRICS_FILE)
    thresholds = _vector_series(rows, "waypoint_threshold", path / METRICS_FILE)

    def series(key):  # logged values only (none until the first episode ends)
        return [r[key] for r in rows if r.get(key) is not None]

    def mean(values):
        return float(np.mean(values)) if values else None

    lengths, rewards = series("mean_episode_length"), series("mean_reward")
    # a resumed run starts its clock again: the run's time is the sum over its segments
    walls = series("wall_s")
    segment_ends = [a for a, b in zip(walls[:-1], walls[1:], strict=True) if b < a] + walls[-1:]
    return {
        "iterations": len(rows),
        "wall_s": float(sum(segment_ends)) if walls else None,
        "segments": len(segment_ends),
        "samples_per_s": mean(series("samples_per_s")),
        f"episode_length_first_{window}": mean(lengths[:window]),
        f"episode_length_last_{window}": mean(lengths[-window:]),
        f"mean_reward_first_{window}": mean(rewards[:window]),
        f"mean_reward_last_{window}": mean(rewards[-window:]),
        "pass_rate_max": rates.max(axis=0).tolist(),
        "iterations_with_w1_passed": int((rates[:, 0] > 0).sum()),
        "threshold_first": thresholds[0].tolist(),
        "threshold_last": thresholds[-1].tolist(),
        "bars_reached_max_mean_over_envs": max(float(r.get("bars_reached", 0.0)) for r in rows),
        "iterations_with_a_bar_reached": sum(float(r.get("bars_reached", 0.0)) > 0 for r in rows),
    }


@dataclass(frozen=True)
class StartEvalSeries:
    """One run's hardware-start evaluations (``start_eval`` rows of ``metrics.jsonl``,
    written with ``brachia train --eval-every``) and its training's bars per ended
    episode at every iteration."""

    run: Path
    iterations: np.ndarray  # (E,) evaluated iterations
    bars: np.ndarray  # (E,) bars per trial from the hardware start
    no_bar: np.ndarray  # (E,) trials that reached no bar
    falls: np.ndarray  # (E,)
    setting: str  # e.g. "flat400, 10 x 30 s"
    train_iterations: np.ndarray  # (T,)
    train_bars: np.ndarray  # (T,) bars per ended episode; NaN where none ended

    def best(self) -> int:
        """Index of the best evaluation, in the order best.pt is kept by
        (brachia_cli/train/start_eval.py's ``score``); the first of equals."""
        return max(range(len(self.bars)), key=lambda i: score(
            {"bars_reached_mean": self.bars[i], "no_bar": self.no_bar[i],
             "falls": self.falls[i]}))


def start_eval_series(run_dir: str | Path) -> StartEvalSeries:
    """The hardware-start evaluations of ``run_dir``; an error naming the run if it has
    none (trained without ``--eval-every``)."""
    run_dir = Path(run_dir)
    rows = load_metrics(run_dir)
    by_iteration = {row["iteration"]: row for row in rows}  # a resumed run: the last row
    rows = [by_iteration[i] for i in sorted(by_iteration)]
    evals = [row["start_eval"] for row in rows if isinstance(row.get("start_eval"), dict)]
    if not evals:
        raise BrachiaError(f"{run_dir / METRICS_FILE}: no start_eval rows (train with "
                           "brachia train --eval-every N)")
    settings = {(e["course"], e["episodes"], e["seconds"]) for e in evals}
    if len(settings) > 1:
        raise BrachiaError(f"{run_dir / METRICS_FILE}: its start_eval rows mix settings "
                           f"{sorted(settings)}; they would not compare")
    course, episodes, seconds = settings.pop()
    train_bars = [(row.get("episode") or {}).get("bars_reached", math.nan) for row in rows]
    return StartEvalSeries(
        run=run_dir,
        iterations=np.array([e["iteration"] for e in evals]),
        bars=np.array([e["bars_reached_mean"] for e in evals], dtype=float),
        no_bar=np.array([e["no_bar"] for e in evals]),
        falls=np.array([e["falls"] for e in evals]),
        setting=f"{course}, {episodes} x {seconds:g} s",
        train_iterations=np.array([row["iteration"] for row in rows]),
        train_bars=np.array([math.nan if v is None else float(v) for v in train_bars]),
    )


def plot_start_eval(run_dirs: Iterable[str | Path], out_png: str | Path,
                    smooth: int = 50) -> tuple[Path, list[StartEvalSeries]]:
    """The hardware start against training's own curve, one colour per run: bars per
    trial from the hardware start (top), trials with no bar (middle), and bars per
    ended training episode, a ``smooth``-iteration trailing mean (bottom)."""
    out_png = Path(out_png)
    _check_suffix(out_png)
    series = [start_eval_series(run) for run in run_dirs]
    settings = {s.setting for s in series}
    if len(settings) > 1:
        raise BrachiaError(f"the runs' evaluations differ ({', '.join(sorted(settings))}); "
                           "plot runs evaluated alike together")
    fig = Figure(figsize=(9, 8), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    start_ax, none_ax, train_ax = fig.subplots(3, 1, sharex=True)
    for k, s in enumerate(series):
        color = f"C{k % 10}"
        label = s.run.name
        start_ax.plot(s.iterations, s.bars, color=color, marker="o", ms=3, lw=1.2,
                      label=label)
        b = s.best()
        start_ax.plot(s.iterations[b], s.bars[b], color=color, marker="*", ms=12)
        none_ax.plot(s.iterations, s.no_bar, color=color, marker="o", ms=3, lw=1.0)
        train_ax.plot(s.train_iterations, moving_average(s.train_bars, smooth), color=color,
                      lw=1.2, label=label)
    start_ax.set_ylabel("bars per trial")
    start_ax.set_title(f"from the hardware start ({settings.pop()}; star: the best)",
                       fontsize=10)
    start_ax.legend(fontsize=8, loc="best")
    none_ax.set_ylabel("trials with no bar")
    train_ax.set_ylabel("bars per ended episode")
    train_ax.set_title(f"training's own curve (random starts; {smooth}-iteration mean)",
                       fontsize=10)
    train_ax.set_xlabel("iteration")
    for ax in (start_ax, none_ax, train_ax):
        ax.grid(True, lw=0.3)
    fig.suptitle("The hardware start during training")
    return _save(fig, out_png, "start-eval figure"), series
