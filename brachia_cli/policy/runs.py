"""The run layout, in one place: how a training run is written and how a policy is found.

A run directory, as ``brachia train`` writes it (``runs/<name>/``)::

    config.yaml          everything needed to reproduce the run
    metrics.jsonl        one line per iteration
    checkpoints/         model_<iteration>.pt and latest.pt (always the newest)
    events.out.tfevents.*
    results/             what eval, sim2sim and experiment write about this policy

The runs the lab notebook keeps (``lab/runs/``) use the older layout, ``latest.pt`` at the
run's root; both are read. A shipped policy is a run directory under ``policies/<name>/``
(its checkpoint inside, either layout), written by ``brachia ship RUN --name NAME``
(brachia_cli/release/ship.py says what else it holds); ``policies/default/`` is the default one,
used when a command is given no ``--policy``. ``$BRACHIA_POLICIES`` names another folder
of shipped policies instead of brachia's ``policies/`` (brachia_cli/resources.py: the
checkout's, or the installed package's copy; the tests ship into a temporary one).

``--policy`` is resolved in this order, the first match wins:

1. an existing checkpoint file, or a run directory (either layout);
2. a run name, under ``--runs-dir`` if given, then under each of ``$BRACHIA_RUNS``
   (``os.pathsep``-separated), ``./runs`` and the checkout's ``runs/``. The notebook's runs
   are looked at only when asked: ``--runs-dir lab/runs`` or ``BRACHIA_RUNS=lab/runs``;
3. a shipped policy name, ``policies/<name>/``.

No ``--policy`` at all means the shipped default, ``policies/default/``
(:func:`default_policy`), or one line saying that none is shipped and how to get one.

Results are written under the run (``results/``), or where ``--out`` says. The notebook's
runs and the shipped policies are part of the repository and never written to: their
results go to ``<runs dir>/<name>/`` (the first of ``--runs-dir``, ``$BRACHIA_RUNS`` and
``./runs`` that is neither) instead.
"""

from __future__ import annotations

import os
from pathlib import Path

from brachia_cli.errors import BrachiaError
from brachia_cli.resources import CHECKOUT, POLICIES_DIR, PROJECT_ROOT

RUNS_ENV = "BRACHIA_RUNS"
POLICIES_ENV = "BRACHIA_POLICIES"
CONFIG_FILE = "config.yaml"
METRICS_FILE = "metrics.jsonl"
#: the task rules a shipped policy runs under where they differ from its training's
#: (``brachia ship --lost-support-s``; brachia_cli/policy/load.py reads it)
RULES_FILE = "rules.yaml"
CHECKPOINT_DIR = "checkpoints"
LATEST = "latest.pt"
RESULTS_DIR = "results"
#: the runs the lab notebook keeps, committed with the repository (older layout: latest.pt
#: at the run root): never on the search path unless asked for, never written to
COMMITTED_RUNS = PROJECT_ROOT / "lab" / "runs"
DEFAULT_POLICY = "default"


# --------------------------------------------------------------------------- writing


