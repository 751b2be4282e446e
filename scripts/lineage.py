"""How much training a policy has had: the chain of runs it was fine-tuned through
(each run's ``init_from``), back to the one trained from scratch, with the iterations each
gave and the samples they took (iterations x envs x steps per env, every rank counted),
against the paper's budget (4096 envs x 24 steps x 13 000 iterations).

    python scripts/lineage.py CHECKPOINT_OR_RUN

A run's share is the iterations up to the checkpoint the next one started from (its
``latest.pt``: all it ran; a ``model_<it>.pt``: it + 1).
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import yaml

from brachia_cli.policy.runs import PROJECT_ROOT, committed_copy

PAPER_SAMPLES = 4096 * 24 * 13_000  # envs x steps per env x iterations (Sec. III-E)


def _located(path: Path) -> Path:
    """``path``, or, where it does not exist here, the same file in this repository: a
    path saved on another machine (or checkout) from its ``docs/`` on, and a checkpoint
    of a run under ``runs/`` (not committed) as the run's committed copy,
    ``docs/results/runs/<run>/<file>``."""
    if path.exists():
        return path
    parts = path.parts
    if "docs" in parts:
        return PROJECT_ROOT.joinpath(*parts[parts.index("docs"):])
    if not path.is_absolute() and (PROJECT_ROOT / path).exists():
        return PROJECT_ROOT / path
    return committed_copy(path, PROJECT_ROOT / "docs" / "results" / "runs")


def _shown(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(PROJECT_ROOT))
    except ValueError:
        return str(path)


def _run_and_checkpoint(path: Path) -> tuple[Path, Path | None]:
    """A run folder and the checkpoint named (None: the run's latest)."""
    path = _located(path)
    if path.suffix == ".pt":
        run = path.parent.parent if path.parent.name == "checkpoints" else path.parent
        return run, path
    return path, None


def _iterations(run: Path, checkpoint: Path | None) -> int:
    match = re.fullmatch(r"model_(\d+)\.pt", checkpoint.name) if checkpoint else None
    if match:
        return int(match[1]) + 1
    import torch

    latest = checkpoint or run / "checkpoints" / "latest.pt"
    if not latest.exists():
        latest = run / "latest.pt"  # a committed run keeps it beside config.yaml
    return int(torch.load(latest, map_location="cpu", weights_only=True)["iter"]) + 1


def lineage(path: Path) -> list[dict]:
    """The chain of runs behind ``path``, newest first."""
    rows, seen = [], set()
    run, checkpoint = _run_and_checkpoint(Path(path))
    while True:
        config_file = run / "config.yaml"
        if not config_file.exists():
            raise SystemExit(f"{run}: no config.yaml (not a brachia run)")
        if run.resolve() in seen:
            raise SystemExit(f"{run}: its init_from chain loops")
        seen.add(run.resolve())
        config = yaml.safe_load(config_file.read_text())
        iterations = _iterations(run, checkpoint)
        world = config.get("resolved", {}).get("world_size", 1)
        per_iteration = config["num_envs"] * world * config["ppo"]["num_steps_per_env"]
        rows.append({"run": _shown(run), "iterations": iterations,
                     "envs": config["num_envs"] * world, "samples": iterations * per_iteration,
                     "init_from": config.get("init_from")})
        if not config.get("init_from"):
            return rows
        run, checkpoint = _run_and_checkpoint(Path(config["init_from"]))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("path", type=Path)
    args = parser.parse_args(argv)
    rows = lineage(args.path)
    print("| run | iterations | envs | samples |")
    print("|---|---|---|---|")
    for r in rows:
        print(f"| {r['run']} | {r['iterations']} | {r['envs']} | {r['samples'] / 1e6:.1f} M |")
    total = sum(r["samples"] for r in rows)
    print(f"\n{sum(r['iterations'] for r in rows)} iterations, {total / 1e6:.1f} M samples: "
          f"{100 * total / PAPER_SAMPLES:.1f} % of the paper's {PAPER_SAMPLES / 1e9:.2f} G")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
