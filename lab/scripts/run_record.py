"""A run's record as the notebook keeps it (``lab/runs/NAME/``): ``metrics.jsonl`` is
stored gzip-compressed there (``metrics.jsonl.gz``), and a run under ``runs/`` has it
plain. The scripts here read either through :func:`metrics_text`."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

METRICS = "metrics.jsonl"


def metrics_text(run: Path) -> str:
    """The run's ``metrics.jsonl``, or its compressed copy where only that is kept."""
    log = Path(run) / METRICS
    compressed = log.with_name(METRICS + ".gz")
    if not log.is_file() and compressed.is_file():
        return gzip.decompress(compressed.read_bytes()).decode()
    return log.read_text()


def metrics_rows(run: Path) -> list[dict]:
    """One dict per logged iteration, in file order."""
    return [json.loads(line) for line in metrics_text(run).splitlines() if line.strip()]


def write_compressed(src: Path, dst: Path) -> None:
    """``src`` gzip-compressed into ``dst``, with no name or time in the header, so the
    same log always gives the same bytes."""
    with open(dst, "wb") as raw, gzip.GzipFile(filename="", mode="wb", fileobj=raw,
                                               compresslevel=9, mtime=0) as out:
        out.write(Path(src).read_bytes())
