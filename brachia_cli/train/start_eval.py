"""Evaluation of the hardware start during training, and the best checkpoint by it.

Every fine-tune of the shipped policy drifted off its start from the still hang: its
flat400 trials from the hardware start reached fewer bars, while the training curve
(random starts, randomised courses) stayed flat (lab/gap.md, section 3). With
``TrainConfig.eval_every`` the run evaluates its newest checkpoint as ``brachia eval``
would (the hardware start, noise off, the same thread plan), writes the result into that
iteration's ``metrics.jsonl`` line as ``start_eval``, and keeps the best checkpoint so
far as ``checkpoints/best.pt``, with ``best.json`` beside it saying which and why.

"Best": more bars per trial as deploy would run it (each trial's bars until the robot's
safety envelope would have stopped it: ``bars_before_stop_mean``), then fewer trials with
no bar, then fewer falls. A checkpoint whose trials deploy would stop early is not the
better one for the bars it made after the stop. A few
trials are a noisy measure and the best of many such draws flatters the checkpoint it
picks; confirm it with a longer ``brachia eval`` (and another seed) before shipping it.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from brachia_cli.course.resolve import resolve_course
from brachia_cli.threads import torch_threads

BEST_CHECKPOINT = "best.pt"
BEST_RECORD = "best.json"


def check_course(name: str) -> None:
    """Fail before training if ``name`` is not a course the robot can start on."""
    from brachia_cli.evaluation.evaluate import check_start
    from brachia_cli.robot.model import load_robot

    check_start(load_robot(), resolve_course(name))


def evaluate_checkpoint(path: Path, engine: str | list[str], course: str, episodes: int,
                        seconds: float, threads: int = 0, seed: int = 0) -> dict:
    """``episodes`` trials of ``seconds`` of checkpoint ``path`` on ``course`` from the
    hardware start, as ``brachia eval --policy PATH`` runs them; a short summary. Given
    several engines, each runs the trials and the summary is the worst engine's bars
    (``bars_reached_mean``: the least of their means) with the trials with no bar and the
    falls of all of them; ``engines`` holds each one's summary."""
    from brachia_cli.policy.load import load_policy
    from brachia_cli.robot.model import load_robot

    robot = load_robot()
    policy = load_policy(path, robot)
    engines = [engine] if isinstance(engine, str) else list(engine)
    trials_course = resolve_course(course)
    results = {name: evaluate_policy(policy, robot, trials_course, name, episodes, seconds,
                                     threads, seed) for name in engines}
    if len(results) == 1:
        return {"iteration": policy.iteration, "course": course, **results[engines[0]]}
    return {"iteration": policy.iteration, "course": course, **combined(results)}


def combined(results: dict[str, dict]) -> dict:
    """Several engines' summaries of the same trials as one: the worst engine's mean bars,
    the sums of the counts, and each engine's own summary under ``engines``."""
    first = next(iter(results.values()))
    return {"engine": "+".join(results), "episodes": first["episodes"],
            "seconds": first["seconds"], "seed": first["seed"],
            "bars_reached_mean": min(r["bars_reached_mean"] for r in results.values()),
            "bars_before_stop_mean": min(_before_stop(r) for r in results.values()),
            "bars_reached": [b for r in results.values() for b in r["bars_reached"]],
            **{key: sum(r.get(key, 0) for r in results.values())
               for key in ("no_bar", "falls", "overspeeds", "overspeeds_peak",
                           "envelope_stopped")},
            "engines": results}


def evaluate_policy(policy, robot, course, engine: str, episodes: int, seconds: float,
                    threads: int = 0, seed: int = 0) -> dict:
    """``episodes`` trials of ``policy`` on ``course`` (a Course) from the hardware start,
    with ``brachia eval``'s thread plan; torch's thread count is put back afterwards."""
    import torch

    from brachia_cli.evaluation.evaluate import eval_engine_config, evaluate

    with torch_threads(torch.get_num_threads()):  # the caller's count back afterwards
        config = eval_engine_config(engine, episodes, threads)  # sets torch's, as eval's
        report = evaluate(policy, robot, course, engine=engine, episodes=episodes,
                          seconds=seconds, seed=seed, engine_config=config)
    bars = [e["bars_reached"] for e in report["per_episode"]]
    total = report["total"]
    return {"engine": engine, "episodes": episodes, "seconds": seconds, "seed": seed,
            "bars_reached_mean": total["bars_reached_mean"],
            "bars_before_stop_mean": total["bars_before_stop_mean"],
            "envelope_stopped": total["envelope_stopped"],
            "bars_reached": bars, "no_bar": sum(b == 0 for b in bars),
            "falls": total["falls"],
            # trials in which a joint passed its motor's limit: at the policy steps, and at
            # the physics steps (deploy's velocity rule)
            "overspeeds": total["overspeeds"], "overspeeds_peak": total["overspeeds_peak"]}


def score(result: dict) -> tuple:
    """The order of "best": more bars per trial before the envelope's stop, fewer with no
    bar, fewer falls. A record written before the envelope counted (no
    ``bars_before_stop_mean``) scores by its bars."""
    bars = result.get("bars_before_stop_mean", result["bars_reached_mean"])
    return (bars, -result["no_bar"], -result["falls"])


def read_best(ckpt_dir: Path) -> dict | None:
    """The best evaluation so far (``best.json``), None if there is none or it is
    unreadable (then the next evaluation starts the record again)."""
    path = Path(ckpt_dir) / BEST_RECORD
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def keep_if_best(result: dict, checkpoint: Path, ckpt_dir: Path,
                 best: dict | None) -> dict:
    """Copy ``checkpoint`` to ``best.pt`` (and ``result`` to ``best.json``) if ``result``
    beats ``best``, atomically; returns the best evaluation after this one."""
    if best is not None and score(result) <= score(best):
        return best
    ckpt_dir = Path(ckpt_dir)
    tmp = ckpt_dir / (BEST_CHECKPOINT + ".tmp")
    shutil.copyfile(checkpoint, tmp)
    os.replace(tmp, ckpt_dir / BEST_CHECKPOINT)
    tmp = ckpt_dir / (BEST_RECORD + ".tmp")
    tmp.write_text(json.dumps(result, indent=2) + "\n")
    os.replace(tmp, ckpt_dir / BEST_RECORD)
    return result


def describe(result: dict, best: dict) -> str:
    """One progress line for an evaluation."""
    several = "engines" in result
    where = f" in {result['engine'].replace('+', ' and ')}" if several else ""
    worse = " (the worse engine's)" if several else ""
    return (f"iteration {result['iteration']}: {result['course']} {result['episodes']} x "
            f"{result['seconds']:g} s from the hardware start{where}: "
            f"{result['bars_reached_mean']:.2f} bars per trial{worse}, "
            f"{_before_stop(result):.2f} before the envelope's stop, {result['no_bar']} with "
            f"none, {result['falls']} falls (best: iteration {best['iteration']}, "
            f"{_before_stop(best):.2f})")


def _before_stop(result: dict) -> float:
    return result.get("bars_before_stop_mean", result["bars_reached_mean"])
