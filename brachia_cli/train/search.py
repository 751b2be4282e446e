"""``brachia search``: random search in a policy's weight neighbourhood, on the hardware
start.

Why: a fine-tune of the shipped policy on two CPU cores moves its weights as a random
walk (``lab/scripts/weight_drift.py``: the RMS change grows as updates^0.5, and two
checkpoints of one run have the cosine of a random walk's, sqrt(a/b)); and the policy's
flat400 figure differs from one point of its neighbourhood to the next more than PPO's
gradient moves it. So the neighbourhood is searched directly: candidate ``k`` is the
base policy with N(0, sigma^2) added to each of its actor's layer weights and biases
(torch seed ``k``; the observation normaliser and the action std as they are), each is
evaluated as ``brachia eval`` does on every seed of ``seeds`` (the hardware start, noise
off), and the best, the base included, is kept as ``checkpoints/latest.pt``.

"Best": more bars per trial over all the trials, then fewer trials with no bar, then
fewer falls (brachia_cli/train/start_eval.py's order). The best of many candidates is
flattered by the seeds it was chosen on: evaluate it on another ``--seed`` before
trusting the figure (the search prints the command).

A search is a run (``runs/<name>/``): ``config.yaml`` (the base's training config with
``run_name`` this search's and a ``search`` section: base checkpoint, sigma, candidates,
course, episodes, seconds, seeds, engine), ``search.jsonl`` (one line per evaluated
candidate, the base first), ``checkpoints/latest.pt`` (the best, a brachia checkpoint
whose ``infos.search`` says which candidate), and the base run's ``metrics.jsonl`` and
``git/`` (its training). ``brachia ship NAME`` ships it. Ctrl-C keeps every candidate
evaluated so far; ``--resume`` evaluates the rest (each is fixed by its seed).
"""

from __future__ import annotations

import copy
import json
import os
import shutil
import signal
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import torch
import yaml

from brachia_cli.course.resolve import resolve_course
from brachia_cli.errors import BrachiaError
from brachia_cli.policy import runs
from brachia_cli.train.start_eval import evaluate_policy, score

SEARCH_FILE = "search.jsonl"
CONFIRM_FILE = "confirm.json"
SEARCH_KEY = "search"


@dataclass(frozen=True)
class SearchConfig:
    base: str  # the checkpoint searched around, as given
    sigma: float = 1e-4
    candidates: int = 8
    course: str = "flat400"
    episodes: int = 30
    seconds: float = 60.0
    seeds: tuple[int, ...] = (0, 1)
    engine: str = "mujoco"
    #: seeds the best and the base are evaluated on again once the search is done, to
    #: see whether the best's lead holds on trials it was not chosen by (confirm.json)
    confirm_seeds: tuple[int, ...] = (2, 3)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["seeds"] = list(self.seeds)
        d["confirm_seeds"] = list(self.confirm_seeds)
        return d

    @classmethod
    def from_dict(cls, data: dict) -> SearchConfig:
        data = dict(data)
        data["seeds"] = tuple(data.get("seeds", (0, 1)))
        data["confirm_seeds"] = tuple(data.get("confirm_seeds", ()))
        for key in ("base_iteration", "base_run"):
            data.pop(key, None)
        return cls(**data)


def perturbed(policy, sigma: float, seed: int):
    """A copy of ``policy`` with N(0, sigma^2) added to each of its actor's layer weights
    and biases (``mlp.*``; not the normaliser, not the action std), torch seed ``seed``."""
    changed = copy.copy(policy)
    changed.actor = copy.deepcopy(policy.actor)
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for name, p in changed.actor.named_parameters():
            if name.startswith("mlp."):
                p.add_(torch.randn(p.shape, generator=generator) * sigma)
    return changed


