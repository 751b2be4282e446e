"""``brachia eval``, ``brachia sim2sim`` and ``brachia experiment``."""

from __future__ import annotations

import json
import platform
import sys
from datetime import datetime, timezone
from pathlib import Path

import click
from rich.console import Console
from rich.table import Table

from brachia_cli import plugins
from brachia_cli.errors import BrachiaError

console = Console()


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def _check_engine(engine: str) -> None:
    engines = plugins.available("engines")
    if engine not in engines:
        raise BrachiaError(f"unknown --engine {engine!r}; choices: {', '.join(engines)}")


def _write_json(path: str | None, report: dict) -> None:
    if not path:
        return
    from brachia_cli.commands.physics import _commit

    report = {"command": "brachia " + " ".join(sys.argv[1:]), "commit": _commit(),
              "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
              "machine": f"{platform.node()} {platform.machine()}", **report}
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(report, indent=2, default=str) + "\n")
    console.print(f"wrote {path}")


def _episode_table(report: dict, title: str) -> Table:
    table = Table(title=title)
    cols = ["episode", "bars_reached", "reach_attempts", "reach_successes", "reach_success_rate",
            "regrasps", "fell", "distance_m", "time_per_bar_s"]
    for c in cols:
        table.add_column(c.replace("_", " "), justify="right")
    for e in report["per_episode"]:
        table.add_row(*[_fmt(e[c]) for c in cols])
    return table


def _total_table(totals: dict[str, dict], title: str) -> Table:
    table = Table(title=title)
    table.add_column("metric")
    for name in totals:
        table.add_column(name, justify="right")
    for key in next(iter(totals.values())):
        table.add_row(key.replace("_", " "), *[_fmt(t[key]) for t in totals.values()])
    return table


def _load(policy: str, course: str, runs_dir: str):
    from brachia_cli.course.resolve import resolve_course
    from brachia_cli.policy import load_policy
    from brachia_cli.robot.model import load_robot

    robot = load_robot()
    return robot, load_policy(policy, robot, runs_dir), resolve_course(course)


@click.command("eval")
@click.option("--policy", required=True, help="checkpoint file, run directory or run name")
@click.option("--course", default="flat400", show_default=True, help="course name or file")
@click.option("--episodes", type=click.IntRange(1), default=10, show_default=True)
@click.option("--seconds", type=click.FloatRange(0.1), default=60.0, show_default=True,
              help="time limit per episode")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--engine", default="mujoco", show_default=True)
@click.option("--no-randomize", is_flag=True, help="identical trials (no physical randomisation)")
@click.option("--json", "json_path", help="write the report here")
@click.option("--traces", "trace_dir", help="write one trace .npz per episode into this folder")
@click.option("--runs-dir", default="runs", show_default=True)
def eval_(policy, course, episodes, seconds, seed, engine, no_randomize, json_path, trace_dir,
          runs_dir) -> None:
    """Evaluate a policy on a course: bars reached, reach attempts and success rate,
    re-grasps after a miss, falls, distance travelled, time per bar."""
    from brachia_cli.evaluate import evaluate

    _check_engine(engine)
    robot, pol, crs = _load(policy, course, runs_dir)
    with console.status(f"{episodes} episodes on {crs.name} in {engine}"):
        report = evaluate(pol, robot, crs, engine, episodes, seconds, seed,
                          randomize=not no_randomize, trace_dir=trace_dir)
    report["policy"] = str(pol.path)
    console.print(_episode_table(report, f"{crs.name} in {engine}: per episode"))
    console.print(_total_table({engine: report["total"]}, "total"))
    _write_json(json_path, report)


