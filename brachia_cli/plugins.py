"""Entry-point plugin discovery.

Every plugin — built-in or third-party — is found through ``importlib.metadata``
entry points. Nothing is special-cased: the built-ins are registered in this
project's ``pyproject.toml`` exactly as another package would register its own.
"""

from __future__ import annotations

from importlib.metadata import entry_points
from typing import Any

from brachia_cli.errors import BrachiaError

GROUPS = {
    "courses": "brachia.courses",
    "rewards": "brachia.rewards",
    "terminations": "brachia.terminations",
    "engines": "brachia.engines",
    "imus": "brachia.imus",
}


def available(kind: str) -> list[str]:
    """Sorted names of the plugins registered for ``kind`` (e.g. ``"courses"``)."""
    return sorted({ep.name for ep in entry_points(group=GROUPS[kind])})


def load(kind: str, name: str) -> Any:
    """Load the plugin ``name`` of ``kind``; unknown names list the available ones."""
    matches = [ep for ep in entry_points(group=GROUPS[kind]) if ep.name == name]
    if not matches:
        names = ", ".join(available(kind)) or "(none installed)"
        raise BrachiaError(f"unknown {kind[:-1]} plugin {name!r}; available: {names}")
    try:
        return matches[0].load()
    except Exception as exc:  # a broken third-party plugin must not crash with a traceback
        raise BrachiaError(
            f"{kind[:-1]} plugin {name!r} ({matches[0].value}) failed to load: {exc}"
        ) from exc
