"""``brachia plot``: learning curves over seeds and the waypoint curriculum of training runs."""

from __future__ import annotations

from pathlib import Path

import click
from rich.console import Console
from rich.table import Table

console = Console()

_OUTPUT = click.Path(dir_okay=False, path_type=Path)
_OUTPUT_HELP = "Figure to write (.png; .pdf and .svg work too)."


@click.group("plot")
def plot() -> None:
    """Draw figures from training runs (runs/<run-name>/ with config.yaml and metrics.jsonl).

    RUN is a run directory, or a run name looked up under ./runs/.
    """


@plot.command("curves")
@click.argument("runs", nargs=-1, required=True, metavar="RUN...")
@click.option("-o", "--output", type=_OUTPUT, required=True, help=_OUTPUT_HELP)
@click.option(
    "--metric",
    default="bars_reached",
    show_default=True,
    help="Numeric key of metrics.jsonl to plot; a list by element: waypoint_threshold[0] is w1.",
)
@click.option(
    "--smooth",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    help="Trailing moving average over this many logged iterations, per seed (1: raw).",
)
@click.option(
    "--at",
    "bars_at",
    type=int,
    help="Iteration of the right panel (the paper uses 8000); default: the last one all runs have.",
)
@click.option("--no-bars", is_flag=True, help="Leave out the right panel (mean ± std bars).")
def curves(
    runs: tuple[str, ...],
    output: Path,
    metric: str,
    smooth: int,
    bars_at: int | None,
    no_bars: bool,
) -> None:
    """Learning curves: mean ± std over seeds vs iteration, one curve per group.

    Runs are grouped by the config's `ablation` if set, else by its `reward`; the seeds are
    the members of a group.

    \b
      brachia plot curves runs/wgrl-a-s* runs/wgrl-d-s* -o comp2.png --at 8000
      brachia plot curves wgrl-d-s0 wgrl-d-s1 --metric mean_reward -o reward.png
    """
    if no_bars and bars_at is not None:
        raise click.UsageError("--at picks the right panel's iteration; drop it or --no-bars")
    from brachia_cli.analysis.curves import plot_learning_curves
    from brachia_cli.policy.runs import resolve_run

    result = plot_learning_curves(
        [resolve_run(run) for run in runs],
        output,
        metric=metric,
        smooth=smooth,
        bars=not no_bars,
        bars_at=bars_at,
    )
    table = Table(title=f"{metric} (mean ± std over seeds)", title_justify="left")
    table.add_column("group", style="bold")
    table.add_column("seeds")
    table.add_column("iteration", justify="right")
    table.add_column("mean ± std", justify="right")
    for group in result.groups:
        at = result.bars_iteration
        if at is None:
            at = int(group.iterations[-1])
        mean, std = group.stats_at(at)
        seeds = ", ".join("?" if run.seed is None else str(run.seed) for run in group.runs)
        table.add_row(group.label, seeds, str(at), f"{mean:.3f} ± {std:.3f}")
    console.print(table)
    console.print(f"[green]wrote[/] {result.path}", soft_wrap=True, highlight=False)


@plot.command("curriculum")
@click.argument("run", metavar="RUN")
@click.option("-o", "--output", type=_OUTPUT, required=True, help=_OUTPUT_HELP)
def curriculum(run: str, output: Path) -> None:
    """Waypoint pass rates and thresholds vs iteration for one run (the WGRL curriculum),
    and a summary of the run's figures."""
    from brachia_cli.analysis.curves import plot_curriculum, summarize_run
    from brachia_cli.policy.runs import resolve_run

    run_dir = resolve_run(run)
    path = plot_curriculum(run_dir, output)
    table = Table(title=f"run {run_dir.name}", show_header=False)
    for key, value in summarize_run(run_dir).items():
        if isinstance(value, list):
            value = " ".join(f"{v:.3f}" for v in value)
        elif isinstance(value, float):
            value = f"{value:.4g}"
        table.add_row(key.replace("_", " "), str(value))
    console.print(table)
    console.print(f"[green]wrote[/] {path}", soft_wrap=True, highlight=False)


@plot.command("course-levels")
@click.argument("run", metavar="RUN")
@click.option("-o", "--output", type=_OUTPUT, required=True, help=_OUTPUT_HELP)
def course_levels(run: str, output: Path) -> None:
    """The training courses' curriculum levels vs iteration for one run (a run trained with
    the task field course_curriculum)."""
    from brachia_cli.analysis.curves import plot_course_levels
    from brachia_cli.policy.runs import resolve_run

    path = plot_course_levels(resolve_run(run), output)
    console.print(f"[green]wrote[/] {path}", soft_wrap=True, highlight=False)


