"""Progress of long commands (training, evaluation): a rich progress line on a terminal,
a plain log line every ``every`` steps when the output is a file, a pipe or CI.

The caller says what the numbers are (``fields``, already formatted); this module only
decides how they are shown, and adds the ETA.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}" if hours else f"{rest // 60}:{rest % 60:02d}"


class Reporter:
    """Shows ``completed/total`` and the caller's fields; see :func:`report_progress`."""

    def __init__(self, console: Console, title: str, total: int, unit: str, completed: int,
                 every: int, quiet: bool):
        self.console, self.title, self.total, self.unit = console, title, total, unit
        self.every = max(1, every)
        self.plain = not console.is_terminal
        self.quiet = quiet
        self._start_completed = completed
        self._start = time.monotonic()
        self._last_line = completed
        self._progress = None
        if not quiet and not self.plain:
            self._progress = Progress(
                TextColumn(f"[bold]{title}[/]"), BarColumn(bar_width=20),
                TextColumn(f"{unit} {{task.completed:.0f}}/{{task.total:.0f}}"),
                TextColumn("{task.fields[text]}"), TimeElapsedColumn(), TextColumn("ETA"),
                TimeRemainingColumn(), console=console,
            )
            self._task = self._progress.add_task(title, total=total, completed=completed, text="")

    def eta_s(self, completed: int) -> float | None:
        done = completed - self._start_completed
        if done <= 0:
            return None
        return (time.monotonic() - self._start) / done * max(self.total - completed, 0)

    def update(self, completed: int, fields: dict[str, str], force: bool = False) -> None:
        """``completed`` of ``total`` done; ``fields`` the numbers that matter now."""
        if self.quiet:
            return
        text = "  ".join(f"{k} {v}" for k, v in fields.items())
        if self._progress is not None:
            self._progress.update(self._task, completed=completed, text=text)
            return
        first = self._last_line == self._start_completed  # a first line early, then every N
        due = (completed - self._last_line >= self.every or completed >= self.total
               or first) and completed != self._last_line
        if not (due or force):
            return
        self._last_line = completed
        eta = self.eta_s(completed)
        elapsed = time.monotonic() - self._start
        self.console.print(
            f"{self.title} {self.unit} {completed}/{self.total}  {text}  "
            f"elapsed {_clock(elapsed)}  ETA {'-' if eta is None else _clock(eta)}",
            highlight=False, soft_wrap=True, markup=False,
        )


@contextmanager
def report_progress(console: Console, title: str, total: int, unit: str = "", completed: int = 0,
                    every: int = 10, quiet: bool = False) -> Iterator[Reporter]:
    """A :class:`Reporter` for the block: rich on a terminal, a line every ``every``
    steps (and at the end) otherwise, nothing with ``quiet``."""
    reporter = Reporter(console, title, total, unit, completed, every, quiet)
    if reporter._progress is None:
        yield reporter
        return
    with reporter._progress:
        yield reporter
