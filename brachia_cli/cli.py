"""The ``brachia`` console command: argument parsing only; work happens in library code.

Start-up is kept light (``brachia --help`` in well under 2 s): the command modules import
only click, rich and small brachia modules at the top; torch, the engines, rsl-rl, onnx and
matplotlib are imported inside the commands that use them (``scripts/bench_startup.py``
measures it, ``tests/test_startup.py`` checks that none of them is imported by ``--help``).
"""

from __future__ import annotations

import sys

try:  # Ctrl-C while the modules load: exit quietly, as at any other time
    import click
    from rich.console import Console

    from brachia_cli import __version__
    from brachia_cli.commands import COMMANDS
    from brachia_cli.errors import BrachiaError
except KeyboardInterrupt:  # pragma: no cover - timing-dependent
    raise SystemExit(130) from None

#: exit status after Ctrl-C (128 + SIGINT), as a shell reports a process killed by it
EXIT_INTERRUPTED = 130

err_console = Console(stderr=True)


class BrachiaGroup(click.Group):
    """Turns :class:`BrachiaError` into one red line and exit code 2, and Ctrl-C into a
    quiet exit 130 (click would print "Aborted!" and exit 1)."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except BrachiaError as exc:
            err_console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
            sys.exit(2)
        except KeyboardInterrupt:
            sys.exit(EXIT_INTERRUPTED)


@click.group(cls=BrachiaGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="brachia")
def cli() -> None:
    """brachia: teach a dual-arm robot with hook hands to brachiate (WGRL)."""


for command in COMMANDS:
    cli.add_command(command)


def main() -> None:
    try:
        cli(prog_name="brachia")
    except KeyboardInterrupt:  # pragma: no cover - between parsing and the command
        sys.exit(EXIT_INTERRUPTED)


if __name__ == "__main__":
    main()