def evaluate_candidate(policy, robot, cfg: SearchConfig, course) -> dict:
    """Every seed's trials of ``policy``; the combined figures and each seed's bars."""
    per_seed = [evaluate_policy(policy, robot, course, cfg.engine, cfg.episodes, cfg.seconds,
                                seed=seed) for seed in cfg.seeds]
    bars = [b for r in per_seed for b in r["bars_reached"]]
    return {"bars_reached_mean": sum(bars) / len(bars), "no_bar": sum(b == 0 for b in bars),
            "falls": sum(r["falls"] for r in per_seed),
            "per_seed": [{"seed": s, "bars_reached": r["bars_reached"],
                          "bars_reached_mean": r["bars_reached_mean"], "falls": r["falls"]}
                         for s, r in zip(cfg.seeds, per_seed, strict=True)]}


def confirm(cfg: SearchConfig, base, best: dict, robot, course) -> dict:
    """The best and the base on ``cfg.confirm_seeds``: does the best's lead hold on trials
    it was not chosen by? (The best of many is flattered by the seeds that chose it.)"""
    held_out = replace(cfg, seeds=cfg.confirm_seeds)
    base_result = evaluate_candidate(base, robot, held_out, course)
    if best["candidate"] < 0:
        best_result = base_result
    else:
        best_result = evaluate_candidate(perturbed(base, cfg.sigma, best["candidate"]),
                                         robot, held_out, course)
    return {"seeds": list(cfg.confirm_seeds), "candidate": best["candidate"],
            "best": best_result, "base": base_result,
            "holds": best["candidate"] < 0
            or best_result["bars_reached_mean"] > base_result["bars_reached_mean"]}


