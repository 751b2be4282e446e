"""``brachia experiment NAME``: one of the paper's experiments; ``brachia experiment all``:
every one, then the paper table (brachia_cli/analysis/paper_table.py does the work)."""

from __future__ import annotations

import click

from brachia_cli.commands.evaluate import (
    _episode_progress,
    _episode_table,
    _load,
    _report_path,
    _steps,
    _total_table,
    _write_json,
    console,
)
from brachia_cli.commands.options import (
    engine_option,
    policy_option,
    runs_dir_option,
    threads_option,
)
from brachia_cli.evaluation.experiments import EXPERIMENTS, PAPER_ENGINES, Experiment, trials


class _InOrder(click.Group):
    """Lists its commands in the order they were added: the paper's, then ``all``."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return list(self.commands)


@click.group("experiment", cls=_InOrder)
def experiment() -> None:
    """The paper's experiments, each one command with the paper's trial counts; `all` runs
    every one in both engines, the HIL and the figures, and writes the paper table.

    \b
      brachia experiment flat400 --engine pybullet
      brachia experiment all --out paper.md
    """


def _one(spec: Experiment) -> click.Command:
    """``brachia experiment NAME`` for one experiment."""

    @click.command(spec.name, short_help=f"{spec.course}, {spec.episodes} × {spec.seconds:g} s; "
                   f"paper: {spec.paper}")
    @policy_option()
    @engine_option("mujoco")
    @click.option("--seed", type=int, default=0, show_default=True)
    @click.option("--episodes", type=click.IntRange(1), default=None,
                  help="quick checks only: this many trials instead of the paper's")
    @click.option("--seconds", type=click.FloatRange(0.1), default=None,
                  help="quick checks only: this time limit per trial instead of the paper's")
    @click.option("--out", "out_dir", help="folder for the report (default: <run>/results/)")
    @click.option("--json", "json_path", help="write the report to exactly this file")
    @threads_option()
    @runs_dir_option()
    def command(policy, engine, seed, episodes, seconds, out_dir, json_path, threads,
                runs_dir) -> None:
        from brachia_cli.evaluation.experiments import run_experiment
        from brachia_cli.progress import report_progress

        robot, pol, crs = _load(policy, spec.course, runs_dir)
        path = _report_path(pol, json_path, out_dir, runs_dir, f"experiment_{spec.name}")
        n, length = trials(spec.name, episodes, seconds)
        steps = _steps(length)
        with report_progress(console, f"experiment {spec.name} in {engine}", steps,
                             unit="step", every=max(1, steps // 10)) as reporter:
            report = run_experiment(spec.name, pol, robot, engine, seed, episodes, seconds,
                                    threads, on_step=_episode_progress(reporter, episodes=n))
        console.print(_episode_table(report, f"experiment {spec.name} ({crs.name}, {engine})"))
        console.print(_total_table({engine: report["total"]}, f"total; paper: {spec.paper}"))
        _write_json(path, report)

    command.help = (f"The paper's {spec.name} experiment: {spec.episodes} trial"
                    f"{'s' if spec.episodes > 1 else ''} of {spec.seconds:g} s on "
                    f"{spec.course}; the paper: {spec.paper}.\n\nThe report goes to "
                    f"<run>/results/experiment_{spec.name}.json (never into the repository "
                    "unless --json says so); `as_paper` in it is false where --episodes or "
                    "--seconds changed the paper's trials.")
    return command


for _spec in EXPERIMENTS.values():
    experiment.add_command(_one(_spec))


@experiment.command("all", short_help="every experiment in both engines, the HIL and the "
                    "figures; then the paper table")
@policy_option()
@click.option("--engine", "engines", type=click.Choice(PAPER_ENGINES), multiple=True,
              default=PAPER_ENGINES, show_default=True,
              help="the table's engine columns; repeatable")
@click.option("--out", type=click.Path(dir_okay=False),
              help="the Markdown page (default: <run>/results/paper.md)")
@click.option("--json", "json_path", type=click.Path(dir_okay=False),
              help="the page's data as JSON (default: beside --out, paper.json)")
@click.option("--json-dir", type=click.Path(file_okay=False),
              help="every experiment's report, the HIL's log and the figures (default: "
                   "beside --out, paper/)")
@threads_option()
@runs_dir_option()
@click.option("--no-hil", is_flag=True, help="leave out the row of hw4 over the HIL CAN path")
@click.option("--no-figures", is_flag=True,
              help="leave out the flat400 figures (trace, snapshots, video)")
@click.option("--reuse", is_flag=True,
              help="keep the reports already in --json-dir (resume after a failure)")
@click.option("--quick", is_flag=True,
              help="tiny trials, to try the command out only (the page says so at its top)")
def all_(policy, engines, out, json_path, json_dir, threads, runs_dir, no_hil, no_figures,
         reuse, quick) -> None:
    """Every experiment of the paper in each engine, hw4 over the HIL CAN path and the
    figures of one flat400 episode; then the paper's results table beside ours, every row
    with the command that measured it: one Markdown page (--out) and its data as one JSON
    (--json), the reports behind it in --json-dir.

    --reuse resumes after a failure or Ctrl-C: a report already there is kept when it
    was made for the same policy and trial counts."""
    from brachia_cli.analysis.paper_table import (
        PaperTableSettings,
        make_paper_table,
        page_paths,
    )
    from brachia_cli.policy.runs import resolve_checkpoint

    checkpoint = None if out else resolve_checkpoint(policy, runs_dir)
    page, data, folder = page_paths(checkpoint, out, json_path, json_dir, runs_dir)
    settings = PaperTableSettings(out=page, json_path=data, json_dir=folder, policy=policy,
                                  engines=tuple(dict.fromkeys(engines)), threads=threads,
                                  runs_dir=runs_dir, hil=not no_hil, figures=not no_figures,
                                  reuse=reuse, quick=quick)
    try:
        table = make_paper_table(settings, console)
    except KeyboardInterrupt:
        console.print("interrupted: rerun with --reuse to keep the reports so far",
                      highlight=False, soft_wrap=True)
        raise
    console.print(f"wrote {table.out} and {table.json_path}", highlight=False, soft_wrap=True)
