"""Options shared by several commands (parsing only)."""

from __future__ import annotations

import click

from brachia_cli import plugins


def engine_option(default, help: str = "physics engine plugin", multiple: bool = False,
                  dest: str = "engine"):
    """``--engine`` with the installed engine plugins as its choices (shown in --help);
    ``multiple`` makes it repeatable, ``default`` then a tuple."""
    return click.option("--engine", dest, type=click.Choice(plugins.available("engines")),
                        default=default, show_default=True, help=help, multiple=multiple)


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
