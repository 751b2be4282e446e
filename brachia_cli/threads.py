"""How the cores are shared between the physics and the learner.

rsl-rl alternates two phases: collecting a rollout (physics plus a small policy forward
pass per step) and the PPO update (large matrix products, no physics). Measured on a
2-core machine (lab/bench.md): torch's worker threads contend with the physics
during collection — they spin after every tiny operation — while during the update the
physics is idle and torch can use every core. So the plan is: the physics gets the cores
while collecting (MuJoCo's rollout threads, or PyBullet worker processes), torch gets one
thread then and all of them for the update.
"""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass

from brachia_cli.errors import BrachiaError


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity, not the machine's count)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class ThreadPlan:
    physics_threads: int  # MuJoCo rollout threads (1 for engines without threads)
    workers: int  # engine worker processes (1 = the engine runs in this process)
    torch_collect: int  # torch threads while collecting a rollout
    torch_learn: int  # torch threads during the PPO update

    def to_dict(self) -> dict:
        return {"physics_threads": self.physics_threads, "workers": self.workers,
                "torch_collect": self.torch_collect, "torch_learn": self.torch_learn}


#: engines whose adapter runs its own threads inside one process (mjx: XLA's, on the CPU;
#: on a GPU one process drives it, and workers would each take the GPU)
THREADED_ENGINES = ("mujoco", "mjx")
#: fewest envs for which the default plan splits an unthreaded engine over workers
MIN_ENVS_FOR_WORKERS = 64


def plan_threads(engine: str, num_envs: int, threads: int = 0, workers: int = 0,
                 learn_threads: int = 0) -> ThreadPlan:
    """The default split of ``threads`` cores (0 = all this process may use).

    MuJoCo steps its envs on its own threads; PyBullet has none, so from
    ``MIN_ENVS_FOR_WORKERS`` envs on they are split over worker processes, one per core
    (``workers`` overrides; 1 keeps them in this process). Torch gets one thread while
    collecting and half the cores for the update (``learn_threads`` overrides): a
    multi-threaded update is faster on idle cores but several times slower when another
    process takes one of them (lab/bench.md), and this machine is shared.
    """
    if min(threads, workers, learn_threads) < 0:
        raise BrachiaError(f"threads {threads}, workers {workers}, learn threads "
                           f"{learn_threads}: none may be negative")
    cores = threads or available_cores()
    cores = max(1, min(cores, max(1, num_envs)))
    learn = learn_threads or max(1, cores // 2)
    if engine in THREADED_ENGINES:
        return ThreadPlan(physics_threads=cores, workers=max(1, workers),
                          torch_collect=1, torch_learn=learn)
    # a worker costs ~2 s to start and a round trip per step: worth it for many envs
    chosen = workers or (cores if num_envs >= MIN_ENVS_FOR_WORKERS else 1)
    return ThreadPlan(physics_threads=1, workers=max(1, min(chosen, num_envs)),
                      torch_collect=1, torch_learn=learn)


def plan_evaluation(engine: str, num_envs: int, threads: int = 0) -> ThreadPlan:
    """The plan for evaluation (eval, sim2sim, experiment: no PPO update), applied to torch
    now: the physics gets the cores, torch one thread (the policy's forward pass is tiny
    and torch's spinning threads would take the cores from the physics)."""
    import torch

    plan = plan_threads(engine, num_envs, threads)
    torch.set_num_threads(plan.torch_collect)
    return plan


@contextlib.contextmanager
def torch_threads(n: int):
    """Run the block with ``n`` torch threads, then put the previous count back."""
    import torch

    previous = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def split_update_threads(runner, plan: ThreadPlan) -> None:
    """Give an ``OnPolicyRunner``'s PPO update ``plan.torch_learn`` threads and its
    collection ``plan.torch_collect`` (set now)."""
    import torch

    torch.set_num_threads(plan.torch_collect)
    update = runner.alg.update

    def threaded_update(*args, **kwargs):
        with torch_threads(plan.torch_learn):
            return update(*args, **kwargs)

    runner.alg.update = threaded_update
