"""How much training a policy has had: the chain of runs it was fine-tuned through
(each run's ``init_from``), back to the one trained from scratch, with the iterations each
gave and the samples they took (iterations x envs x steps per env, every rank counted),
against the paper's budget (4096 envs x 24 steps x 13 000 iterations).

    python lab/scripts/lineage.py CHECKPOINT_OR_RUN

A run's share is the iterations up to the checkpoint the next one started from (its
``latest.pt``: all it ran; a ``model_<it>.pt``: it + 1). The notebook's runs
(``lab/runs/NAME/``) keep no checkpoint files: their ``checkpoints.json`` gives the
iteration of each one they had.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import yaml

#: the repository this script is in (lab/scripts/)
REPO = Path(__file__).resolve().parents[2]
#: the notebook's folder; ``docs/results/`` until 2026-12-24
LAB, OLD_LAB = "lab", ("docs", "results")
CHECKPOINT_RECORD = "checkpoints.json"
PAPER_SAMPLES = 4096 * 24 * 13_000  # envs x steps per env x iterations (Sec. III-E)


def _located(path: Path, beside: Path | None = None) -> Path:
    """``path`` (a relative one first beside the run that names it, ``beside``: a shipped
    policy's own start checkpoint), or, where it does not exist here, the same file in
    this repository: a path saved on another machine (or checkout) from its ``lab/`` (or
    ``docs/results/``, the notebook's old place) on, and a checkpoint of a run under
    ``runs/`` (not committed) as the file of the run's record, ``lab/runs/<run>/<file>``."""
    if beside is not None and not path.is_absolute() and (beside / path).exists():
        return beside / path
    if path.exists():
        return path
    parts = path.parts
    for at in range(len(parts) - 1):
        if parts[at:at + 2] == OLD_LAB:
            return REPO.joinpath(LAB, *parts[at + 2:])
    if LAB in parts[:-1]:
        return REPO.joinpath(*parts[parts.index(LAB):])
    if not path.is_absolute() and (REPO / path).exists():
        return REPO / path
    if "runs" in parts[:-2]:
        at = len(parts) - 1 - parts[::-1].index("runs")
        record = REPO / LAB / "runs" / parts[at + 1]
        if (record / "config.yaml").is_file():
            return record / parts[-1]
    return path


def _shown(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(REPO))
    except ValueError:
        return str(path)


def _trained_in(checkpoint: Path) -> str | None:
    """The run name a checkpoint's own training record gives (None: none recorded)."""
    import torch

    ckpt = torch.load(checkpoint, map_location="cpu", weights_only=True)
    return ((ckpt.get("infos") or {}).get("train_config") or {}).get("run_name")


def _run_and_checkpoint(path: Path, beside: Path | None = None) -> tuple[Path, Path | None]:
    """A run folder and the checkpoint named (None: the run's latest). A checkpoint
    copied out of its run (a shipped policy's start checkpoint, say) belongs to the run
    its own record names, found in the notebook."""
    path = _located(path, beside)
    if path.suffix != ".pt":
        return path, None
    run = path.parent.parent if path.parent.name == "checkpoints" else path.parent
    if path.is_file() and (name := _trained_in(path)):
        config = run / "config.yaml"
        here = (yaml.safe_load(config.read_text()) or {}).get("run_name") \
            if config.is_file() else None
        if here != name and (REPO / LAB / "runs" / name / "config.yaml").is_file():
            run = REPO / LAB / "runs" / name
    return run, path


def _recorded_iteration(run: Path, name: str) -> int | None:
    """The iteration ``checkpoints.json`` records for the checkpoint ``name``."""
    record = run / CHECKPOINT_RECORD
    if not record.is_file():
        return None
    rows = json.loads(record.read_text())["checkpoints"]
    return next((r["iter"] for r in rows if r["file"] == name), None)


def _iterations(run: Path, checkpoint: Path | None) -> int:
    match = re.fullmatch(r"model_(\d+)\.pt", checkpoint.name) if checkpoint else None
    if match:
        return int(match[1]) + 1
    import torch

    latest = checkpoint or run / "checkpoints" / "latest.pt"
    if not latest.exists():
        latest = run / latest.name  # a kept run has it beside config.yaml
    if not latest.exists():
        if (recorded := _recorded_iteration(run, latest.name)) is None:
            raise SystemExit(f"{latest}: no such checkpoint, and {run / CHECKPOINT_RECORD} "
                             "does not record it")
        return recorded + 1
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
        run, checkpoint = _run_and_checkpoint(Path(config["init_from"]), beside=run)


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
