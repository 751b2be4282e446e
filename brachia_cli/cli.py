"""The ``brachia`` console command: argument parsing only; work happens in library code."""

from __future__ import annotations

import sys

import click
from rich.console import Console

from brachia_cli import __version__
from brachia_cli.commands import COMMANDS
from brachia_cli.errors import BrachiaError

err_console = Console(stderr=True)


class BrachiaGroup(click.Group):
    """Turns :class:`BrachiaError` into one red line and exit code 2."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except BrachiaError as exc:
            err_console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
            sys.exit(2)


@click.group(cls=BrachiaGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="brachia")
def cli() -> None:
    """brachia: teach a dual-arm robot with hook hands to brachiate (WGRL)."""


for command in COMMANDS:
    cli.add_command(command)


def main() -> None:
    cli(prog_name="brachia")


if __name__ == "__main__":
    main()
