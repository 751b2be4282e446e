"""CLI subcommands. Each module exposes one click command (or group)."""

from brachia_cli.commands.design_course import design_course
from brachia_cli.commands.info import info
from brachia_cli.commands.pending import deploy, eval_, sim2sim, train
from brachia_cli.commands.physics import physics

COMMANDS = [design_course, train, eval_, sim2sim, deploy, info, physics]