def write_atomically(path: Path, write) -> None:
    """``write(tmp)`` to a temporary file beside ``path``, then rename it over ``path``:
    an interrupted write leaves the old file (or none), never a truncated one."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    os.replace(tmp, path)


def committed_copy(path: str | Path, committed_runs: Path | None = None) -> Path:
    """A checkpoint of a run under a runs dir (``runs/<name>/checkpoints/<file>``, say) as
    the run's committed copy, ``lab/runs/<name>/<file>`` (under ``committed_runs``, by
    default :data:`COMMITTED_RUNS`), where there is one: what a fresh clone has (``runs/``
    is not committed). Else ``path`` as it is."""
    path = Path(path)
    parts = path.parts
    if "runs" in parts[:-2]:
        at = len(parts) - 1 - parts[::-1].index("runs")
        committed = Path(committed_runs or COMMITTED_RUNS) / parts[at + 1] / parts[-1]
        if at + 2 < len(parts) and committed.is_file():
            return committed
    return path


def default_runs_dir(runs_dir: str | Path | None = None) -> Path:
    """Where new runs (and results of read-only runs) go: ``runs_dir`` if given, else the
    first entry of ``$BRACHIA_RUNS``, else ``./runs``."""
    if runs_dir:
        return Path(runs_dir)
    env = [p for p in os.environ.get(RUNS_ENV, "").split(os.pathsep) if p]
    return Path(env[0]) if env else Path("runs")


def checkpoint_dir(run: Path) -> Path:
    return Path(run) / CHECKPOINT_DIR


def latest_checkpoint(run: Path) -> Path:
    """Where training writes the newest checkpoint of ``run``."""
    return checkpoint_dir(run) / LATEST


def iteration_checkpoint(run: Path, iteration: int) -> Path:
    return checkpoint_dir(run) / f"model_{iteration}.pt"


# --------------------------------------------------------------------------- reading


def search_path(runs_dir: str | Path | None = None) -> list[Path]:
    """The folders a run name is looked up in, in order (see the module doc)."""
    first = [Path(runs_dir)] if runs_dir else []
    env = [Path(p) for p in os.environ.get(RUNS_ENV, "").split(os.pathsep) if p]
    folders, seen = [], set()
    checkout = [CHECKOUT / "runs"] if CHECKOUT else []
    for folder in [*first, *env, Path("runs"), *checkout]:
        key = folder.resolve()
        if key not in seen:
            seen.add(key)
            folders.append(folder)
    return folders


def checkpoint_in(run: Path) -> Path | None:
    """The newest checkpoint of a run directory in either layout, None if it has none."""
    for candidate in (latest_checkpoint(run), Path(run) / LATEST):
        if candidate.is_file():
            return candidate
    return None


def is_run_dir(path: Path) -> bool:
    path = Path(path)
    return path.is_dir() and any(
        (path / name).exists() for name in (CONFIG_FILE, METRICS_FILE, CHECKPOINT_DIR, LATEST)
    )


def _named_run(name: str, runs_dir: str | Path | None) -> Path | None:
    if Path(name).name != name:  # a path, not a name
        return None
    for folder in search_path(runs_dir):
        if is_run_dir(folder / name):
            return folder / name
    return None


def resolve_run(name_or_path: str | Path, runs_dir: str | Path | None = None) -> Path:
    """A run directory given as a path, or a run name looked up along :func:`search_path`."""
    path = Path(name_or_path)
    if path.is_dir():
        return path
    found = _named_run(str(name_or_path), runs_dir)
    if found is not None:
        return found
    looked = ", ".join(f"{folder}/" for folder in search_path(runs_dir))
    raise BrachiaError(f"run {str(name_or_path)!r}: no such run directory (looked at {path} "
                       f"and under {looked})")


def policies_dir() -> Path:
    """Where shipped policies live: ``$BRACHIA_POLICIES`` if set, else ``policies/``."""
    env = os.environ.get(POLICIES_ENV)
    return Path(env) if env else POLICIES_DIR


def shipped_policy(name: str) -> Path | None:
    """The checkpoint of the shipped policy ``name`` (``policies/<name>/``), if shipped."""
    if Path(name).name != name:
        return None
    folder = policies_dir() / name
    return checkpoint_in(folder) if folder.is_dir() else None


def default_policy() -> Path:
    """The checkpoint of the shipped default policy: what a command without ``--policy``
    runs."""
    found = shipped_policy(DEFAULT_POLICY)
    if found is None:
        raise BrachiaError(
            f"no --policy given, and no default policy is shipped ({policies_dir()}/"
            f"{DEFAULT_POLICY}/ holds no checkpoint): give --policy RUN, or ship a trained "
            f"run as the default with `brachia ship RUN`"
        )
    return found


def resolve_checkpoint(policy: str | Path | None, runs_dir: str | Path | None = None) -> Path:
    """The checkpoint file ``policy`` names (see the module doc for the order); None is the
    shipped default policy."""
    if policy is None:
        return default_policy()
    path = Path(policy)
    if path.is_file():
        return path
    name = str(policy)
    run = path if path.is_dir() else _named_run(name, runs_dir)
    if run is not None:
        found = checkpoint_in(run)
        if found is None:
            raise BrachiaError(f"run {run}: no checkpoint in it (looked for "
                               f"{CHECKPOINT_DIR}/{LATEST} and {LATEST})")
        return found
    found = shipped_policy(name)
    if found is not None:
        return found
    if name == DEFAULT_POLICY:
        raise BrachiaError(f"no policy {name!r}: brachia ships no default policy yet "
                           f"({policies_dir()}/{name}/ is missing); give a checkpoint file, "
                           "a run directory or a run name, or ship one with `brachia ship RUN`")
    looked = ", ".join(f"{folder}/" for folder in search_path(runs_dir))
    raise BrachiaError(
        f"no policy {name!r}: not a checkpoint file, a run directory, a run name under "
        f"{looked} or a shipped policy under {policies_dir()}/"
    )


def run_of_checkpoint(checkpoint: Path) -> Path:
    """The run directory a checkpoint belongs to (``run/checkpoints/x.pt`` or
    ``run/latest.pt``); a checkpoint outside any run belongs to its folder."""
    checkpoint = Path(checkpoint)
    folder = checkpoint.parent
    if folder.name == CHECKPOINT_DIR:
        return folder.parent
    return folder


def is_read_only(path: Path) -> bool:
    """Inside the notebook's runs or the shipped policies (never written to)."""
    resolved = Path(path).resolve()
    return any(resolved.is_relative_to(root.resolve()) for root in (COMMITTED_RUNS,
                                                                    POLICIES_DIR,
                                                                    policies_dir()))


def writable_run_dir(checkpoint: Path, runs_dir: str | Path | None = None) -> Path:
    """The folder that outputs about ``checkpoint``'s policy go to: its run, or for a
    notebook run or shipped policy a folder of the same name under the first of
    ``runs_dir``, ``$BRACHIA_RUNS`` and ``./runs`` that is not read-only (``--runs-dir
    lab/runs`` finds a notebook run, and its results still go elsewhere)."""
    run = run_of_checkpoint(checkpoint)
    if not is_read_only(run):
        return run
    env = [Path(p) for p in os.environ.get(RUNS_ENV, "").split(os.pathsep) if p]
    candidates = [Path(runs_dir)] if runs_dir else []
    for folder in [*candidates, *env]:
        if not is_read_only(folder):
            return folder / run.name
    return Path("runs") / run.name


def results_dir(checkpoint: Path, out: str | Path | None = None,
                runs_dir: str | Path | None = None) -> Path:
    """Where eval, sim2sim and experiment write: ``out`` if given, else the run's
    ``results/`` (see :func:`writable_run_dir`)."""
    if out:
        return Path(out)
    return writable_run_dir(checkpoint, runs_dir) / RESULTS_DIR
