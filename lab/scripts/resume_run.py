"""Put a kept run (``lab/runs/NAME``, written by ``keep_run.py --latest``) back under
``runs/`` so that training can go on where it stopped:

    python lab/scripts/resume_run.py NAME            # -> runs/NAME
    brachia train --resume NAME --runs-dir runs

Copies ``config.yaml`` and ``git/``, decompresses ``metrics.jsonl.gz`` into
``metrics.jsonl``, and puts ``latest.pt`` at ``checkpoints/latest.pt`` and, where the
record has them, ``best.json`` and ``best.pt`` beside it (the run's best hardware-start
evaluation so far, which a ``keep_best`` stage goes on comparing against). The notebook's
runs are read-only to ``brachia train`` (``--resume`` refuses them), so a long run lives
in ``runs/`` while it trains and ``keep_run.py`` copies its record back. An existing
``runs/NAME`` is not overwritten unless it is older than the kept record (``--force``
overwrites it anyway).
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import run_record  # noqa: E402

from brachia_cli.policy.runs import write_atomically  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def iteration_of(run: Path) -> int:
    """The last logged iteration of a run's metrics (-1 where it has none)."""
    try:
        rows = run_record.metrics_rows(run)
    except FileNotFoundError:
        return -1
    return int(rows[-1]["iteration"]) if rows else -1


def restore(kept: Path, out: Path, force: bool = False) -> Path:
    for name in ("config.yaml", "metrics.jsonl.gz", "latest.pt"):
        if not (kept / name).is_file():
            raise SystemExit(f"{kept / name}: no such file (keep the run with keep_run.py "
                             "--latest)")
    if out.exists() and not force and iteration_of(out) >= iteration_of(kept):
        raise SystemExit(f"{out}: already at iteration {iteration_of(out)}, not behind the "
                         f"kept record ({iteration_of(kept)}); --force replaces it")
    (out / "checkpoints").mkdir(parents=True, exist_ok=True)
    shutil.copyfile(kept / "config.yaml", out / "config.yaml")
    if (kept / "git").is_dir():
        shutil.copytree(kept / "git", out / "git", dirs_exist_ok=True)
    text = run_record.metrics_text(kept)
    write_atomically(out / "metrics.jsonl", lambda tmp: Path(tmp).write_text(text))
    write_atomically(out / "checkpoints" / "latest.pt",
                     lambda tmp: shutil.copyfile(kept / "latest.pt", tmp))
    if (kept / "best.json").is_file() and (kept / "best.pt").is_file():
        for name in ("best.pt", "best.json"):
            write_atomically(out / "checkpoints" / name,
                             lambda tmp, name=name: shutil.copyfile(kept / name, tmp))
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("name", help="the kept run's folder name under lab/runs")
    parser.add_argument("--runs-dir", type=Path, default=ROOT / "runs")
    parser.add_argument("--force", action="store_true")
    args = parser.parse_args(argv)
    out = restore(ROOT / "lab" / "runs" / args.name, args.runs_dir / args.name, args.force)
    print(f"{out}: at iteration {iteration_of(out)}; go on with brachia train --resume "
          f"{args.name} --runs-dir {args.runs_dir}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