def _read_lines(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    rows = []
    text = path.read_text().splitlines()
    for n, line in enumerate(text, 1):
        if not line.strip():
            continue
        try:
            rows.append(json.loads(line))
        except ValueError as exc:
            if n == len(text):  # the last line, cut by a crash: the rest is still good
                break
            raise BrachiaError(f"{path}: line {n} is not JSON") from exc
    return rows


def _atomic_save(obj, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def _save_best(out: Path, base_ckpt: dict, policy, record: dict, config: dict) -> None:
    """The best candidate as a brachia checkpoint: the base's, its actor replaced."""
    saved = dict(base_ckpt)
    saved["actor_state_dict"] = policy.actor.state_dict()
    infos = dict(saved.get("infos") or {})
    infos["train_config"] = config
    infos[SEARCH_KEY] = {k: record[k] for k in ("candidate", "noise_seed", "sigma",
                                                "bars_reached_mean", "no_bar", "falls")}
    saved["infos"] = infos
    _atomic_save(saved, runs.latest_checkpoint(out))


def search(cfg: SearchConfig | None, run_name: str, runs_dir: str | Path,
           resume: bool = False, candidates: int | None = None, on_result=None) -> dict:
    """Run a search (``cfg``), or resume one (its saved config; ``candidates``, if given,
    its new count); returns {"run_dir", "best", "config", "evaluated", "interrupted"}.
    ``on_result(record, best)`` is called after each candidate."""
    from brachia_cli.evaluation.evaluate import check_start
    from brachia_cli.policy.load import load_checkpoint, load_policy
    from brachia_cli.robot.model import load_robot

    out = Path(runs_dir) / run_name
    lines = out / SEARCH_FILE
    if resume:
        if not (out / runs.CONFIG_FILE).is_file():
            raise BrachiaError(f"{out}: no search to resume (expected {out / runs.CONFIG_FILE})")
        saved = yaml.safe_load((out / runs.CONFIG_FILE).read_text()) or {}
        if SEARCH_KEY not in saved:
            raise BrachiaError(f"{out}: a training run, not a search")
        cfg = SearchConfig.from_dict(saved[SEARCH_KEY])
        if candidates is not None:
            cfg = replace(cfg, candidates=candidates)
    elif out.exists() and any(out.iterdir()):
        raise BrachiaError(f"{out} already exists; pick another --run-name or --resume it")
    if cfg.sigma <= 0 or cfg.candidates < 0 or cfg.episodes < 1 or not cfg.seeds:
        raise BrachiaError(f"search {cfg}: sigma > 0, candidates >= 0, episodes >= 1 and a "
                           "seed at least")
    if set(cfg.seeds) & set(cfg.confirm_seeds):
        raise BrachiaError(f"confirm seeds {list(cfg.confirm_seeds)} overlap the search's "
                           f"{list(cfg.seeds)}: the check needs trials the best was not "
                           "chosen by")
    robot = load_robot()
    course = resolve_course(cfg.course)
    check_start(robot, course)
    base_path = runs.resolve_checkpoint(cfg.base)
    base = load_policy(base_path, robot)
    base_ckpt = load_checkpoint(base_path)
    base_run = runs.run_of_checkpoint(base_path)
    config = copy.deepcopy(base.train_config)
    config["run_name"] = run_name
    config[SEARCH_KEY] = {**cfg.to_dict(), "base_iteration": base.iteration,
                          "base_run": base.train_config.get("run_name", base_run.name)}
    (out / runs.CHECKPOINT_DIR).mkdir(parents=True, exist_ok=True)
    tmp = out / (runs.CONFIG_FILE + ".tmp")  # on resume: the new candidate count
    tmp.write_text("# brachia search: the base's training config, this search's run_name "
                   "and the search (brachia_cli/train/search.py)\n"
                   + yaml.safe_dump(config, sort_keys=False))
    os.replace(tmp, out / runs.CONFIG_FILE)
    if not resume:
        for name in (runs.METRICS_FILE, "git"):
            src = base_run / name
            if src.is_file():
                shutil.copy2(src, out / name)
            elif src.is_dir():
                shutil.copytree(src, out / name)
    done = _read_lines(lines)
    if done:  # without a line a crash may have cut short, so that appending stays JSON
        tmp = out / (SEARCH_FILE + ".tmp")
        tmp.write_text("".join(json.dumps(r) + "\n" for r in done))
        os.replace(tmp, lines)
    best = max(done, key=score) if done else None
    evaluated = {r["candidate"] for r in done}
    todo = [-1] + list(range(cfg.candidates))  # -1: the base as it is
    interrupted, confirmed = False, None

    def stop(signum, frame):
        raise KeyboardInterrupt

    # SIGINT explicitly too: a job started in the background inherits SIGINT ignored, and
    # Ctrl-C (or kill -INT) must still stop it with what it evaluated kept
    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        with lines.open("a") as log:
            for k in todo:
                if k in evaluated:
                    continue
                policy = base if k < 0 else perturbed(base, cfg.sigma, k)
                record = {"candidate": k, "noise_seed": None if k < 0 else k,
                          "sigma": 0.0 if k < 0 else cfg.sigma,
                          **evaluate_candidate(policy, robot, cfg, course)}
                log.write(json.dumps(record) + "\n")
                log.flush()
                if best is None or score(record) > score(best):
                    best = record
                    _save_best(out, base_ckpt, policy, record, config)
                if on_result is not None:
                    on_result(record, best)
        if best is not None and not runs.latest_checkpoint(out).is_file():  # lost: redo it
            policy = base if best["candidate"] < 0 else perturbed(base, cfg.sigma,
                                                                  best["candidate"])
            _save_best(out, base_ckpt, policy, best, config)
        if best is not None and cfg.confirm_seeds:
            confirmed = confirm(cfg, base, best, robot, course)
            tmp = out / (CONFIRM_FILE + ".tmp")
            tmp.write_text(json.dumps(confirmed, indent=1) + "\n")
            os.replace(tmp, out / CONFIRM_FILE)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return {"run_dir": str(out), "best": best, "config": cfg, "confirm": confirmed,
            "evaluated": len(_read_lines(lines)), "interrupted": interrupted}
