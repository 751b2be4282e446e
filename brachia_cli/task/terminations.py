"""The termination manager: which terms end an episode, and how each end counts.

A term is a plugin ``func(env, **params) -> BoolTensor[num_envs]`` found through the
``brachia.terminations`` entry points (mjlab's and Isaac Lab's TerminationTermCfg shape),
listed as a :class:`~brachia_cli.task.config.TerminationTerm`. A term with ``time_out``
ends episodes as truncations (PPO bootstraps their value, and the ``termination`` reward
does not fire); the others end them as failures. A failure on a time-out's step is a
failure only.

The task config selects the terms (:func:`termination_terms`): a threshold that is off
leaves its term out. An episode's end counts under the first term of the list that ended
it, failures before time-outs; the manager logs the share of the ended episodes each term
ended as ``Episode_Termination/<name>``, and the task's older keys (``Episode/falls``,
``Episode/stalls``, ``Episode/overspeeds``, ``Episode/tilts``) beside them.
"""

from __future__ import annotations

import inspect

import torch

from brachia_cli import plugins
from brachia_cli.errors import BrachiaError
from brachia_cli.task.config import TaskConfig, TerminationTerm

#: deploy's rules in training (TaskConfig.overspeed_ratio, tilt_limit_deg) count from this
#: long after a reset (s): a reset pose kicks a joint past its limit in the first steps (90
#: of 145 overspeeds at an episode's step 0-4 with the shipped policy), which deploy,
#: starting still after a soft start, never has
RULE_SETTLE_S = 0.2

#: the task's log keys from before the manager, each the share of the ended episodes that
#: these terms ended (all three fall terms are a fall)
LEGACY_LOG = {
    "Episode/falls": ("fall", "no_contact", "non_finite"),
    "Episode/stalls": ("phase_timeout",),
    "Episode/overspeeds": ("overspeed",),
    "Episode/tilts": ("tilt",),
}


def termination_terms(cfg: TaskConfig, settle_s: float = RULE_SETTLE_S
                      ) -> tuple[TerminationTerm, ...]:
    """The terms ``cfg`` selects, in the order an end is counted: the falls, then the
    training-only rules whose thresholds are on (the reach's deadline, deploy's velocity
    and tilt rules, these from ``settle_s`` after a reset), the time-outs, and last
    ``cfg.terminations``. A name listed twice is a one-line error."""
    terms = [
        TerminationTerm("fall", {"drop_m": cfg.fall_drop}),
        TerminationTerm("no_contact", {"steps": cfg.no_contact_steps}),
        TerminationTerm("non_finite"),
    ]
    if cfg.phase_timeout_s > 0:
        terms.append(TerminationTerm("phase_timeout", {"timeout_s": cfg.phase_timeout_s},
                                     training_only=True))
    if cfg.overspeed_ratio > 0:
        terms.append(TerminationTerm("overspeed", {"ratio": cfg.overspeed_ratio,
                                                   "settle_s": settle_s},
                                     training_only=True))
    if cfg.tilt_limit_deg > 0:
        terms.append(TerminationTerm("tilt", {"limit_deg": cfg.tilt_limit_deg,
                                              "settle_s": settle_s}, training_only=True))
    terms += [TerminationTerm("time_out", time_out=True),
              TerminationTerm("course_done", time_out=True)]
    selected = {t.name for t in terms}
    for term in cfg.terminations:
        if term.name in selected:
            raise BrachiaError(f"task config: field 'terminations': term {term.name!r} is "
                               "already selected (by its task field, or listed twice)")
        selected.add(term.name)
        terms.append(term)
    return tuple(terms)


class TerminationManager:
    """Evaluates the terms each step; ORs them into the failure and time-out masks; logs
    the share of the ended episodes each term ended, and counts them."""

    def __init__(self, terms: tuple[TerminationTerm, ...], num_envs: int, device="cpu"):
        self.terms = tuple(terms)
        self.num_envs = num_envs
        self.device = device
        self.funcs = [_load(term) for term in self.terms]
        #: (N,) bool per term: the envs whose episode this term ended at the last step
        self.ended_by = {t.name: torch.zeros(num_envs, dtype=torch.bool, device=device)
                         for t in self.terms}
        #: per term: the episodes it ended (and that were reset) since the start
        self.counts = dict.fromkeys(self.ended_by, 0)
        names = set(self.ended_by)
        self.legacy = {key: tuple(n for n in group if n in names)
                       for key, group in LEGACY_LOG.items() if names & set(group)}

    @property
    def names(self) -> list[str]:
        return [t.name for t in self.terms]

    def compute(self, env) -> tuple[torch.Tensor, torch.Tensor]:
        """(terminated, time_out), each (N,) bool: the envs that failed this step, and
        those whose episode was cut off without failing."""
        terminated = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
        time_out = torch.zeros_like(terminated)
        truncations = []
        for term, func in zip(self.terms, self.funcs, strict=True):
            if term.training_only and not env.training:
                self.ended_by[term.name] = torch.zeros_like(terminated)
                continue
            done = _check(term, func(env, **term.params), self.num_envs)
            if term.time_out:
                truncations.append((term.name, done))
                continue
            self.ended_by[term.name] = done & ~terminated
            terminated = terminated | done
        for name, done in truncations:
            self.ended_by[name] = done & ~terminated & ~time_out
            time_out = time_out | self.ended_by[name]
        return terminated, time_out

    def ended(self, name: str) -> torch.Tensor:
        """(N,) the envs that term ``name`` ended at the last step; all False when the
        term is not in the list."""
        if name in self.ended_by:
            return self.ended_by[name]
        return torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)

    def reset(self, env_ids) -> dict[str, float]:
        """The share of the episodes of ``env_ids`` (ended at the last step) that each
        term ended, as ``Episode_Termination/<name>`` and the legacy keys."""
        if not len(env_ids):
            return {}
        out = {}
        for name, done in self.ended_by.items():
            ended = done[env_ids]
            out[f"Episode_Termination/{name}"] = float(ended.float().mean())
            self.counts[name] += int(ended.sum())
        for key, group in self.legacy.items():
            any_of = torch.stack([self.ended_by[n][env_ids] for n in group]).any(dim=0)
            out[key] = float(any_of.float().mean())
        return out


def _load(term: TerminationTerm):
    """The term's plugin, its params checked against its signature: one-line errors."""
    func = plugins.load("terminations", term.name)
    try:
        inspect.signature(func).bind(None, **term.params)
    except TypeError as exc:
        raise BrachiaError(f"termination term {term.name!r}: params {term.params!r} do not "
                           f"fit it ({exc})") from exc
    return func


def _check(term: TerminationTerm, done, num_envs: int) -> torch.Tensor:
    if (not isinstance(done, torch.Tensor) or done.dtype != torch.bool
            or tuple(done.shape) != (num_envs,)):
        got = (f"{done.dtype} {tuple(done.shape)}" if isinstance(done, torch.Tensor)
               else type(done).__name__)
        raise BrachiaError(f"termination term {term.name!r} returned {got}; a term returns "
                           f"a bool tensor of shape ({num_envs},)")
    return done
