"""The paper's experiments: its Sim-to-Sim trials (Sec. V-A) and the hardware course
(Sec. V-B), each one set of :func:`~brachia_cli.evaluation.evaluate.evaluate` trials with
the paper's trial count and length. ``brachia experiment NAME`` runs one;
``brachia experiment all`` runs every one and writes the paper table
(brachia_cli/analysis/paper_table.py)."""

from __future__ import annotations

from dataclasses import dataclass

from brachia_cli.course.resolve import resolve_course


@dataclass(frozen=True)
class Experiment:
    name: str
    course: str
    episodes: int  # the paper's trials
    seconds: float  # the time limit of each
    paper: str  # what the paper reports


#: the paper's simulator (MuJoCo) and the second one of its Sim-to-Sim transfer (PyBullet)
PAPER_ENGINES = ("mujoco", "pybullet")

#: in the paper's order
EXPERIMENTS = {e.name: e for e in (
    Experiment("flat400", "flat400", 10, 120.0, "10/10 trials traverse more than 30 bars"),
    Experiment("perturbed", "perturbed", 10, 120.0,
               "continuous progress, with re-grasps after misses"),
    Experiment("incline5", "incline5", 1, 150.0, "28/30 reaches succeed (93.3 %)"),
    Experiment("circular36", "circular36", 3, 150.0,
               "91/100 reaches succeed (91 %); >= 100 reaches over the trials"),
    Experiment("hw4", "hw4", 3, 30.0, "3/3 reaching phases complete, no fall"),
)}


def trials(name: str, episodes: int | None = None,
           seconds: float | None = None) -> tuple[int, float]:
    """The trial count and length ``name`` runs with: the paper's, unless given."""
    spec = EXPERIMENTS[name]
    return episodes or spec.episodes, seconds or spec.seconds


def run_experiment(name: str, policy, robot, engine: str = "mujoco", seed: int = 0,
                   episodes: int | None = None, seconds: float | None = None,
                   threads: int = 0, on_step=None) -> dict:
    """Run experiment ``name`` with a loaded ``policy``; its report, as ``evaluate``'s
    plus the experiment, the paper's result and ``as_paper`` (false where ``episodes`` or
    ``seconds`` changed the paper's trials). ``on_step``: see ``run_episodes``."""
    # here, not at the top: `brachia experiment --help` lists EXPERIMENTS without torch
    from brachia_cli.evaluation.evaluate import eval_engine_config, evaluate

    spec = EXPERIMENTS[name]
    n, length = trials(name, episodes, seconds)
    report = evaluate(policy, robot, resolve_course(spec.course), engine, n, length, seed,
                      engine_config=eval_engine_config(engine, n, threads), on_step=on_step)
    report.update({"experiment": name, "paper": spec.paper,
                   "as_paper": episodes is None and seconds is None,
                   "policy": str(policy.path), "policy_iteration": policy.iteration})
    return report
