"""``brachia search``: random search in a policy's weight neighbourhood (train/search.py)."""

from __future__ import annotations

import click
from rich.console import Console

from brachia_cli.commands.options import engine_option
from brachia_cli.errors import BrachiaError

console = Console()


def _seeds(text: str, option: str = "--seeds", empty_ok: bool = False) -> tuple[int, ...]:
    if empty_ok and text.strip().lower() in ("", "none"):
        return ()
    try:
        seeds = tuple(int(s) for s in text.split(",") if s.strip())
    except ValueError:
        raise BrachiaError(f"{option} {text!r}: comma-separated integers, e.g. 0,1") from None
    if not seeds or len(set(seeds)) != len(seeds):
        raise BrachiaError(f"{option} {text!r}: at least one seed, none twice")
    return seeds


def _line(record: dict, best: dict) -> str:
    who = "base" if record["candidate"] < 0 else f"candidate {record['candidate']}"
    seeds = ", ".join(f"seed {r['seed']} {r['bars_reached_mean']:.2f}"
                      for r in record["per_seed"])
    won = "base" if best["candidate"] < 0 else f"candidate {best['candidate']}"
    return (f"{who}: {record['bars_reached_mean']:.2f} bars per trial ({seeds}), "
            f"{record['no_bar']} with none, {record['falls']} falls; best: {won}, "
            f"{best['bars_reached_mean']:.2f}")


@click.command("search")
@click.argument("policy", required=False)
@click.option("--sigma", type=click.FloatRange(min=0, min_open=True), default=1e-4,
              show_default=True, help="std of the noise added to each layer weight and bias")
@click.option("--candidates", type=click.IntRange(0), default=None,
              help="perturbed copies to evaluate, noise seeds 0..N-1 (default 8; with "
                   "--resume: the new total)")
@click.option("--course", default="flat400", show_default=True)
@click.option("--episodes", type=click.IntRange(1), default=30, show_default=True,
              help="trials per seed")
@click.option("--seconds", type=click.FloatRange(min=0, min_open=True), default=60.0,
              show_default=True)
@click.option("--seeds", default="0,1", show_default=True,
              help="evaluation seeds, comma-separated: each candidate runs on every one")
@click.option("--confirm-seeds", default="2,3", show_default=True,
              help="after the search, the best and the base again on these seeds (none: "
                   "skip): does the best's lead hold on trials it was not chosen by?")
@engine_option("mujoco")
@click.option("--run-name", default=None, help="the search's run name (required unless "
              "--resume)")
@click.option("--runs-dir", default=None,
              help="where runs are written (default: $BRACHIA_RUNS, else ./runs)")
@click.option("--resume", default=None, metavar="RUN",
              help="continue the search RUN (a name under --runs-dir or a folder)")
def search(policy, sigma, candidates, course, episodes, seconds, seeds, confirm_seeds,
           engine, run_name, runs_dir, resume) -> None:
    """Random search around POLICY's weights on the hardware start: the base and each
    perturbed copy evaluated as `brachia eval` does on every seed, the best kept as
    RUNS_DIR/RUN_NAME/checkpoints/latest.pt (ship it with `brachia ship RUN_NAME`).

    \b
      brachia search policies/default/checkpoints/latest.pt --run-name search-s0
      brachia search --resume search-s0 --candidates 16
    """
    from pathlib import Path

    from brachia_cli.policy import runs
    from brachia_cli.train.search import SearchConfig
    from brachia_cli.train.search import search as run_search

    runs_dir = str(runs.default_runs_dir(runs_dir))
    if resume:
        if policy:
            raise click.UsageError("--resume continues a search around its own base; drop "
                                   "POLICY")
        folder = Path(resume) if Path(resume).is_dir() else Path(runs_dir) / resume
        cfg, name, runs_dir = None, folder.name, str(folder.parent)
    else:
        if not policy or not run_name:
            raise click.UsageError("give POLICY and --run-name (or --resume RUN)")
        cfg = SearchConfig(base=policy, sigma=sigma, course=course, episodes=episodes,
                           seconds=seconds, seeds=_seeds(seeds), engine=engine,
                           confirm_seeds=_seeds(confirm_seeds, "--confirm-seeds", True),
                           candidates=8 if candidates is None else candidates)
        name = run_name
    result = run_search(cfg, name, runs_dir, resume=bool(resume), candidates=candidates,
                        on_result=lambda r, b: console.print(_line(r, b), highlight=False,
                                                             soft_wrap=True))
    best, used = result["best"], result["config"]
    if best is None:
        console.print("interrupted before the first evaluation: nothing kept", highlight=False)
        raise SystemExit(130)
    won = "the base (unchanged)" if best["candidate"] < 0 else \
        f"candidate {best['candidate']} (noise seed {best['noise_seed']}, sigma {used.sigma:g})"
    other = max(used.seeds + used.confirm_seeds) + 1
    console.print(
        f"{'interrupted, kept' if result['interrupted'] else 'searched'}: "
        f"{result['evaluated']} evaluated; best {won}: {best['bars_reached_mean']:.2f} bars "
        f"per trial on seeds {','.join(map(str, used.seeds))} -> "
        f"{Path(result['run_dir']) / 'checkpoints' / 'latest.pt'}\n"
        f"chosen on these seeds: check it on another, e.g. brachia eval --policy "
        f"{result['run_dir']} --course {used.course} --episodes {used.episodes} --seconds "
        f"{used.seconds:g} --seed {other}", highlight=False, soft_wrap=True)
    checked = result.get("confirm")
    if checked and checked["candidate"] >= 0:
        b, a = checked["best"]["bars_reached_mean"], checked["base"]["bars_reached_mean"]
        verdict = "holds" if checked["holds"] else "does not hold: the base is as good or better"
        console.print(f"on seeds {','.join(map(str, checked['seeds']))}, not used to choose: "
                      f"best {b:.2f}, base {a:.2f} bars per trial; its lead {verdict} "
                      f"({Path(result['run_dir']) / 'confirm.json'})", highlight=False,
                      soft_wrap=True)
    if result["interrupted"]:
        raise SystemExit(130)
