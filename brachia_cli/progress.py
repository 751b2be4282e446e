"""Progress of long commands (training, evaluation, sim2sim): one live line on a terminal,
laid out for the terminal's width; a plain log line every ``every`` steps when the output
is a file, a pipe or CI.

The caller says what the numbers are (``fields``, already formatted, most important
first); this module decides how they are shown, and adds the elapsed time and the ETA.
On a terminal the title, the count, the elapsed time and the ETA are always shown; the
fields follow as many as fit, then the bar where there is room left.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from rich.console import Console, ConsoleOptions, RenderResult
from rich.live import Live
from rich.text import Text

#: steps timed after the first reported one before an ETA is given
ETA_AFTER_STEPS = 2
#: the bar's width where the line has room for it; narrower than MIN_BAR_WIDTH, no bar
BAR_WIDTH = 20
MIN_BAR_WIDTH = 8
#: between the count, each field and the times
GAP = "  "


def _hms(seconds: float) -> str:
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}" if hours else f"{rest // 60}:{rest % 60:02d}"


class Eta:
    """Time left, from the pace since the first reported step.

    The first step carries the start-up (loading, building the engines, a compile): timed
    from the start, a 15 s evaluation's first ETA read 12 minutes. So the pace is measured
    from the first report on, and there is no ETA until ``after`` more steps are timed."""

    def __init__(self, total: int, after: int = ETA_AFTER_STEPS):
        self.total, self.after = total, max(1, after)
        self._first: tuple[int, float] | None = None  # (completed, time) at the first report
        self.left_s: float | None = None

    def observe(self, completed: int, now: float) -> float | None:
        """``completed`` steps done at time ``now``; returns (and keeps) the seconds left."""
        if completed >= self.total:
            self.left_s = 0.0
        elif self._first is None:
            self._first = (completed, now)
            self.left_s = None
        else:
            timed = completed - self._first[0]
            self.left_s = (None if timed < self.after
                           else (now - self._first[1]) / timed * (self.total - completed))
        return self.left_s


class Reporter:
    """Shows ``completed/total`` and the caller's fields; see :func:`report_progress`.

    ``clock`` gives seconds (``time.monotonic``; tests pass their own)."""

    def __init__(self, console: Console, title: str, total: int, unit: str, completed: int,
                 every: int, quiet: bool, clock: Callable[[], float] = time.monotonic):
        self.console, self.title, self.total, self.unit = console, title, total, unit
        self.every = max(1, every)
        self.plain = not console.is_terminal
        self.quiet = quiet
        self.clock = clock
        self.completed = completed
        self.fields: dict[str, str] = {}
        self._eta = Eta(total)
        self._start = clock()
        self._start_completed = completed
        self._last_line = completed
        self._live = None
        if not quiet and not self.plain:
            self._live = Live(_LiveLine(self), console=console, refresh_per_second=4)

    def _times(self) -> tuple[str, int]:
        """The elapsed time and the ETA, and the columns kept for them: as many as for
        an ETA of minutes, while there is none yet (so the fields do not jump when it comes)."""
        eta = "-" if self._eta.left_s is None else _hms(self._eta.left_s)
        times = f"elapsed {_hms(self.clock() - self._start)}  ETA {eta}"
        return times, len(times) + max(0, len("0:00") - len(eta))

    def _count(self) -> str:
        return f"{self.unit} {self.completed}/{self.total}".strip()

    def line(self, width: int | None = None) -> str:
        """The progress line as text: everything (``width`` None), or laid out to fit."""
        return self.text(width).plain

    def text(self, width: int | None = None) -> Text:
        """The progress line; with ``width``, at most that many columns: the title (cut
        short only if nothing else leaves it room), the count, the elapsed time and the
        ETA always, then the fields in order as many as fit, then the bar if room is left."""
        count, (times, kept) = self._count(), self._times()
        fields = [f"{k} {v}" for k, v in self.fields.items()]
        if width is None:
            return Text(GAP.join([f"{self.title} {count}", *fields, times]))
        fixed = len(count) + len(GAP) + kept
        title = self.title
        room = width - fixed - 1
        if len(title) > room:
            title = title[:max(room - 1, 0)] + "…" if room > 1 else title[:1]
        left = width - len(title) - 1 - fixed
        shown = []
        for field in fields:  # a long field is skipped; a shorter one after it may fit
            if len(GAP) + len(field) <= left:
                shown.append(field)
                left -= len(GAP) + len(field)
        line = Text(no_wrap=True, overflow="ellipsis")
        line.append(title, style="bold")
        line.append(" ")
        if left >= MIN_BAR_WIDTH + 1:
            bar = min(BAR_WIDTH, left - 1)
            filled = round(bar * min(self.completed / max(self.total, 1), 1.0))
            line.append("━" * filled, style="bar.complete")
            line.append("━" * (bar - filled), style="bar.back")
            line.append(" ")
        line.append(GAP.join([count, *shown, times]))
        line.truncate(width)
        return line

    def update(self, completed: int, fields: dict[str, str], force: bool = False) -> None:
        """``completed`` of ``total`` done; ``fields`` the numbers that matter now, most
        important first."""
        if self.quiet:
            return
        self.completed, self.fields = completed, dict(fields)
        self._eta.observe(completed, self.clock())
        if self._live is not None:
            return  # drawn by the live display a few times a second
        first = self._last_line == self._start_completed  # a first line early, then every N
        due = (completed - self._last_line >= self.every or completed >= self.total
               or first) and completed != self._last_line
        if not (due or force):
            return
        self._print()

    def finish(self) -> None:
        """The last state, if no line has shown it yet (the work may end before ``total``,
        as an evaluation does when every episode is over)."""
        if self._live is None and not self.quiet and self._last_line != self.completed:
            self._print()

    def _print(self) -> None:
        self._last_line = self.completed
        self.console.print(self.line(), highlight=False, soft_wrap=True, markup=False)


class _LiveLine:
    """The reporter's line, laid out anew for the terminal's width at each redraw."""

    def __init__(self, reporter: Reporter):
        self.reporter = reporter

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        yield self.reporter.text(options.max_width)


@contextmanager
def report_progress(console: Console, title: str, total: int, unit: str = "", completed: int = 0,
                    every: int = 10, quiet: bool = False,
                    clock: Callable[[], float] = time.monotonic) -> Iterator[Reporter]:
    """A :class:`Reporter` for the block: a live line on a terminal, a line every ``every``
    steps (and one at the end of the block) otherwise, nothing with ``quiet``."""
    reporter = Reporter(console, title, total, unit, completed, every, quiet, clock)
    if reporter._live is None:
        yield reporter
        reporter.finish()
        return
    with reporter._live:
        yield reporter
