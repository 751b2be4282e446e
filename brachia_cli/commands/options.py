"""Options shared by several commands (parsing only)."""

from __future__ import annotations

import click

from brachia_cli import plugins


class EngineOrMix(click.ParamType):
    """An engine plugin's name, or a mix of them (``mujoco=3+pybullet=1``:
    :mod:`brachia_cli.engines.mixed`); a bad one is a usage error naming it."""

    name = "engine"

    def get_metavar(self, param, ctx=None) -> str:
        return "[" + "|".join(plugins.available("engines")) + "]"

    def convert(self, value, param, ctx):
        from brachia_cli.engines.mixed import is_mix, parse_mix
        from brachia_cli.errors import BrachiaError

        if is_mix(value):
            try:
                parse_mix(value)
            except BrachiaError as exc:
                self.fail(str(exc), param, ctx)
            return value
        choices = plugins.available("engines")
        if value not in choices:
            self.fail(f"{value!r} is not one of {', '.join(map(repr, choices))}, nor a mix of "
                      "them (e.g. mujoco=3+pybullet=1)", param, ctx)
        return value


def engine_option(default, help: str = "physics engine plugin", multiple: bool = False,
                  dest: str = "engine", mix: bool = False):
    """``--engine`` with the installed engine plugins as its choices (shown in --help);
    ``multiple`` makes it repeatable, ``default`` then a tuple; ``mix`` also takes a mix
    of engines (training)."""
    kind = EngineOrMix() if mix else click.Choice(plugins.available("engines"))
    return click.option("--engine", dest, type=kind, default=default, show_default=True,
                        help=help, multiple=multiple)


def threads_option(what: str = "the physics"):
    return click.option("--threads", type=click.IntRange(0), default=0, show_default=True,
                        help=f"cores for {what}; 0 = all this process may use (torch gets "
                             "one thread: no OMP_NUM_THREADS needed)")


def runs_dir_option():
    return click.option("--runs-dir", default=None,
                        help="look run names up here first (then: $BRACHIA_RUNS, ./runs, the "
                             "checkout's runs/; the notebook's: --runs-dir lab/runs)")


def policy_option(dest: str = "policy", what: str = "checkpoint file, run directory, run name "
                  "or shipped policy name", **kwargs):
    """``--policy``, optional: without it the shipped default policy (brachia_cli/policy/runs.py's
    ``default_policy``) runs."""
    return click.option("--policy", dest, default=None,
                        help=f"{what}; default: the shipped default policy, policies/default/ "
                             "(made by `brachia ship RUN`)", **kwargs)