@click.command("sim2sim")
@click.option("--policy", required=True, help="checkpoint file, run directory or run name")
@click.option("--course", default="flat400", show_default=True)
@click.option("--episodes", type=click.IntRange(1), default=5, show_default=True)
@click.option("--seconds", type=click.FloatRange(0.1), default=30.0, show_default=True)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--json", "json_path", help="write the report here")
@click.option("--runs-dir", default="runs", show_default=True)
def sim2sim(policy, course, episodes, seconds, seed, json_path, runs_dir) -> None:
    """Run the policy in its training engine and in the other one, side by side; refuse
    if they disagree on joint order, units, quaternions, timing or gains. Exit 1 when a
    measured gap exceeds its bound (docs/sim2sim.md)."""
    from brachia_cli.sim2sim import sim2sim as run

    robot, pol, crs = _load(policy, course, runs_dir)
    train_engine = pol.train_config.get("engine", "pybullet")
    with console.status(f"sim2sim on {crs.name}"):
        report = run(pol, robot, crs, train_engine, episodes=episodes, seconds=seconds,
                     seed=seed)
    report["policy"] = str(pol.path)
    checks = Table(title="start-up agreement")
    checks.add_column("check")
    checks.add_column("ok")
    for c in report["checks"]:
        checks.add_row(c["name"], "[green]yes[/]" if c["ok"] else "[red]NO[/]")
    console.print(checks)
    console.print(_total_table(report["totals"], "metrics side by side"))
    gap = Table(title="gap")
    for col in ("quantity", "value", "bound", "verdict"):
        gap.add_column(col)
    for k, v in report["gap"].items():
        bound = report["bounds"].get(k)
        verdict = "" if bound is None else ("[green]pass[/]" if report["verdicts"][k]
                                            else "[red]FAIL[/]")
        gap.add_row(k, _fmt(v), _fmt(bound), verdict)
    console.print(gap)
    _write_json(json_path, report)
    if not report["passed"]:
        sys.exit(1)


#: the paper's Sim-to-Sim experiments (Sec. V-A) and the hardware course (Sec. V-B)
EXPERIMENTS = {
    "flat400": {"course": "flat400", "episodes": 10, "seconds": 120.0,
                "paper": "10/10 trials traverse more than 30 bars"},
    "perturbed": {"course": "perturbed", "episodes": 10, "seconds": 120.0,
                  "paper": "continuous progress, with re-grasps after misses"},
    "incline5": {"course": "incline5", "episodes": 1, "seconds": 150.0,
                 "paper": "28/30 reaches succeed (93.3 %)"},
    "circular36": {"course": "circular36", "episodes": 3, "seconds": 150.0,
                   "paper": "91/100 reaches succeed (91 %); >= 100 reaches over the trials"},
    "hw4": {"course": "hw4", "episodes": 3, "seconds": 30.0,
            "paper": "3/3 reaching phases complete, no fall"},
}


@click.command("experiment")
@click.argument("name", type=click.Choice(sorted(EXPERIMENTS)))
@click.option("--policy", required=True, help="checkpoint file, run directory or run name")
@click.option("--engine", default="mujoco", show_default=True)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--json", "json_path", help="default: docs/results/experiment_<name>.json")
@click.option("--runs-dir", default="runs", show_default=True)
def experiment(name, policy, engine, seed, json_path, runs_dir) -> None:
    """One of the paper's experiments, as one command (trial counts as in the paper)."""
    from brachia_cli.evaluate import evaluate

    _check_engine(engine)
    spec = EXPERIMENTS[name]
    robot, pol, crs = _load(policy, spec["course"], runs_dir)
    with console.status(f"experiment {name}: {spec['episodes']} episodes in {engine}"):
        report = evaluate(pol, robot, crs, engine, spec["episodes"], spec["seconds"], seed)
    report.update({"experiment": name, "paper": spec["paper"], "policy": str(pol.path)})
    console.print(_episode_table(report, f"experiment {name} ({crs.name}, {engine})"))
    console.print(_total_table({engine: report["total"]}, f"total; paper: {spec['paper']}"))
    _write_json(json_path or f"docs/results/experiment_{name}.json", report)
