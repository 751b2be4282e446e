"""Reward configuration (a YAML file) and the reward manager.

A term is a plugin ``func(env, **params) -> Tensor[num_envs]`` found through the
``brachia.rewards`` entry points (Isaac Lab's RewardTermCfg shape). The manager
multiplies each by its stage weight and dt, skips zero weights, and keeps per-term
episode sums for logging. With ``only_positive_rewards`` (Legged Gym's option of the same
name) the sum of every term but ``termination`` is clipped at 0 before the termination
term is added.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import torch

from brachia_cli import plugins
from brachia_cli.errors import BrachiaError, read_yaml
from brachia_cli.task.config import R_POS_VARIANTS

DEFAULT_REWARDS = Path(__file__).resolve().parent / "configs" / "wgrl.yaml"
#: the three WGRL terms of Eq. (1), for the paper's on/off ablation
WGRL_TERMS = {"pos": "wgrl_position", "prog": "wgrl_progress", "succ": "wgrl_success"}
#: the plugin whose term is left out of the ``only_positive_rewards`` clip
TERMINATION_PLUGIN = "termination"


@dataclass(frozen=True)
class TermConfig:
    name: str
    plugin: str
    weights: tuple[float, float]  # stage 1, stage 2
    params: dict = field(default_factory=dict)
    #: the weight is per second (multiplied by dt, Legged Gym) or, when False, per
    #: event: a term that fires once, like the failure penalty, counts in full
    per_second: bool = True


@dataclass(frozen=True)
class RewardConfig:
    terms: tuple[TermConfig, ...]
    stage_iterations: tuple[int, int] = (4000, 9000)
    source: str = "<memory>"
    #: clip the step's sum of all terms but termination at 0 (Legged Gym); files
    #: without the key: False
    only_positive_rewards: bool = False

    def to_dict(self) -> dict:
        return {
            "format": "brachia-rewards",
            "version": 1,
            "stage_iterations": list(self.stage_iterations),
            "only_positive_rewards": self.only_positive_rewards,
            "terms": {t.name: {"weight": list(t.weights), "plugin": t.plugin,
                               **({"params": t.params} if t.params else {}),
                               **({} if t.per_second else {"per_second": False})}
                      for t in self.terms},
        }


def load_reward_config(path: str | Path = DEFAULT_REWARDS, reward: str = "wgrl-d",
                       ablation: str | None = None) -> RewardConfig:
    """Read and validate a reward file; ``reward`` fills "{reward}"; ``ablation`` keeps
    only the listed WGRL terms (e.g. "pos+succ", or "none")."""
    path = Path(path)
    if reward not in R_POS_VARIANTS and reward not in plugins.available("rewards"):
        raise BrachiaError(
            f"unknown reward {reward!r}; choices: {', '.join(R_POS_VARIANTS)}"
        )
    data = read_yaml(path, "reward config")
    return parse_reward_config(data, str(path), reward, ablation)


def parse_reward_config(data, source: str, reward: str = "wgrl-d",
                        ablation: str | None = None) -> RewardConfig:
    def fail(msg):
        raise BrachiaError(f"{source}: {msg}")

    if not isinstance(data, dict) or data.get("format") != "brachia-rewards":
        fail("not a brachia reward config (expected 'format: brachia-rewards')")
    if data.get("version") != 1:
        fail(f"field 'version': {data.get('version')!r} is not supported (supported: 1)")
    stages = data.get("stage_iterations", [4000, 9000])
    if (not isinstance(stages, list) or len(stages) != 2
            or not all(isinstance(s, int) and s >= 0 for s in stages)):
        fail("field 'stage_iterations': must be two non-negative integers")
    only_positive = data.get("only_positive_rewards", False)
    if not isinstance(only_positive, bool):
        fail(f"field 'only_positive_rewards': must be true or false, got {only_positive!r}")
    raw_terms = data.get("terms")
    if not isinstance(raw_terms, dict) or not raw_terms:
        fail("field 'terms': must be a non-empty mapping of term name -> {weight: [w1, w2]}")
    keep = _ablation_terms(ablation)
    available = set(plugins.available("rewards"))
    terms = []
    for name, spec in raw_terms.items():
        where = f"term {name!r}"
        if not isinstance(spec, dict):
            fail(f"{where}: must be a mapping with 'weight'")
        unknown = set(spec) - {"weight", "plugin", "params", "per_second"}
        if unknown:
            fail(f"{where}: unknown field(s) {', '.join(sorted(unknown))}")
        weight = spec.get("weight")
        if (not isinstance(weight, list) or len(weight) != 2
                or not all(isinstance(w, (int, float)) and not isinstance(w, bool)
                           and math.isfinite(w) for w in weight)):
            fail(f"{where}: field 'weight': must be [stage1, stage2] finite numbers, "
                 f"got {weight!r}")
        plugin = str(spec.get("plugin", name)).replace("{reward}", reward)
        if plugin not in available:
            fail(f"{where}: no reward plugin {plugin!r}; available: {', '.join(sorted(available))}")
        params = spec.get("params", {}) or {}
        if not isinstance(params, dict):
            fail(f"{where}: field 'params': must be a mapping")
        per_second = spec.get("per_second", True)
        if not isinstance(per_second, bool):
            fail(f"{where}: field 'per_second': must be true or false, got {per_second!r}")
        if keep is not None and name in WGRL_TERMS.values() and name not in keep:
            weight = [0.0, 0.0]
        terms.append(TermConfig(name, plugin, (float(weight[0]), float(weight[1])), params,
                                per_second))
    return RewardConfig(tuple(terms), (int(stages[0]), int(stages[1])), source,
                        only_positive_rewards=only_positive)


def _ablation_terms(ablation: str | None) -> set[str] | None:
    if ablation in (None, "", "all"):
        return None
    if ablation == "none":
        return set()
    parts = ablation.split("+")
    bad = [p for p in parts if p not in WGRL_TERMS]
    if bad:
        raise BrachiaError(
            f"unknown ablation part(s) {', '.join(bad)!r}; use a '+'-joined subset of "
            f"{', '.join(WGRL_TERMS)}, or 'all' or 'none'"
        )
    return {WGRL_TERMS[p] for p in parts}


class RewardManager:
    """Sums weighted terms; per-term episode sums for logging."""

    def __init__(self, config: RewardConfig, dt: float, num_envs: int, device="cpu"):
        self.config = config
        self.dt = dt
        self.stage = 1
        self.terms = [(t, plugins.load("rewards", t.plugin)) for t in config.terms]
        self.episode_sums = {t.name: torch.zeros(num_envs, device=device) for t in config.terms}

    def weight(self, term: TermConfig) -> float:
        return term.weights[self.stage - 1]

    def compute(self, env) -> torch.Tensor:
        total = torch.zeros(env.num_envs, device=env.device)
        ending = torch.zeros(env.num_envs, device=env.device)  # the termination term
        for term, func in self.terms:
            w = self.weight(term)
            if w == 0.0:
                continue
            value = func(env, **term.params) * (w * self.dt if term.per_second else w)
            self.episode_sums[term.name] += value
            if term.plugin == TERMINATION_PLUGIN:
                ending += value
            else:
                total += value
        if self.config.only_positive_rewards:
            # Legged Gym: a negative step is clipped, so ending the episode early cannot
            # beat carrying on; the failure penalty itself still counts in full
            total = total.clamp(min=0.0)
        return total + ending

    def reset(self, env_ids) -> dict[str, float]:
        """Mean episode sums of the finished envs (per second of episode is not used)."""
        out = {}
        for name, sums in self.episode_sums.items():
            out[f"Episode_Reward/{name}"] = float(sums[env_ids].mean()) if len(env_ids) else 0.0
            sums[env_ids] = 0.0
        return out
