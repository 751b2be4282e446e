"""``brachia follower``: run the scripted waypoint follower and report its rates."""

from __future__ import annotations

import json
from pathlib import Path

import click
from rich.console import Console
from rich.table import Table

from brachia_cli.commands.options import engine_option

console = Console()


@click.command("follower")
@engine_option(("pybullet", "mujoco"), "engine plugin(s) to run it in (repeatable)",
               multiple=True, dest="engines")
@click.option("--start", "starts", multiple=True, type=click.Choice(["one-bar", "two-bar"]),
              help="start type(s) (repeatable); default: both")
@click.option("--num-envs", default=16, show_default=True, type=click.IntRange(min=1))
@click.option("--seconds", default=3.0, show_default=True, type=click.FloatRange(min=0.1))
@click.option("--threshold", "thresholds", multiple=True, type=click.FloatRange(0, 1,
              min_open=True), help="waypoint threshold(s) l~_th (repeatable); "
              "default: the configured start (0.03)")
@click.option("--pump", "pumps", multiple=True, type=click.FloatRange(min=0),
              help="pump a swing for up to SECONDS before the release, from one-bar "
              "hangs (repeatable; 0 = no pump, the default)")
@click.option("--pump-release", "pump_releases", multiple=True, type=float,
              help="the swing phase (deg) at which a pumped release starts: 0 the bottom "
              "swinging forward, 45 (the default) halfway up, 90 the forward peak, -90 the "
              "backward peak (repeatable)")
@click.option("--pump-swing", default=None, type=click.FloatRange(min=0),
              help="stop pumping once the body swings this far forward (deg; default 26)")
@click.option("--policy", default=None,
              help="measure this trained policy the same way instead of the follower "
              "(which waypoint stops it, how near it gets to w4)")
@click.option("--json", "json_path", type=click.Path(dir_okay=False),
              help="write the rates as JSON here")
def follower(engines, starts, num_envs, seconds, thresholds, pumps, pump_releases, pump_swing,
             policy, json_path) -> None:
    """Scripted waypoint follower (an oracle, never used for training): per engine and
    start type, the fraction of envs (randomised courses, masses, friction) whose
    reaching hook released, passed each waypoint, passed all five, and hooked the
    target bar in one reaching phase. docs/wgrl.md explains what it does."""
    import math
    from dataclasses import replace

    from brachia_cli.evaluation.follower import FollowerConfig, run_follower, run_policy

    base = FollowerConfig()
    if pump_swing is not None:
        base = replace(base, pump_swing=math.radians(pump_swing))
    configs = []  # one follower per pump time and release phase (one row for no pump)
    for pump_s in pumps or (0.0,):
        for release in (pump_releases or (None,)) if pump_s > 0 else (None,):
            cfg = replace(base, pump_s=pump_s)
            if release is not None:
                cfg = replace(cfg, pump_release_phase=math.radians(release))
            configs.append(cfg)

    actor = None
    if policy is not None:
        from brachia_cli.policy.load import load_policy
        from brachia_cli.robot.model import load_robot

        actor = load_policy(policy, load_robot())
        console.print(f"policy: {actor.path}")
    rows = []
    with console.status("running the follower" if actor is None else "running the policy"):
        for engine in engines:
            for start in starts or ("one-bar", "two-bar"):
                for threshold in thresholds or (None,):
                    if actor is None:
                        rows.extend(run_follower(engine, start, num_envs, seconds, threshold,
                                                 config=cfg) for cfg in configs)
                    else:
                        rows.append(run_policy(actor, engine, start, num_envs, seconds,
                                               threshold))
    who = "waypoint follower" if actor is None else f"policy {actor.path.parent.parent.name}"
    table = Table(title=f"{who}, {num_envs} envs, {seconds:g} s")
    pumped = actor is None and any(r["pump_s"] > 0 for r in rows)
    pump_cols = ("pump", "release at°", "swing°", "v fwd") if pumped else ()
    for col in ("engine", "start", "l~_th", *pump_cols, "released", "w1", "w2", "w3", "w4",
                "w5", "all five", "reached", "fell", "to w4"):
        table.add_column(col, justify="right")
    for r in rows:
        pct = lambda x: f"{100 * x:.0f} %"  # noqa: E731
        pump = ()
        if pumped:  # the medians before the turn: forward swing (deg), torso speed (m/s)
            num = lambda x, fmt: "-" if x is None else format(x, fmt)  # noqa: E731
            pump = (f"{r['pump_s']:g} s", num(r["pump_release_phase_deg"], ".0f"),
                    num(r["swing_peak_deg"], ".0f"), num(r["speed_peak_m_s"], ".2f"))
        table.add_row(r["engine"], r["start"], f"{r['threshold']:.2f}", *pump,
                      pct(r["released"]), *[pct(p) for p in r["passed"]], pct(r["all_five"]),
                      pct(r["reached"]), pct(r["fell"]), f"{100 * r['closest_to_w4_m']:.0f} cm")
    console.print(table)
    if json_path:
        import platform
        import sys
        from datetime import datetime, timezone

        from brachia_cli.provenance import commit

        record = {"command": "brachia " + " ".join(sys.argv[1:]), "commit": commit(),
                  "machine": f"{platform.node()} {platform.processor() or platform.machine()}",
                  "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                  "results": rows}
        Path(json_path).write_text(json.dumps(record, indent=2) + "\n")
        console.print(f"wrote {json_path}")
