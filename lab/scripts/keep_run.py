"""Keep a training run's record in the repository: what a later session needs to read it,
evaluate it, or resume it, without the run's tensorboard files or its every checkpoint.

    python lab/scripts/keep_run.py runs/NAME --actor 1999 --actor 2999 --full 2999 --latest

Writes `lab/runs/NAME/` (or `--out DIR/NAME`):

- `config.yaml`, `git/` (the commit and diff the run started from), and `best.json` (the
  hardware-start record, where the run has one), copied as they are, and `metrics.jsonl`
  gzip-compressed (`metrics.jsonl.gz`, as the notebook keeps every run's log);
- `episode_stats.txt`: `lab/scripts/episode_stats.py`'s window means (`--window`, 250 unless
  told);
- `actor/model_N.pt` for each `--actor N`: the checkpoint's actor only (format, iteration,
  actor weights, and the observation layout, joint names and train config that
  `brachia eval --policy` needs), about a tenth of the full file;
- `model_N.pt` for each `--full N`, and `latest.pt` with `--latest`: the full checkpoint
  (critic and optimizer too), for `--init-optimizer` and `brachia train --resume`;
- `best.pt` with `--best`: the run's best checkpoint by its hardware-start evaluations
  (`--eval-every` or a recipe stage's `keep_best`), beside `best.json`.

A `latest.pt` that another kept run started from (its `config.yaml`'s `init_from`) is
not replaced: the record of that run would then name another checkpoint. Keep the new
one with `--full` under its iteration instead.

Checkpoint copies are written atomically (a temporary file, then a rename), so an
interrupted copy leaves no truncated checkpoint behind. A missing iteration is a one-line
error naming the file, and nothing is written for it.

The tracked tree has a size budget (the README's): the notebook's own runs keep no
checkpoint files (`checkpoints.json` lists those they had, in git history), so keep
checkpoints with `--out` somewhere outside the tree unless a shipped policy needs one.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import shutil
import sys
from pathlib import Path

import torch
import yaml

from brachia_cli.policy.runs import write_atomically

sys.path.insert(0, str(Path(__file__).resolve().parent))
import episode_stats  # noqa: E402  (a sibling script, not a package)
import run_record  # noqa: E402

#: the checkpoint keys an actor-only copy keeps (brachia_cli.policy.load loads these)
ACTOR_KEYS = ("format", "iter", "actor_state_dict")
ACTOR_INFOS = ("obs_layout", "joint_names", "train_config")
RECORD_FILES = ("config.yaml", "metrics.jsonl")


def actor_only(checkpoint: dict) -> dict:
    """The part of a full checkpoint that running the policy needs."""
    kept = {key: checkpoint[key] for key in ACTOR_KEYS}
    infos = checkpoint.get("infos", {})
    kept["infos"] = {key: infos[key] for key in ACTOR_INFOS if key in infos}
    return kept


def _save(obj, path: Path) -> None:
    write_atomically(path, lambda tmp: torch.save(obj, tmp))


def _copy(src: Path, dst: Path) -> None:
    write_atomically(dst, lambda tmp: shutil.copyfile(src, tmp))


def episode_stats_text(run: Path, window: int) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        episode_stats.main([str(run), "--window", str(window)])
    return out.getvalue()


def started_from(latest: Path) -> list[str]:
    """The kept runs beside `latest`'s run whose `init_from` names that file."""
    tail = f"{latest.parent.name}/{latest.name}"
    named = []
    for config in sorted(latest.parent.parent.glob("*/config.yaml")):
        init = str((yaml.safe_load(config.read_text()) or {}).get("init_from") or "")
        if init.endswith(tail):
            named.append(config.parent.name)
    return named


def keep(run: Path, out: Path, actors=(), fulls=(), latest=False, window=250,
         best=False) -> list[Path]:
    """Copy the run's record into `out` (created); returns the files written."""
    ckpts = run / "checkpoints"
    if latest and (out / "latest.pt").is_file() and (users := started_from(out / "latest.pt")):
        raise SystemExit(f"{out / 'latest.pt'}: the start of {', '.join(users)} "
                         "(their init_from); not replaced (keep the new one with --full)")
    wanted = [ckpts / f"model_{n}.pt" for n in (*actors, *fulls)]
    if latest:
        wanted.append(ckpts / "latest.pt")
    if best:
        wanted.append(ckpts / "best.pt")
    for path in [run / name for name in RECORD_FILES] + wanted:
        if not path.is_file():
            raise SystemExit(f"{path}: no such file")
    out.mkdir(parents=True, exist_ok=True)
    written = []
    _copy(run / "config.yaml", out / "config.yaml")
    write_atomically(out / "metrics.jsonl.gz",
                     lambda tmp: run_record.write_compressed(run / "metrics.jsonl", tmp))
    written += [out / "config.yaml", out / "metrics.jsonl.gz"]
    if (run / "git").is_dir():
        shutil.copytree(run / "git", out / "git", dirs_exist_ok=True)
        written.append(out / "git")
    if (ckpts / "best.json").is_file():
        _copy(ckpts / "best.json", out / "best.json")
        written.append(out / "best.json")
    (out / "episode_stats.txt").write_text(episode_stats_text(run, window))
    written.append(out / "episode_stats.txt")
    for n in actors:
        (out / "actor").mkdir(exist_ok=True)
        full = torch.load(ckpts / f"model_{n}.pt", map_location="cpu", weights_only=False)
        _save(actor_only(full), out / "actor" / f"model_{n}.pt")
        written.append(out / "actor" / f"model_{n}.pt")
    for n in fulls:
        _copy(ckpts / f"model_{n}.pt", out / f"model_{n}.pt")
        written.append(out / f"model_{n}.pt")
    if latest:
        _copy(ckpts / "latest.pt", out / "latest.pt")
        written.append(out / "latest.pt")
    if best:
        _copy(ckpts / "best.pt", out / "best.pt")
        written.append(out / "best.pt")
    return written


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="the run's directory (runs/NAME)")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "runs",
                        help="where the record goes, as OUT/NAME")
    parser.add_argument("--actor", type=int, action="append", default=[],
                        help="an iteration to keep as an actor-only copy (repeatable)")
    parser.add_argument("--full", type=int, action="append", default=[],
                        help="an iteration to keep whole (repeatable)")
    parser.add_argument("--latest", action="store_true",
                        help="keep latest.pt whole, for --resume")
    parser.add_argument("--best", action="store_true",
                        help="keep best.pt (the best hardware-start evaluation's checkpoint)")
    parser.add_argument("--window", type=int, default=250,
                        help="iterations per window in episode_stats.txt")
    args = parser.parse_args(argv)
    if not (args.run / "config.yaml").is_file():
        raise SystemExit(f"{args.run}: not a run directory (no config.yaml)")
    written = keep(args.run, args.out / args.run.name, args.actor, args.full,
                   args.latest, args.window, args.best)
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
