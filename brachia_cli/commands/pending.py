"""Subcommands that are specified but not built yet.

They exist so that ``brachia --help`` shows the whole product, and they say so plainly
and exit non-zero instead of printing anything that could be mistaken for a result.
"""

from __future__ import annotations

import click

from brachia_cli.errors import BrachiaError


def _pending(name: str, issue: int, what: str) -> click.Command:
    @click.command(
        name,
        help=f"{what} [not built yet: issue #{issue}]",
        context_settings={"ignore_unknown_options": True, "allow_extra_args": True},
    )
    def command() -> None:
        raise BrachiaError(f"'brachia {name}' is not built yet (tracked in issue #{issue})")

    return command


deploy = _pending("deploy", 5, "Run a policy on the robot over CAN with safety checks.")