@plot.command("start-eval")
@click.argument("runs", nargs=-1, required=True, metavar="RUN...")
@click.option("-o", "--output", type=_OUTPUT, required=True, help=_OUTPUT_HELP)
@click.option("--smooth", type=click.IntRange(min=1), default=50, show_default=True,
              help="Trailing mean of training's bars per ended episode, in iterations.")
def start_eval(runs: tuple[str, ...], output: Path, smooth: int) -> None:
    """The hardware start during training (runs trained with `--eval-every`) against
    training's own curve: bars per trial, trials with no bar, bars per ended episode.

    \b
      brachia plot start-eval runs/wgrl13-cont-s0 runs/wgrl13-rollsoft-s0 -o start.png
    """
    from brachia_cli.analysis.curves import plot_start_eval
    from brachia_cli.policy.runs import resolve_run

    path, series = plot_start_eval([resolve_run(run) for run in runs], output, smooth)
    table = Table(title=f"from the hardware start ({series[0].setting})",
                  title_justify="left",
                  caption="bars per trial (trials with no bar) @ iteration",
                  caption_justify="left")
    table.add_column("run", overflow="fold")
    for column in ("evals", "first", "best", "last"):
        table.add_column(column, justify="right", no_wrap=True)

    def at(s, i):
        return f"{s.bars[i]:.2f} ({s.no_bar[i]}) @{s.iterations[i]}"

    for s in series:
        table.add_row(s.run.name, str(len(s.iterations)), at(s, 0), at(s, s.best()),
                      at(s, -1))
    console.print(table)
    console.print(f"[green]wrote[/] {path}", soft_wrap=True, highlight=False)


@plot.command("waypoints")
@click.option("-o", "--output", type=_OUTPUT, required=True, help=_OUTPUT_HELP)
def waypoints(output: Path) -> None:
    """The five WGRL waypoints of a reaching phase, with their initial thresholds."""
    from brachia_cli.analysis.figures import plot_waypoints

    console.print(f"wrote {plot_waypoints(output)}")


@plot.command("fields")
@click.option("-o", "--output", type=_OUTPUT, required=True, help=_OUTPUT_HELP)
def fields(output: Path) -> None:
    """The reward fields of the four r_pos variants (wgrl-a ... wgrl-d)."""
    from brachia_cli.analysis.figures import plot_reward_fields

    console.print(f"wrote {plot_reward_fields(output)}")


@plot.command("trace")
@click.argument(
    "traces",
    nargs=-1,
    required=True,
    metavar="TRACE.npz...",
    type=click.Path(dir_okay=False, path_type=Path),
)
@click.option("-o", "--output", type=_OUTPUT, required=True, help=_OUTPUT_HELP)
@click.option(
    "--kind",
    type=click.Choice(["positions", "energy"]),
    default="positions",
    show_default=True,
    help="positions: torso x, y, z vs time, one line per episode (the paper's MuJoCo "
    "figure); energy: forward position, pitch and energy of one episode (its hardware log).",
)
def trace(traces: tuple[Path, ...], output: Path, kind: str) -> None:
    """Episode traces (from `brachia eval --traces DIR`): torso position, pitch, energy.

    \b
      brachia plot trace traces/episode_*.npz -o positions.png
      brachia plot trace traces/episode_000.npz --kind energy -o energy.png
    """
    from brachia_cli.analysis.trace_io import load_trace
    from brachia_cli.analysis.traces import plot_energy_pitch, plot_torso_positions

    if kind == "energy" and len(traces) != 1:
        raise click.UsageError(f"--kind energy draws one trace; got {len(traces)}")
    loaded = [load_trace(path) for path in traces]
    if kind == "energy":
        path = plot_energy_pitch(loaded[0], output)
    else:
        path = plot_torso_positions(loaded, output)
    table = Table(title="traces", title_justify="left")
    for column in ("label", "engine", "duration (s)", "bars reached", "x travelled (m)"):
        table.add_column(column, justify="left" if column in ("label", "engine") else "right")
    for data in loaded:
        x = data["base_pos"][:, 0]
        table.add_row(
            data["label"],
            data["engine"],
            f"{data['t'][-1]:.2f}",
            str(int(data["bars_reached"][-1])),
            f"{x[-1] - x[0]:.3f}",
        )
    console.print(table)
    console.print(f"[green]wrote[/] {path}", soft_wrap=True, highlight=False)


@plot.command("deploy")
@click.argument("log", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=_OUTPUT, required=True, help=_OUTPUT_HELP)
def deploy_log(log: str, output: Path) -> None:
    """The hardware-log figure (torso x, pitch and energy) from a `brachia deploy` log."""
    from brachia_cli.analysis.deploy_log import plot_deploy_log

    console.print(f"wrote {plot_deploy_log(log, output)}")
