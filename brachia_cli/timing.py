"""Wall time per named section of the step path, for ``brachia bench``.

Off by default: engines and the task hold :data:`OFF`, whose sections cost one call.
"""

from __future__ import annotations

import contextlib
import time
from collections import defaultdict


class Stopwatch:
    """Accumulates seconds per section name. Sections may nest; each is charged only its
    own time (a reset's state read-back counts as read-back, not as reset), so the
    sections add up to the time spent inside them."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self._inner: list[float] = []  # time taken by nested sections, per open level

    @contextlib.contextmanager
    def section(self, name: str):
        start = time.perf_counter()
        self._inner.append(0.0)
        try:
            yield
        finally:
            elapsed = time.perf_counter() - start
            inner = self._inner.pop()
            self.seconds[name] += elapsed - inner
            if self._inner:
                self._inner[-1] += elapsed

    def reset(self) -> None:
        self.seconds.clear()


class _Off:
    _null = contextlib.nullcontext()

    def section(self, name: str):
        return self._null


OFF = _Off()
