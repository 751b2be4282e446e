"""The ``brachia`` console command: argument parsing only; work happens in library code.

Start-up is kept light (``brachia --help`` in well under 2 s): the command modules import
only click, rich and small brachia modules at the top; torch, the engines, rsl-rl, onnx and
matplotlib are imported inside the commands that use them (``lab/scripts/bench_startup.py``
measures it, ``tests/test_startup.py`` checks that none of them is imported by ``--help``).
"""

from __future__ import annotations

import contextlib
import sys

try:  # Ctrl-C while the modules load: exit quietly, as at any other time
    import click
    from rich.console import Console
    from rich.text import Text

    from brachia_cli import __version__
    from brachia_cli.commands import COMMANDS
    from brachia_cli.errors import BrachiaError
except KeyboardInterrupt:  # pragma: no cover - timing-dependent
    raise SystemExit(130) from None

#: exit status after Ctrl-C (128 + SIGINT), as a shell reports a process killed by it
EXIT_INTERRUPTED = 130

err_console = Console(stderr=True)

#: a group called without a command (click >= 8.2 raises it; 8.1 prints the help itself)
_NO_ARGS_IS_HELP = getattr(click.exceptions, "NoArgsIsHelpError", ())


def _fail(message: str) -> None:
    """One red line on stderr (the message as written: no markup), exit code 2."""
    err_console.print(Text.assemble(("error:", "bold red"), " ", message), highlight=False,
                      soft_wrap=True)
    sys.exit(2)


def usage_line(exc: click.UsageError) -> str:
    """A usage error as one line: click's message (it names the option or argument and
    why), and where the help is."""
    message = " ".join(exc.format_message().split()).removesuffix(".")
    where = exc.ctx.command_path if exc.ctx is not None else "brachia"
    return f"{message[:1].lower()}{message[1:]} (help: {where} --help)"


@contextlib.contextmanager
def _one_line_errors():
    """:class:`BrachiaError` and click's usage errors (a bad value, an unknown option or
    command) as one red line and exit 2; Ctrl-C as a quiet exit 130 (click would print
    "Aborted!" and exit 1). A missing argument keeps click's usage block, whose usage line
    says which arguments the command takes; a group called bare shows its help."""
    try:
        yield
    except _NO_ARGS_IS_HELP:
        raise
    except click.MissingParameter as exc:
        if not isinstance(exc.param, click.Argument):
            _fail(usage_line(exc))
        raise
    except click.UsageError as exc:
        _fail(usage_line(exc))
    except BrachiaError as exc:
        _fail(str(exc))
    except KeyboardInterrupt:
        sys.exit(EXIT_INTERRUPTED)


class BrachiaGroup(click.Group):
    """The top command: errors as :func:`_one_line_errors` says, its own options' and the
    subcommands' alike."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        with _one_line_errors():
            return super().parse_args(ctx, args)

    def invoke(self, ctx: click.Context):
        with _one_line_errors():
            return super().invoke(ctx)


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
