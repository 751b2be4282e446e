"""Envs in several engines at once: ``mujoco=3+pybullet=1`` trains three quarters of the
envs in MuJoCo and a quarter in PyBullet, in one batch, one task, one curriculum.

A mixed engine is a :class:`~brachia_cli.engines.workers.WorkerEngine` whose worker
processes hold engines of different classes: one worker per part, its envs a contiguous
slice in the order the parts are named, sized by the parts' shares (each part at least
one env). The task sees one :class:`~brachia_cli.engines.base.Engine`: the same
observations, rewards, terminations and waypoints, whatever engine steps an env
(``engine_of`` says which). Every per-env operation (reset, friction, inertials, gains,
courses, contact softness) goes to the worker that holds the env, and an engine that
cannot do one (MJX's refusals, PyBullet's fixed bar sizes) says so for its envs.

Why: the policy then meets both engines' contact and joint dynamics in training, for a
policy that must hold in both. An engine trained in is
no longer a held-out sim-to-sim test, so a mixed run is judged on both engines and on
courses it never saw.
"""

from __future__ import annotations

import re

import numpy as np

from brachia_cli import plugins
from brachia_cli.errors import BrachiaError

#: one part of a mix: an engine plugin's name and, optionally, its share (a positive
#: whole number; 1 if not given)
_PART = re.compile(r"^([A-Za-z_][\w-]*)(?:=(\d+))?$")


def is_mix(name: str) -> bool:
    """Whether ``name`` names a mix of engines rather than one engine."""
    return "+" in name


def parse_mix(name: str) -> list[tuple[str, int]]:
    """``"mujoco=3+pybullet=1"`` -> ``[("mujoco", 3), ("pybullet", 1)]``; a one-line
    error naming the part that is not an engine plugin or not a share."""
    parts = []
    for text in name.split("+"):
        match = _PART.match(text.strip())
        if match is None or (match.group(2) is not None and int(match.group(2)) < 1):
            raise BrachiaError(f"engine mix {name!r}: {text!r} is not ENGINE or ENGINE=SHARE "
                               "(a whole number >= 1), e.g. mujoco=3+pybullet=1")
        parts.append((match.group(1), int(match.group(2) or 1)))
    names = [p[0] for p in parts]
    if len(parts) < 2 or len(set(names)) != len(names):
        raise BrachiaError(f"engine mix {name!r}: name two or more different engines")
    available = plugins.available("engines")
    for part, _ in parts:
        if part not in available:
            raise BrachiaError(f"engine mix {name!r}: unknown engine {part!r}; choices: "
                               f"{', '.join(available)}")
    return parts


def check_engine(name: str) -> None:
    """A one-line error unless ``name`` is an engine plugin's name or a mix of them."""
    if is_mix(name):
        parse_mix(name)
        return
    available = plugins.available("engines")
    if name not in available:
        raise BrachiaError(f"unknown engine {name!r}; choices: {', '.join(available)}, or a "
                           "mix of them (e.g. mujoco=3+pybullet=1)")


def mix_counts(parts: list[tuple[str, int]], num_envs: int) -> list[int]:
    """Each part's number of envs: in proportion to the shares (the largest remainders
    rounded up), each at least one; they sum to ``num_envs``."""
    if num_envs < len(parts):
        names = "+".join(p[0] for p in parts)
        raise BrachiaError(f"engine mix {names}: {num_envs} envs cannot give each of its "
                           f"{len(parts)} engines one")
    shares = np.array([s for _, s in parts], dtype=float)
    exact = num_envs * shares / shares.sum()
    counts = np.floor(exact).astype(int)
    order = np.argsort(-(exact - counts), kind="stable")
    for k in order[: num_envs - counts.sum()]:
        counts[k] += 1
    while (counts < 1).any():  # a tiny share still gets one env, from the largest part
        counts[int(np.argmax(counts))] -= 1
        counts[int(np.argmin(counts))] += 1
    return counts.tolist()


def engine_classes(parts: list[tuple[str, int]]) -> list[type]:
    return [plugins.load("engines", name) for name, _ in parts]
