"""``brachia bench``: parsing and the table; the measuring is in brachia_cli.release.bench."""

from __future__ import annotations

import json
import shlex
import sys
from dataclasses import asdict
from datetime import datetime, timezone
from pathlib import Path

import click
from rich.console import Console
from rich.table import Table

from brachia_cli.commands.options import engine_option
from brachia_cli.errors import BrachiaError

console = Console()

#: the terminal table's columns: (legend key, header); headers of two lines keep the
#: table within 80 columns (each is explained in the legend printed under it)
COLUMNS = (("engine", "engine"), ("envs", "envs"), ("w/l", "w/l"), ("bare", "bare"),
           ("task", "task"), ("train", "train"), ("task/bare", "task/\nbare"),
           ("train/task", "train/\ntask"), ("peak MB", "peak\nMB"))


@click.command("bench")
@engine_option(("mujoco", "pybullet"), "engine plugin(s) (repeatable)", multiple=True,
               dest="engines")
@click.option("--num-envs", "num_envs", multiple=True, type=click.IntRange(1),
              default=(64, 256), show_default=True, help="env counts (repeatable)")
@click.option("--workers", "workers", multiple=True, type=click.IntRange(0), default=(0,),
              show_default=True,
              help="engine worker processes (repeatable); 0 = the default plan")
@click.option("--case", "specs", multiple=True, metavar="ENGINE:ENVS[:WORKERS[:LEARN]]",
              help="measure exactly these cases (repeatable) instead of the combinations "
                   "of --engine, --num-envs, --workers and --learn-threads")
@click.option("--threads", type=click.IntRange(0), default=0, show_default=True,
              help="cores to use; 0 = all this process may use")
@click.option("--learn-threads", "learn_threads", multiple=True, type=click.IntRange(0),
              default=(0,), show_default=True,
              help="torch threads in the PPO update (repeatable); 0 = the default plan")
@click.option("--motor-model", "motor_models", multiple=True, type=click.Choice(["on", "off"]),
              default=("on",), show_default=True,
              help="the motors' torque-speed line on every physics step (repeatable: both "
                   "measures its cost); off: the constant peak-torque clip")
@click.option("--steps", type=click.IntRange(1), default=100, show_default=True,
              help="policy steps timed for the bare and task rates")
@click.option("--iterations", type=click.IntRange(1), default=3, show_default=True,
              help="training iterations timed (after one warm-up)")
@click.option("--json", "json_path", type=click.Path(dir_okay=False),
              help="write every figure as JSON here (keys: docs/bench.md)")
@click.option("--out", "md_path", type=click.Path(dir_okay=False),
              help="write the markdown table and its legend here (e.g. bench.md)")
@click.option("--timeout", type=click.FloatRange(1), default=1800.0, show_default=True,
              help="seconds one case may take")
@click.option("--device", default="cpu", show_default=True,
              help="torch device of the policy and the PPO update, and where a GPU engine "
                   "(mjx) keeps its worlds: cpu, cuda, cuda:1; CPU engines (mujoco, "
                   "pybullet) and the task's tensors stay on the CPU")
def bench(engines, num_envs, workers, specs, threads, learn_threads, motor_models, steps,
          iterations, json_path, md_path, timeout, device) -> None:
    """Measure, per engine and env count: the bare engine's ceiling, the task's
    env-steps/s with random actions, training samples/s with PPO updates, their ratios,
    peak memory and where the time goes. Each case runs in a fresh process."""
    from brachia_cli.provenance import commit, machine, versions
    from brachia_cli.release import bench as lib

    if device.startswith("cuda"):
        import torch

        if not torch.cuda.is_available():
            raise BrachiaError(f"--device {device}: torch sees no CUDA device here")
    if specs:
        from brachia_cli import plugins

        models = [m == "on" for m in dict.fromkeys(motor_models)]
        cases = [lib.parse_case(spec, threads, steps, iterations, device, mm)
                 for spec in specs for mm in models]
        available = plugins.available("engines")
        for case in cases:
            if case.engine not in available:
                raise BrachiaError(f"--case {case.engine}:...: unknown engine; choices: "
                                   f"{', '.join(available)}")
    else:
        cases = lib.expand(engines, num_envs, workers, threads, steps, iterations,
                           learn_threads, device,
                           [m == "on" for m in dict.fromkeys(motor_models)])
    report = {
        "command": "brachia bench " + shlex.join(sys.argv[2:]) if len(sys.argv) > 1
        else "brachia bench",
        "commit": commit(),
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": machine(device),
        "versions": versions(),
        "results": [],
    }
    table = Table(title="brachia bench (env-steps/s; train: samples/s)")
    for key, header in COLUMNS:
        table.add_column(header, justify="left" if key == "engine" else "right", no_wrap=True)
    with console.status("") as status:
        for i, case in enumerate(cases, 1):
            status.update(f"case {i}/{len(cases)}: {case.label}")
            try:
                r = lib.run_isolated(case, timeout=timeout)
            except BrachiaError as exc:
                report["results"].append({"case": asdict(case), "error": str(exc)})
                console.print(f"[red]{exc}[/]", highlight=False)
                continue
            report["results"].append(r)
            table.add_row(case.engine_text, str(case.num_envs),
                          f"{r['plan']['workers']}/{r['plan']['torch_learn']}",
                          f"{r['bare']['env_steps_per_s']:.0f}",
                          f"{r['task']['env_steps_per_s']:.0f}",
                          f"{r['train']['samples_per_s']:.0f}",
                          f"{r['ratios']['task_over_bare']:.0%}",
                          f"{r['ratios']['train_over_task']:.0%}",
                          f"{r['peak_memory_mb']:.0f}")
            if not console.is_terminal:
                console.print(f"case {i}/{len(cases)} {case.label}: task "
                              f"{r['task']['env_steps_per_s']:.0f}/s, train "
                              f"{r['train']['samples_per_s']:.0f}/s", highlight=False)
    console.print(table)
    for line in lib.legend(key for key, _ in COLUMNS):
        console.print(line, highlight=False)
    if json_path:
        Path(json_path).parent.mkdir(parents=True, exist_ok=True)
        Path(json_path).write_text(json.dumps(report, indent=1) + "\n")
        console.print(f"wrote {json_path}")
    if md_path:
        Path(md_path).parent.mkdir(parents=True, exist_ok=True)
        Path(md_path).write_text(lib.markdown(report))
        console.print(f"wrote {md_path}")
    if all("error" in r for r in report["results"]):
        raise SystemExit(1)
