"""Staged WGRL training with rsl-rl's OnPolicyRunner: glue only.

``train(cfg)`` builds the task on an engine and trains its stages, with asymmetric
actor-critic (the critic also sees the privileged group): a recipe's
(brachia_cli/train/recipe.py), or without one the paper's two, stage 1 (WGRL-dominated
weights) then stage 2 (success and energy). A run lives in ``runs/<name>/`` (the layout is
brachia_cli/policy/runs.py's): ``config.yaml`` (everything needed to reproduce it, the
recipe and each stage's start included), ``metrics.jsonl`` (one line per iteration, naming
its stage), ``checkpoints/`` (atomically written; ``latest.pt`` is always the newest) and
tensorboard event files. Ctrl-C or SIGTERM saves and exits; ``--resume`` continues the
iteration count, stage, curriculum thresholds, optimiser and random state.

With ``distributed``, one process per GPU under torchrun runs rsl-rl's own multi-GPU path
(docs/multigpu.md): each rank steps its own ``num_envs`` worlds from its own seed, rsl-rl
broadcasts the parameters and all-reduces the gradients, and only rank 0 writes the run.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch
import yaml
from rich.console import Console

from brachia_cli import plugins
from brachia_cli.engines.mixed import is_mix, parse_mix
from brachia_cli.errors import BrachiaError, read_yaml
from brachia_cli.policy import runs
from brachia_cli.progress import report_progress
from brachia_cli.provenance import machine as bench_machine
from brachia_cli.provenance import versions as bench_versions
from brachia_cli.task.config import R_POS_VARIANTS, TaskConfig
from brachia_cli.task.observations import ACTOR_DIM, critic_dim
from brachia_cli.task.rewards import DEFAULT_REWARDS, load_reward_config, parse_reward_config
from brachia_cli.threads import plan_threads, split_update_threads
from brachia_cli.train import bounds
from brachia_cli.train.recipe import CARRY, PPO_FIELDS, Recipe, Stage, metric_value

CHECKPOINT_FORMAT = "brachia-checkpoint-1"


@dataclass(frozen=True)
class PPOConfig:
    num_steps_per_env: int = 24
    learning_rate: float = 1e-3
    num_learning_epochs: int = 5
    num_mini_batches: int = 4
    clip_param: float = 0.2
    gamma: float = 0.99
    lam: float = 0.95
    entropy_coef: float = 0.01
    value_loss_coef: float = 1.0
    desired_kl: float = 0.01
    max_grad_norm: float = 1.0
    schedule: str = "adaptive"
    actor_hidden: tuple[int, ...] = (256, 128, 64)
    critic_hidden: tuple[int, ...] = (256, 128, 64)
    #: initial action noise std (Legged Gym's 1.0); a saved config keeps its own value
    init_std: float = 1.0
    #: the bound loss's coefficient: the actor's mean pulled back inside the actions
    #: whose PD targets are the joint limits (brachia_cli/train/bounds.py). 0 = off (the
    #: share of means past their bounds is still logged, ``mean_beyond_limit``)
    bound_coef: float = 0.0
    #: how many of a joint's noise stds past its limit the bound loss starts (0: at the
    #: limit; brachia_cli/train/bounds.py, BoundLoss)
    bound_margin: float = 0.0


@dataclass(frozen=True)
class TrainConfig:
    reward: str = "wgrl-d"
    reward_config: str | None = None  # path; None = the bundled wgrl.yaml
    ablation: str | None = None  # subset of pos+prog+succ kept, for the paper's ablation
    engine: str = "pybullet"
    num_envs: int = 64
    #: total; None = both stages (4000 + 9000), or a recipe's stages. With a recipe, a
    #: cap: the run stops there, and a resume with a larger cap goes on
    iterations: int | None = None
    stage1_iterations: int | None = None  # None = from the reward config; not with a recipe
    seed: int = 0
    run_name: str = "wgrl-d"
    runs_dir: str = "runs"
    symmetry: bool = False
    save_interval: int = 50
    device: str = "cpu"  # as given: "cuda" becomes cuda:LOCAL_RANK on each rank
    #: one process per GPU under torchrun, each with num_envs envs (docs/multigpu.md)
    distributed: bool = False
    #: cores to use (0 = all this process may use) and engine worker processes (0 = the
    #: default plan): physics and the PPO update share them (brachia_cli/threads.py)
    threads: int = 0
    workers: int = 0
    learn_threads: int = 0  # torch threads in the PPO update; 0 = half the cores
    #: PyBullet envs per physics client; 0 = by the number of envs (envs_per_client; a
    #: client costs ~28 MiB; packed envs are isolated but not bit-identical to unpacked)
    envs_per_client: int = 0
    #: start each env at a random point of its first episode (rsl-rl's
    #: ``init_at_random_ep_len``, on in Legged Gym): without it all envs time out on the
    #: same step, every 1000 steps, and the curriculum's pass counts drop to zero together
    random_episode_start: bool = True
    #: a checkpoint to start from (fine-tuning): its actor, critic and observation
    #: normalisers, and its waypoint curriculum; a fresh optimiser, iterations from 0, and
    #: the action noise std capped at ``ppo.init_std`` (docs/wgrl.md, "Fine-tuning")
    init_from: str | None = None
    #: with ``init_from``, also continue its optimiser: Adam's moments and the learning
    #: rate its adaptive schedule had reached. A fresh Adam's first steps move every
    #: weight by the full learning rate whatever its gradient (m / sqrt(v) = +-1), and a
    #: fine-tune of the shipped policy so lost its start from the still hang in its
    #: first iteration (lab/scripts/start_fragility.py, lab/training.md). False:
    #: a fresh optimiser (configs saved before the field).
    init_optimizer: bool = False
    #: with ``init_from``, set the action noise std to ``ppo.init_std`` on every joint
    #: instead of capping it there (the shipped policies' learned std is 0.004-0.06).
    #: Measured once, at 0.05 on the default: it lost its start from the still hang
    #: (wgrl11-optstd-s0, lab/training.md). False: capped.
    reset_std: bool = False
    #: every this many iterations, evaluate the newest checkpoint from the hardware start
    #: as ``brachia eval`` does (``eval_episodes`` trials of ``eval_seconds`` on
    #: ``eval_course`` in this run's engine, seed 0), log it as ``start_eval`` and keep the
    #: best checkpoint as ``checkpoints/best.pt`` (brachia_cli/train/start_eval.py). Every
    #: fine-tune drifted off that start while training's own curve stayed flat, or fell
    #: later and less (lab/gap.md). 0 = off.
    eval_every: int = 0
    eval_course: str = "flat400"
    eval_episodes: int = 10
    eval_seconds: float = 30.0
    #: the engines the evaluation runs in (a recipe stage's keep_best); each runs the
    #: trials and the worst one's bars count. None: the run's engine
    eval_engines: list[str] | None = None
    ppo: PPOConfig = field(default_factory=PPOConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    #: a recipe run only: the run (a folder) whose stages this recipe begins with. The new
    #: run starts where that run ended the stages they share, from its checkpoint there
    #: (:func:`branch_point`); it then trains as a run of the whole recipe from scratch
    #: with the same settings would, and records where it branched
    branch_from: str | None = None
    #: the recipe the run trains, resolved (recipe.Recipe.to_dict: every stage's task and
    #: reward config written out); None: the paper's two stages over ``task`` and
    #: ``reward_config``. With a recipe, ``task``, ``ppo``'s stage settings and
    #: ``reward_config`` are those of the stage being trained (train.stage_config)
    recipe: dict | None = None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["ppo"]["actor_hidden"] = list(self.ppo.actor_hidden)
        d["ppo"]["critic_hidden"] = list(self.ppo.critic_hidden)
        return d

    @classmethod
    def from_dict(cls, data: dict) -> TrainConfig:
        data = dict(data)
        ppo = dict(data.pop("ppo", {}))
        for key in ("actor_hidden", "critic_hidden"):
            if key in ppo:
                ppo[key] = tuple(ppo[key])
        if data and "random_episode_start" not in data:
            data["random_episode_start"] = False  # configs saved before the field existed
        task = TaskConfig.from_dict(data.pop("task", {}))
        data.pop("rewards", None)
        data.pop("search", None)  # a search's record (brachia_cli/train/search.py), not training's
        data.pop("stages", None)  # where each stage started: the run's record, not a setting
        return cls(ppo=PPOConfig(**ppo), task=task, **data)


def run_dir(cfg: TrainConfig) -> Path:
    return Path(cfg.runs_dir) / cfg.run_name


@contextlib.contextmanager
def _signals_held():
    """Ctrl-C and SIGTERM wait while the block runs, and arrive as it ends: an iteration's
    checkpoint number and its metrics line then always agree.

    Blocking them in this thread is not enough: the kernel hands a signal sent to the
    process to any thread that does not block it (torch's and the engines' threads), and
    Python then runs the handler in the main thread, inside the block. So the handlers are
    also swapped for ones that note the signal, and a noted one is raised again once the
    block has ended and the handlers are back."""
    held = (signal.SIGINT, signal.SIGTERM)
    before = signal.pthread_sigmask(signal.SIG_BLOCK, set(held))
    noted: list[int] = []
    try:
        handlers = {s: signal.signal(s, lambda signum, frame: noted.append(signum))
                    for s in held}
    except ValueError:  # not the main thread: no Python handler runs here anyway
        handlers = {}
    try:
        yield
    finally:
        for sig, handler in handlers.items():
            if handler is not None:  # None: installed outside Python, left as it is
                signal.signal(sig, handler)
        signal.pthread_sigmask(signal.SIG_SETMASK, before)
        for sig in dict.fromkeys(noted):
            signal.raise_signal(sig)


def _atomic_torch_save(obj, path: Path) -> None:
    runs.write_atomically(path, lambda tmp: torch.save(obj, tmp))


def _atomic_text(path: Path, text: str) -> None:
    runs.write_atomically(path, lambda tmp: tmp.write_text(text))


#: the command that --distributed needs, shown when it is run without torchrun
TORCHRUN_COMMAND = ("torchrun --nproc_per_node=GPUS -m brachia_cli.cli train --distributed "
                    "--device cuda ...")
#: engines that step on the CPU: they get device "cpu" whatever the torch side uses
CPU_ENGINES = ("mujoco", "pybullet")


@dataclass(frozen=True)
class Ranks:
    """Where this process stands among torchrun's processes (one per GPU)."""

    rank: int = 0  # global; rank 0 writes the run
    local_rank: int = 0  # on this machine; picks the GPU, cuda:LOCAL_RANK
    world_size: int = 1

    @property
    def writes(self) -> bool:
        return self.rank == 0


def process_ranks() -> Ranks | None:
    """RANK, LOCAL_RANK and WORLD_SIZE as torchrun sets them (rsl-rl's OnPolicyRunner reads
    the same three); None when WORLD_SIZE is unset, i.e. not launched by torchrun."""
    if "WORLD_SIZE" not in os.environ:
        return None
    names = ("RANK", "LOCAL_RANK", "WORLD_SIZE")
    try:
        rank, local_rank, world_size = (int(os.environ.get(n, "0")) for n in names)
    except ValueError as exc:
        shown = ", ".join(f"{n}={os.environ.get(n)!r}" for n in names)
        raise BrachiaError(f"{shown}: torchrun's rank variables must be integers") from exc
    if not 0 <= rank < world_size or not 0 <= local_rank < world_size:
        raise BrachiaError(f"RANK={rank}, LOCAL_RANK={local_rank}, WORLD_SIZE={world_size}: "
                           "each rank must lie in 0..WORLD_SIZE-1")
    return Ranks(rank, local_rank, world_size)


def distributed_ranks(cfg: TrainConfig) -> Ranks:
    """This process's ranks; one process (rank 0 of 1) without ``distributed``."""
    ranks = process_ranks()
    if cfg.distributed and ranks is None:
        raise BrachiaError("--distributed: not launched by torchrun (WORLD_SIZE is not set); "
                           f"launch with: {TORCHRUN_COMMAND}")
    if not cfg.distributed:
        if ranks is not None and ranks.world_size > 1:  # rsl-rl would go multi-GPU anyway
            raise BrachiaError(f"WORLD_SIZE={ranks.world_size} (torchrun) without "
                               "--distributed: every process would write the same run; "
                               "add --distributed")
        return Ranks()
    return ranks


def rank_device(cfg: TrainConfig, ranks: Ranks) -> str:
    """The torch device of this rank: with ``distributed``, "cuda" becomes cuda:LOCAL_RANK
    (rsl-rl requires exactly that); "cpu" stays (gloo: the wiring, tested without a GPU)."""
    if not cfg.distributed or ranks.world_size == 1 or cfg.device == "cpu":
        return cfg.device  # one process: rsl-rl takes any device
    if cfg.device == "cuda":
        return f"cuda:{ranks.local_rank}"
    if cfg.device.startswith("cuda:"):
        raise BrachiaError(f"--device {cfg.device} with --distributed: each rank takes "
                           "cuda:LOCAL_RANK; give --device cuda (CUDA_VISIBLE_DEVICES picks "
                           "the GPUs)")
    raise BrachiaError(f"--device {cfg.device} with --distributed: give cuda (NCCL) or cpu "
                       "(gloo)")


def rank_seed(cfg: TrainConfig, ranks: Ranks) -> int:
    """Each rank its own seed, so its worlds (courses, starts, noise) differ from the
    others'; rank 0 keeps the run's own seed."""
    return cfg.seed + ranks.rank


def init_process_group(backend: str, ranks: Ranks) -> None:
    """Join torchrun's process group (MASTER_ADDR and MASTER_PORT come from torchrun)."""
    torch.distributed.init_process_group(backend=backend, rank=ranks.rank,
                                         world_size=ranks.world_size)


def _runner_class():
    """rsl-rl's OnPolicyRunner, its multi-process set-up extended to CPU ranks (gloo).

    rsl-rl's own ``_configure_multi_gpu`` insists on cuda:LOCAL_RANK and NCCL; on a GPU it
    runs unchanged. Everything after the set-up (parameter broadcast, gradient, KL and
    normaliser all-reduce, rank-0 logging) is rsl-rl's and works on either backend."""
    from rsl_rl.runners import OnPolicyRunner

    class Runner(OnPolicyRunner):
        def _configure_multi_gpu(self) -> None:
            ranks = process_ranks()
            if torch.distributed.is_initialized() and ranks is not None:
                # a later stage's runner: the group is the run's, joined already
                self.is_distributed = True
                self.gpu_world_size = ranks.world_size
                self.gpu_global_rank, self.gpu_local_rank = ranks.rank, ranks.local_rank
                self.cfg["multi_gpu"] = {"global_rank": ranks.rank,
                                         "local_rank": ranks.local_rank,
                                         "world_size": ranks.world_size}
                return
            if self.device != "cpu" or ranks is None or ranks.world_size == 1:
                super()._configure_multi_gpu()
                return
            self.is_distributed = True
            self.gpu_world_size = ranks.world_size
            self.gpu_global_rank, self.gpu_local_rank = ranks.rank, ranks.local_rank
            self.cfg["multi_gpu"] = {"global_rank": ranks.rank, "local_rank": ranks.local_rank,
                                     "world_size": ranks.world_size}
            init_process_group("gloo", ranks)

    return Runner


def eval_engines(engine: str) -> str | list[str]:
    """The engines a run's hardware-start evaluation runs in when none are given: the
    run's engine, or each engine of its mix."""
    return [name for name, _ in parse_mix(engine)] if is_mix(engine) else engine


def build_env(cfg: TrainConfig, robot=None, ranks: Ranks | None = None, rewards=None,
              seed: int | None = None):
    """The task on its engine for one rank (``ranks`` None: a single process);
    ``rewards``: a RewardConfig (default: ``cfg.reward_config``'s); ``seed``: the worlds'
    (default: the rank's, :func:`rank_seed`)."""
    from brachia_cli.engines.base import EngineConfig
    from brachia_cli.robot.model import load_robot
    from brachia_cli.task.env import BrachiationEnv

    robot = robot or load_robot()
    if rewards is None:
        rewards = load_reward_config(cfg.reward_config or DEFAULT_REWARDS, cfg.reward,
                                     cfg.ablation)
    ranks = ranks or Ranks()
    device = rank_device(cfg, ranks)
    task = replace(cfg.task, seed=rank_seed(cfg, ranks) if seed is None else seed)
    plan = thread_plan(cfg)
    engine_config = EngineConfig(threads=plan.physics_threads, workers=plan.workers,
                                 pybullet_envs_per_client=envs_per_client(cfg),
                                 device="cpu" if cfg.engine in CPU_ENGINES
                                 or is_mix(cfg.engine) else device)
    # the task's tensors stay on the CPU whatever the device: they are built from the
    # engines' numpy read-back (a GPU engine's included, one copy per policy step), and
    # rsl-rl moves observations, rewards and dones to the policy's device and the
    # actions back (OnPolicyRunner.learn)
    env = BrachiationEnv(robot, rewards, task, num_envs=cfg.num_envs, engine=cfg.engine,
                         engine_config=engine_config, device="cpu")
    return env, rewards


#: above this many envs, PyBullet envs share clients by default (256 take 7.5 GiB unpacked)
PACK_ABOVE_ENVS = 256


def envs_per_client(cfg: TrainConfig) -> int:
    """PyBullet envs per client: 1 up to 256 envs; then 16 (~2.3 MiB per env, ~5 % slower
    than 1); above 2048 envs 32 (~1.4 MiB, ~20 % slower), so 4096 fit in 8 GiB."""
    if cfg.envs_per_client:
        return cfg.envs_per_client
    if cfg.num_envs <= PACK_ABOVE_ENVS:
        return 1
    return 16 if cfg.num_envs <= 2048 else 32


def thread_plan(cfg: TrainConfig):
    return plan_threads(cfg.engine, cfg.num_envs, cfg.threads, cfg.workers, cfg.learn_threads)


def runner_config(cfg: TrainConfig) -> dict:
    p = cfg.ppo
    algorithm = {
        "class_name": "PPO", "num_learning_epochs": p.num_learning_epochs,
        "num_mini_batches": p.num_mini_batches, "clip_param": p.clip_param, "gamma": p.gamma,
        "lam": p.lam, "value_loss_coef": p.value_loss_coef, "entropy_coef": p.entropy_coef,
        "learning_rate": p.learning_rate, "max_grad_norm": p.max_grad_norm,
        "schedule": p.schedule, "desired_kl": p.desired_kl,
        "symmetry_cfg": None,
    }
    if cfg.symmetry:
        algorithm["symmetry_cfg"] = {
            "use_data_augmentation": True, "use_mirror_loss": False,
            "data_augmentation_func": "brachia_cli.train.symmetry:mirror_augmentation",
        }
    return {
        "num_steps_per_env": p.num_steps_per_env,
        "save_interval": cfg.save_interval,
        "obs_groups": {"actor": ["policy"], "critic": ["policy", "critic"]},
        "algorithm": algorithm,
        "actor": {"class_name": "MLPModel", "hidden_dims": list(p.actor_hidden),
                  "activation": "elu", "obs_normalization": True,
                  "distribution_cfg": {"class_name": "GaussianDistribution",
                                       "init_std": p.init_std}},
        "critic": {"class_name": "MLPModel", "hidden_dims": list(p.critic_hidden),
                   "activation": "elu", "obs_normalization": True},
        "logger": "tensorboard",
        "run_name": cfg.run_name,
    }


class _Interrupted(Exception):
    pass


def _load_latest(latest: Path) -> dict:
    try:
        loaded = torch.load(latest, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - any failure: not a checkpoint we can resume
        raise BrachiaError(f"{latest}: not a readable brachia checkpoint") from exc
    if not isinstance(loaded, dict) or loaded.get("format") != CHECKPOINT_FORMAT:
        raise BrachiaError(f"{latest}: not a brachia checkpoint")
    return loaded


def _as_float(value) -> float | None:
    return None if value is None else float(value)


def _as_list(value) -> list[float] | None:
    """The per-joint action std, as a list of floats: rsl-rl gives it for the last batch
    (B, J), every row the same (a state-independent std)."""
    if value is None:
        return None
    value = torch.as_tensor(value).detach().cpu()
    return [float(v) for v in value.reshape(-1, value.shape[-1])[0]]


def _episode_means(ep_extras: list[dict]) -> dict:
    """The ``Episode/*`` statistics of the episodes that ended this iteration (falls,
    bars reached, length, stalls, overspeeds), each the mean over the steps that logged
    it, as rsl-rl's tensorboard logger takes them; {} if none ended."""
    values: dict[str, list[float]] = {}
    for extras in ep_extras:
        for key, value in extras.items():
            if key.startswith("Episode/"):
                values.setdefault(key.removeprefix("Episode/"), []).append(float(value))
    return {key: float(np.mean(v)) for key, v in values.items()}


def _init_from(runner, env, cfg: TrainConfig) -> None:
    """Start ``runner`` and ``env`` from ``cfg.init_from``'s networks and curriculum, the
    action noise std capped at ``cfg.ppo.init_std`` (set to it with ``cfg.reset_std``);
    with ``cfg.init_optimizer`` its optimiser's state and learning rate too (with a
    fixed schedule, its state and this run's rate)."""
    source = Path(cfg.init_from)
    loaded = _load_latest(source)
    actor = dict(loaded["actor_state_dict"])
    for key in ("distribution.std_param", "std"):
        if key in actor:
            actor[key] = (torch.full_like(actor[key], cfg.ppo.init_std) if cfg.reset_std
                          else actor[key].clamp(max=cfg.ppo.init_std))
    try:
        runner.alg.load({**loaded, "actor_state_dict": actor},
                        {"actor": True, "critic": True, "optimizer": cfg.init_optimizer},
                        True)
    except (RuntimeError, ValueError) as exc:  # ValueError: the optimiser's parameters
        lines = str(exc).strip().splitlines()
        detail = (lines[1] if len(lines) > 1 else lines[0]).strip()
        raise BrachiaError(f"--init-from {source}: its networks do not fit this run's "
                           f"(observations, hidden layers): {detail}") from exc
    if cfg.init_optimizer and cfg.ppo.schedule == "fixed":  # this run's rate, not the
        # one the source's adaptive schedule had reached
        for group in runner.alg.optimizer.param_groups:
            group["lr"] = cfg.ppo.learning_rate
        runner.alg.learning_rate = cfg.ppo.learning_rate
    env.waypoints.load_state_dict(loaded["infos"]["env"]["waypoints"])  # its thresholds


# --------------------------------------------------------------------------- stages

#: the prefix of the observation normaliser's entries in an actor's or critic's state
NORMALIZER_PREFIX = "obs_normalizer."
#: PPOConfig's fields a recipe stage sets (the others are the run's)
STAGE_PPO_FIELDS = tuple(PPO_FIELDS.values())


def stage_plan(cfg: TrainConfig) -> tuple[list[Stage], int | None]:
    """The stages ``cfg`` trains and the run's cap on its iterations (None: none).

    With a recipe, its stages, capped at ``cfg.iterations`` if given. Without, the paper's
    two over ``cfg``'s task and reward file: stage 1 for ``stage1_iterations`` (default
    the reward file's), then stage 2, the file's second weight column, until
    ``iterations`` (default the reward file's two counts together), everything carried."""
    if cfg.recipe:
        return list(Recipe.from_dict(cfg.recipe).stages), cfg.iterations
    path = Path(cfg.reward_config or DEFAULT_REWARDS)
    rewards = load_reward_config(path, cfg.reward, cfg.ablation)
    raw = read_yaml(path, "reward config")
    stage1 = cfg.stage1_iterations if cfg.stage1_iterations is not None \
        else rewards.stage_iterations[0]
    total = cfg.iterations if cfg.iterations is not None else sum(rewards.stage_iterations)
    common = {"task": cfg.task, "rewards": raw, "rewards_path": str(path),
              "rewards_file": cfg.reward_config}
    return [Stage("stage1", reward_stage=1, iterations=stage1, **common),
            Stage("stage2", reward_stage=2, carry=CARRY, **common)], total


def stage_config(cfg: TrainConfig, stage: Stage) -> TrainConfig:
    """The run's config as stage ``stage`` trains: its task, reward file and PPO settings
    (a stage's PPO setting it does not give is PPOConfig's default). Without a recipe,
    ``cfg`` itself."""
    if not cfg.recipe:
        return cfg
    defaults = PPOConfig()
    ppo = replace(cfg.ppo, **{name: getattr(defaults, name) for name in STAGE_PPO_FIELDS})
    ppo = replace(ppo, **{PPO_FIELDS[key]: value for key, value in stage.ppo.items()})
    scfg = replace(cfg, task=stage.task, ppo=ppo, reward_config=stage.rewards_path,
                   stage1_iterations=None, engine=stage.engine or cfg.engine)
    if stage.keep_best is not None:  # the stage's own hardware-start evaluation
        best = stage.keep_best
        scfg = replace(scfg, eval_every=best["every"], eval_course=best["course"],
                       eval_episodes=best["episodes"], eval_seconds=best["seconds"],
                       eval_engines=best.get("engines"))
    return scfg


def stage_rewards(cfg: TrainConfig, stage: Stage):
    """The stage's RewardConfig, its r_pos variant and ablation the run's."""
    if cfg.reward not in R_POS_VARIANTS and cfg.reward not in plugins.available("rewards"):
        raise BrachiaError(f"unknown reward {cfg.reward!r}; choices: {', '.join(R_POS_VARIANTS)}")
    return parse_reward_config(stage.rewards, stage.rewards_path or "<recipe>", cfg.reward,
                               cfg.ablation)


def stage_seed(cfg: TrainConfig, ranks: Ranks, stages: list[Stage], index: int) -> int:
    """The seed a stage's worlds and fresh networks start from: the rank's own for the
    first stage and the stages that follow it in place, one drawn from (it, stage) for
    each stage built anew and those that follow it in place, so that a stage does not
    replay the first stage's courses and starts."""
    while index > 0 and in_place(cfg, stages[index - 1], stages[index]):
        index -= 1  # the environment of the stage that built it
    seed = rank_seed(cfg, ranks)
    if index == 0:
        return seed
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0]) & 0x7FFFFFFF


def in_place(cfg: TrainConfig, before: Stage, after: Stage) -> bool:
    """Whether stage ``after`` follows ``before`` by changing the reward weight column
    alone: the same task, reward file and PPO settings, everything carried. The running
    environment and PPO then go on across the boundary (the paper's stage 1 to 2, and
    runs without a recipe); otherwise the next stage is built anew from the boundary's
    checkpoint (:func:`_enter_stage`)."""
    first, then = stage_config(cfg, before), stage_config(cfg, after)
    return (before.task == after.task and before.rewards == after.rewards
            and first.ppo == then.ppo and first.engine == then.engine
            and set(after.carry) == set(CARRY) and not after.reset_std)


def new_progress(stages: list[Stage], start: int = 0) -> dict:
    """Where a fresh run stands: its first stage that trains at all (a stage of 0
    iterations, e.g. ``--stage1-iterations 0``, is passed over), from ``start``."""
    progress = {"index": 0, "starts": [start], "window": []}
    while progress["index"] < len(stages) - 1 and stage_ended(stages, progress, start - 1):
        advance(progress, start)
    return progress


def saved_progress(loaded: dict, stages: list[Stage]) -> dict:
    """Where the run of checkpoint ``loaded`` stood after its iteration: as the checkpoint
    records it, or for one saved before stages were recorded, from the fixed lengths."""
    saved = (loaded.get("infos") or {}).get("stages")
    if saved is not None:
        return {"index": int(saved["index"]), "starts": [int(s) for s in saved["starts"]],
                "window": [float(v) for v in saved["window"]]}
    last = int(loaded["iter"])
    progress = new_progress(stages)
    while progress["index"] < len(stages) - 1:
        length = stages[progress["index"]].iterations
        if length is None or progress["starts"][-1] + length > last:
            break
        advance(progress, progress["starts"][-1] + length)
    return progress


def stage_ended(stages: list[Stage], progress: dict, last: int) -> bool:
    """Whether the current stage ended with iteration ``last``: its iteration count, or
    its stop rule, or its cap reached. A pure function of the saved progress, so that a
    resumed run puts the boundary where an uninterrupted run has it."""
    stage = stages[progress["index"]]
    done = last + 1 - progress["starts"][-1]
    if stage.until is not None:
        return done >= stage.max_iterations or stage.until.holds(progress["window"])
    return stage.iterations is not None and done >= stage.iterations


def advance(progress: dict, start: int) -> None:
    """The next stage begins at iteration ``start``."""
    progress["index"] += 1
    progress["starts"].append(start)
    progress["window"] = []


def stages_record(stages: list[Stage], progress: dict) -> list[dict]:
    """config.yaml's ``stages``: each stage begun, where it started and from which
    checkpoint (the previous stage's last iteration; none for the first)."""
    return [{"stage": k + 1, "name": stages[k].name, "start_iteration": start,
             "start_checkpoint": (f"{runs.CHECKPOINT_DIR}/model_{start - 1}.pt"
                                  if start > 0 else None)}
            for k, start in enumerate(progress["starts"])]


def planned_iterations(stages: list[Stage], progress: dict, cap: int | None) -> int:
    """The run's length as now known: the stages ended so far as they ran, the rest at
    their most; at most the cap. An open last stage (no recipe) runs to the cap."""
    k = progress["index"]
    ran = progress["starts"][k]
    rest = [s.most_iterations for s in stages[k:]]
    bound = None if None in rest else ran + sum(rest)
    if cap is None:
        return bound
    return cap if bound is None else min(cap, bound)


def _carry(runner, env, boundary: dict, stage: Stage, cfg: TrainConfig) -> None:
    """Start stage ``stage`` (its runner and environment just built) from ``boundary``,
    the previous stage's last checkpoint, carrying what the stage names: the networks
    (with the action noise std capped at its ``init_std``, or set there with
    ``reset_std``), the observation normalisers, the optimiser (Adam's moments and the
    learning rate its schedule reached, unless the stage gives its own rate) and the
    waypoint curriculum. What it does not carry starts as a fresh run's."""
    carry = set(stage.carry)
    fresh = runner.alg.save()

    def picked(key: str) -> dict:
        state = dict(fresh[key])
        for name in state:
            normaliser = name.startswith(NORMALIZER_PREFIX)
            if ("normalizers" if normaliser else "networks") in carry:
                state[name] = boundary[key][name]
        return state

    actor = picked("actor_state_dict")
    if "networks" in carry and "init_std" in stage.ppo:
        for key in ("distribution.std_param", "std"):
            if key in actor:
                actor[key] = (torch.full_like(actor[key], cfg.ppo.init_std) if stage.reset_std
                              else actor[key].clamp(max=cfg.ppo.init_std))
    try:
        runner.alg.load({"actor_state_dict": actor, "critic_state_dict": picked(
            "critic_state_dict"), "optimizer_state_dict": boundary["optimizer_state_dict"]},
            {"actor": True, "critic": True, "optimizer": "optimizer" in carry}, True)
    except (KeyError, RuntimeError, ValueError) as exc:
        lines = str(exc).strip().splitlines() or [repr(exc)]
        raise BrachiaError(f"stage {stage.name}: the networks of the stage before do not fit "
                           f"this stage's (observations, hidden layers): {lines[-1].strip()}"
                           ) from exc
    if "optimizer" in carry and "learning_rate" in stage.ppo:
        for group in runner.alg.optimizer.param_groups:
            group["lr"] = cfg.ppo.learning_rate
        runner.alg.learning_rate = cfg.ppo.learning_rate
    if "curriculum" in carry:
        env.waypoints.load_state_dict(boundary["infos"]["env"]["waypoints"])


class _StageEnd(Exception):
    """Raised out of rsl-rl's loop when a stage ends and the next is built anew, or the
    last stage ends."""


#: the settings a branch must share with the run it branches from: they decide what the
#: shared stages trained (the recipe's stages are compared on their own)
BRANCH_SAME = ("reward", "ablation", "engine", "num_envs", "seed", "symmetry",
               "random_episode_start", "envs_per_client", "distributed")


def _stage_content(stage: Stage) -> dict:
    """What a stage trains: its record without the names and places of its files."""
    return {k: v for k, v in stage.to_dict().items()
            if k not in ("task_file", "rewards_file", "rewards_path")}


def _source_metrics(run: Path) -> list[str]:
    """The metrics lines of ``run`` (``metrics.jsonl``, or the notebook's gzipped copy)."""
    import gzip

    plain, packed = run / runs.METRICS_FILE, run / (runs.METRICS_FILE + ".gz")
    if plain.is_file():
        return plain.read_text().splitlines()
    if packed.is_file():
        with gzip.open(packed, "rt") as f:
            return f.read().splitlines()
    return []


def branch_point(cfg: TrainConfig, stages: list[Stage]) -> dict:
    """Where a run of ``cfg`` (a recipe, ``cfg.branch_from`` a run) starts: the run it
    branches from must have trained the same first stages with the same settings
    (:data:`BRANCH_SAME`) and have ended the last of them; the branch enters the next one
    from that run's checkpoint at the boundary, as a run of the whole recipe would.

    Returns ``loaded`` (that checkpoint), ``progress`` (the branch's, at the boundary),
    ``shared`` (how many stages), ``iteration`` (the boundary's) and ``source`` (the run),
    or raises a one-line BrachiaError naming what differs."""
    where = f"--branch-from {cfg.branch_from}"
    if not cfg.recipe:
        raise BrachiaError(f"{where}: a branch trains a recipe's later stages; give --recipe")
    source = runs.resolve_run(cfg.branch_from, cfg.runs_dir)
    try:
        data = yaml.safe_load((source / runs.CONFIG_FILE).read_text())
        theirs = TrainConfig.from_dict({k: v for k, v in data.items() if k != "resolved"})
    except (OSError, yaml.YAMLError, TypeError, AttributeError) as exc:
        raise BrachiaError(f"{where}: {source / runs.CONFIG_FILE} is not a brachia run's "
                           f"config ({exc})") from exc
    if not theirs.recipe:
        raise BrachiaError(f"{where}: that run did not train a recipe")
    for name in BRANCH_SAME:
        if getattr(theirs, name) != getattr(cfg, name):
            raise BrachiaError(f"{where}: that run trained with {name} "
                               f"{getattr(theirs, name)!r}, this run {getattr(cfg, name)!r}; "
                               "a branch goes on from the same settings")
    def run_ppo(c: TrainConfig) -> dict:  # what no stage sets: the networks, the bound loss
        return {k: v for k, v in asdict(c.ppo).items() if k not in STAGE_PPO_FIELDS}

    if run_ppo(cfg) != run_ppo(theirs):
        raise BrachiaError(f"{where}: that run trained with other PPO settings "
                           "(the bound loss, the networks)")
    their_stages = list(Recipe.from_dict(theirs.recipe).stages)
    shared = 0
    while (shared < min(len(stages), len(their_stages))
           and _stage_content(stages[shared]) == _stage_content(their_stages[shared])):
        shared += 1
    if shared == 0:
        raise BrachiaError(f"{where}: that run's first stage ({their_stages[0].name}) is "
                           f"not this recipe's ({stages[0].name}): they share no stage")
    latest = _load_latest(runs.latest_checkpoint(source))
    done = saved_progress(latest, their_stages)
    # the boundary after the last shared stage the source ended: its recorded start of
    # the next stage, or its latest checkpoint if it stopped right at that boundary
    while shared > 0:
        if done["index"] >= shared:
            boundary = done["starts"][shared] - 1
            path = runs.iteration_checkpoint(source, boundary)
            break
        if done["index"] == shared - 1 and stage_ended(their_stages, done, int(latest["iter"])):
            boundary, path = int(latest["iter"]), runs.latest_checkpoint(source)
            break
        shared -= 1
    else:
        raise BrachiaError(f"{where}: that run has not ended its stage 1 "
                           f"({their_stages[0].name}) yet: at iteration {latest['iter']}")
    if shared == len(stages):
        raise BrachiaError(f"{where}: this recipe's {len(stages)} stages are all stages "
                           "that run has trained: nothing is left to branch into")
    if in_place(cfg, stages[shared - 1], stages[shared]):
        raise BrachiaError(f"{where}: stage {shared + 1} ({stages[shared].name}) goes on in "
                           f"place from stage {shared} (the reward column alone changes), "
                           "and a checkpoint does not hold a running environment; branch "
                           "at a stage built anew")
    loaded = latest if path == runs.latest_checkpoint(source) else _load_latest(path)
    if int(loaded["iter"]) != boundary:
        raise BrachiaError(f"{where}: {path} holds iteration {loaded['iter']}, not the "
                           f"boundary {boundary}")
    progress = {"index": shared, "starts": list(done["starts"][:shared]) + [boundary + 1],
                "window": []}
    return {"loaded": loaded, "progress": progress, "shared": shared,
            "iteration": boundary, "source": source, "checkpoint": path,
            "metrics": [line for line in _source_metrics(source) if line.strip()
                        and json.loads(line).get("iteration", -1) <= boundary]}


def train(cfg: TrainConfig, resume: bool = False, console: Console | None = None,
          quiet: bool = False, log_every: int = 10) -> dict:
    """Run (or resume) a training run; returns a summary dict.

    The run trains its stages (:func:`stage_plan`) in one run folder. A stage that only
    changes the reward column goes on in place; any other is built anew (environment,
    runner) from the previous stage's last checkpoint, carrying what it names. Every
    metrics line names its stage; config.yaml records the recipe and where each stage
    started. A resumed run finds the stage, and its boundary, from its checkpoint.

    Progress: a rich line on a terminal; otherwise a plain line every ``log_every``
    iterations (and the first and last). With ``cfg.distributed`` every rank trains and
    only rank 0 writes (config, metrics, checkpoints, tensorboard) and shows progress.
    """
    ranks = distributed_ranks(cfg)
    device = rank_device(cfg, ranks)
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise BrachiaError(f"--device {cfg.device}: torch sees no CUDA device here "
                           f"(torch {torch.__version__})")
    writes = ranks.writes
    quiet = quiet or not writes
    console = console or Console()
    out = run_dir(cfg)
    ckpt_dir = runs.checkpoint_dir(out)
    latest = runs.latest_checkpoint(out)
    if resume:
        if not latest.exists():
            raise BrachiaError(f"{out}: no checkpoint to resume from (expected {latest})")
    elif writes and out.exists() and any(out.iterdir()):  # other ranks may see rank 0's
        raise BrachiaError(f"{out} already exists; pick another --run-name or --resume it")
    stages, cap = stage_plan(cfg)
    for stage in stages:  # a bad reward name or file: said before anything is built
        stage_rewards(cfg, stage)
    progress, mode, loaded = new_progress(stages), "fresh", None
    start_it = 0
    if resume:  # a finished run says so before the environment is built
        loaded = _load_latest(latest)
        last = int(loaded["iter"])
        start_it = last + 1
        progress = saved_progress(loaded, stages)
        ended = stage_ended(stages, progress, last)
        recipe_done = ended and progress["index"] == len(stages) - 1
        if recipe_done or (cap is not None and start_it >= cap):
            return {"run_dir": str(out), "rank": ranks.rank, "completed_iterations": start_it,
                    "total_iterations": start_it if recipe_done else cap,
                    "interrupted": False, "finished_before": True, "recipe_done": recipe_done,
                    "checkpoint": str(latest)}
        mode = "resume"
        if ended:  # stopped on a stage's last iteration: the next starts from it (one
            # that follows in place resumes as the running one would have gone on)
            k = progress["index"]
            advance(progress, start_it)
            mode = "resume" if in_place(cfg, stages[k], stages[k + 1]) else "enter"
    branch = None
    if not resume and cfg.branch_from:  # a new run from another run's stage boundary
        branch = branch_point(cfg, stages)
        loaded, progress, mode = branch["loaded"], branch["progress"], "enter"
        start_it = branch["iteration"] + 1
    evaluated_courses = {c.eval_course for c in (stage_config(cfg, st) for st in stages)
                         if c.eval_every}
    if writes and evaluated_courses:
        from brachia_cli.train import start_eval

        for course in sorted(evaluated_courses):
            start_eval.check_course(course)
    if writes:
        ckpt_dir.mkdir(parents=True, exist_ok=True)
    if writes and branch is not None:
        # the shared stages' record: their metrics lines, and the boundary's checkpoint
        # (the start of the stage this run enters, as its config.yaml names it)
        _atomic_text(out / runs.METRICS_FILE, "".join(x + "\n" for x in branch["metrics"]))
        _atomic_torch_save(loaded, runs.iteration_checkpoint(out, branch["iteration"]))

    # the stage being trained: its config, environment, runner and bound loss; "live"
    # while they can be saved (not while a stage is being built)
    now: dict = {"live": False}
    # "pending": the metrics line of the last completed iteration until it is written
    state = {"completed": start_it - 1, "start": time.time(),
             "saved": start_it - 1 if resume or branch else None, "best": None,
             "pending": None, "boundary": None, "recipe_done": False}
    total = planned_iterations(stages, progress, cap)
    # a branched run's record of where it came from (kept on its resumes too)
    branch_record = None
    if branch is not None:
        branch_record = {"from": str(branch["source"]), "stages": branch["shared"],
                         "iteration": branch["iteration"],
                         "checkpoint": str(branch["checkpoint"])}
    elif cfg.branch_from and (out / runs.CONFIG_FILE).is_file():
        kept = yaml.safe_load((out / runs.CONFIG_FILE).read_text()) or {}
        branch_record = (kept.get("resolved") or {}).get("branched")

    def write_config() -> None:
        if writes:
            now["record"]["stages"] = stages_record(stages, progress)
            _atomic_text(out / runs.CONFIG_FILE,
                         yaml.safe_dump(now["record"], sort_keys=False))

    def snapshot() -> dict:
        it, env = state["completed"], now["env"]
        saved = now["runner"].alg.save()
        saved.update({
            "format": CHECKPOINT_FORMAT, "iter": it,
            "infos": {"env": env.state_dict(), "torch_rng": torch.get_rng_state(),
                      "obs_layout": {"policy": ACTOR_DIM,
                                     "critic": critic_dim(now["cfg"].task.critic_waypoints)},
                      "joint_names": list(env.robot.joint_names),
                      "stages": {"index": progress["index"],
                                 "starts": list(progress["starts"]),
                                 "window": list(progress["window"])},
                      "train_config": now["record"]},
        })
        return saved

    def save() -> dict | None:
        if not now["live"]:  # a stage being built: its boundary is saved already
            return None
        saved = snapshot()
        if writes:  # every rank holds the same policy; rank 0 keeps it
            it = state["completed"]
            _atomic_torch_save(saved, runs.iteration_checkpoint(out, it))
            _atomic_torch_save(saved, latest)
            state["saved"] = it
        return saved

    def write_pending() -> None:
        """The last completed iteration's metrics line, and its value for the stage's
        stop rule, together (a stop cannot come between them)."""
        with _signals_held():
            record = state["pending"]
            if record is not None:
                if metrics_file is not None:
                    metrics_file.write(json.dumps(record) + "\n")
                    metrics_file.flush()
                rule = stages[progress["index"]].until
                value = None if rule is None else metric_value(record, rule.metric)
                if value is not None:
                    progress["window"] = (progress["window"] + [value])[-rule.over:]
            state["pending"] = None

    def evaluate_start(it: int) -> dict:
        """The hardware start's evaluation of iteration ``it`` (saved first)."""
        if state["saved"] != it:
            save()
        scfg = now["cfg"]  # the stage's settings (a recipe stage's keep_best)
        result = start_eval.evaluate_checkpoint(
            runs.iteration_checkpoint(out, it), scfg.eval_engines or eval_engines(scfg.engine),
            scfg.eval_course,
            scfg.eval_episodes, scfg.eval_seconds, threads=cfg.threads)
        state["best"] = start_eval.keep_if_best(result, runs.iteration_checkpoint(out, it),
                                                ckpt_dir, state["best"])
        if not quiet:
            console.print(start_eval.describe(result, state["best"]), highlight=False,
                          soft_wrap=True)
        return result

    def stage_done(it: int) -> bool:
        """Whether the stage ended with iteration ``it``; rank 0 decides for all (a stop
        rule reads each rank's own envs)."""
        ended = stage_ended(stages, progress, it)
        if torch.distributed.is_initialized() and stages[progress["index"]].until is not None:
            flag = torch.tensor([float(ended)])
            torch.distributed.broadcast(flag, src=0)
            ended = bool(flag.item())
        return ended

    def end_stage(it: int) -> None:
        """Stage ``progress.index`` ended with iteration ``it``: save its last checkpoint
        (the next stage's start), then go on in place, or leave rsl-rl's loop to build the
        next stage, or to finish."""
        state["boundary"] = save()  # again if saved: the stop rule's window is complete now
        k = progress["index"]
        if k == len(stages) - 1:
            state["recipe_done"] = True
            raise _StageEnd()
        if not in_place(cfg, stages[k], stages[k + 1]):
            raise _StageEnd()
        with _signals_held():
            advance(progress, it + 1)
            now["env"].set_stage(stages[k + 1].reward_stage)
            now["record"] = config_record(k + 1)
            write_config()
            now["stage_label"] = stage_label(k + 1)

    def stage_label(k: int) -> str:
        return str(stages[k].reward_stage) if not cfg.recipe else \
            f"{k + 1}/{len(stages)} {stages[k].name}"

    def config_record(k: int) -> dict:
        scfg, env = stage_config(cfg, stages[k]), now["env"]
        record = scfg.to_dict()
        record["rewards"] = stage_rewards(cfg, stages[k]).to_dict()
        record["resolved"] = {
            **({} if cfg.recipe else {"stage1_iterations": stages[0].iterations}),
            "total_iterations": planned_iterations(stages, progress, cap),
            # what the policy was trained with, checked again by sim2sim and deploy
            "policy_dt": env.dt, "decimation": env.engine.config.decimation,
            "kp": env.robot.kp.tolist(), "kd": env.robot.kd.tolist(),
            "torque_limit": env.robot.torque_limit.tolist(),
            "joint_names": list(env.robot.joint_names),
            "threads": thread_plan(cfg).to_dict(),  # how the cores were shared (a run
            # repeats under one plan; another can change the last bits: lab/gap.md, 5)
            "pybullet_envs_per_client": envs_per_client(cfg),
            "world_size": ranks.world_size,  # processes, each with num_envs envs
            # where it ran: the releases and the CPU step the same run to other numbers
            "versions": bench_versions(), "cpu": bench_machine()["cpu"],
        }
        record["stages"] = stages_record(stages, progress)
        if cfg.branch_from:  # the stages it shares came from that run
            record["resolved"]["branched"] = branch_record
        return record

    def open_stage(mode: str) -> None:
        """Build the current stage's environment and runner and start them: ``fresh``
        (the run's start, with ``init_from`` if given), ``resume`` (mid-stage, from the
        checkpoint) or ``enter`` (from the previous stage's last checkpoint)."""
        k = progress["index"]
        stage = stages[k]
        scfg = stage_config(cfg, stage)
        seed = stage_seed(cfg, ranks, stages, k)
        torch.manual_seed(seed)
        np.random.seed(seed)
        env, _ = build_env(scfg, ranks=ranks, rewards=stage_rewards(cfg, stage),
                           seed=seed)
        now.update(env=env, cfg=scfg)
        now["record"] = config_record(k)
        write_config()
        with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the networks
            # no log_dir off rank 0: rsl-rl's logger writes nothing there anyway
            runner = _runner_class()(env, runner_config(scfg),
                                     log_dir=str(out) if writes else None, device=device)
        split_update_threads(runner, thread_plan(scfg))
        now["bound"] = bounds.install(runner.alg.actor,
                                      *bounds.robot_action_bounds(env.robot, scfg.task),
                                      scfg.ppo.bound_coef, scfg.ppo.bound_margin)
        if mode == "fresh" and cfg.init_from:
            _init_from(runner, env, scfg)
        elif mode == "resume":
            runner.alg.load(loaded, None, True)
            env.load_state_dict(loaded["infos"]["env"])
            if writes:
                torch.set_rng_state(loaded["infos"]["torch_rng"])
            else:  # the checkpoint holds rank 0's streams: this rank draws its own again
                streams = np.random.SeedSequence([rank_seed(cfg, ranks), start_it])
                torch.manual_seed(int(streams.generate_state(1)[0]))
                env.rng = np.random.default_rng(streams)
        elif mode == "enter":
            _carry(runner, env, state["boundary"] if state["boundary"] is not None
                   else loaded, stage, scfg)
        env.set_stage(stage.reward_stage)
        runner.current_learning_iteration = state["completed"] + 1
        if "writer" in now:  # one tensorboard log (and one code state) for the run
            runner.logger.writer = now["writer"]
        runner.logger.log = log
        runner.logger.init_logging_writer = lambda: init_once(runner)
        runner.save = lambda path, infos=None: None  # brachia saves (atomically) itself
        now.update(runner=runner, live=True, stage_label=stage_label(k))

    def close_stage() -> None:
        now["live"] = False
        if now.get("runner") is not None and now["runner"].logger.writer is not None:
            now["writer"] = now["runner"].logger.writer
        if now.get("env") is not None:
            now["env"].close()
        now["env"] = now["runner"] = None

    def init_once(runner):
        if runner.logger.writer is None:
            with contextlib.redirect_stdout(io.StringIO()):
                type(runner.logger).init_logging_writer(runner.logger)

    def log(it, start_it, total_it, collect_time, learn_time, **kwargs):
        with _signals_held():  # the iteration is complete once its line is pending
            record = make_record(it, start_it, total_it, collect_time, learn_time, **kwargs)
            state["completed"], state["pending"] = it, record
        every = now["cfg"].eval_every
        evaluated = writes and every and (it + 1) % every == 0
        try:
            if evaluated:
                record["start_eval"] = evaluate_start(it)
        finally:  # a stop during the evaluation still logs the iteration it trained
            write_pending()
        sps, bars_now = record["samples_per_s"], record["bars_reached"]
        rates = record["waypoint_pass_rate"]
        reward = record["mean_reward"]
        reporter.update(it + 1, {
            "stage": now["stage_label"], "samples/s": f"{sps:.0f}",
            "reward": "-" if reward is None else f"{reward:.2f}",
            "bars": f"{bars_now:.2f}",
            "pass w1-w5": " ".join(f"{r:.2f}" for r in rates),
        })
        if stage_done(it):
            end_stage(it)
            return
        # not twice; but again after an evaluation, whose save came before the line
        if evaluated or ((it + 1) % cfg.save_interval == 0 and state["saved"] != it):
            save()

    def make_record(it, start_it, total_it, collect_time, learn_time, **kwargs) -> dict:
        runner, env = now["runner"], now["env"]
        episode = _episode_means(runner.logger.ep_extras)  # rsl-rl's log clears them
        with contextlib.redirect_stdout(io.StringIO()):
            type(runner.logger).log(runner.logger, it=it, start_it=start_it,
                                    total_it=total_it, collect_time=collect_time,
                                    learn_time=learn_time, **kwargs)
        # over all ranks (as rsl-rl counts); the other numbers are rank 0's envs
        sps = (cfg.num_envs * ranks.world_size * cfg.ppo.num_steps_per_env
               / max(collect_time + learn_time, 1e-9))
        k = progress["index"]
        record = {
            # the reward weight column, and the stage of the run (1-based) and its name
            "iteration": it, "stage": env.reward_manager.stage, "stage_index": k + 1,
            "stage_name": stages[k].name, "bars_reached": float(env.bars_reached.mean()),
            "waypoint_pass_rate": env.waypoints.pass_rate().tolist(),  # over the last
            # decided phases; and the share of envs past each waypoint, now
            "waypoint_pass_rate_now": env.waypoints.instant_pass_rate().tolist(),
            "waypoint_threshold": env.waypoints.threshold.tolist(),
            "mean_reward": (float(np.mean(runner.logger.rewbuffer))
                            if runner.logger.rewbuffer else None),
            "mean_episode_length": (float(np.mean(runner.logger.lenbuffer))
                                    if runner.logger.lenbuffer else None),
            "samples_per_s": sps, "wall_s": time.time() - state["start"],
            # PPO's step size after this update (the adaptive schedule moves it) and the
            # action noise std of each joint: a fine-tune's learning is read from them
            "learning_rate": _as_float(kwargs.get("learning_rate")),
            "action_std": _as_list(kwargs.get("action_std")),
            # per joint, the share of the update's mean actions whose PD target lies past
            # a joint limit: exploration there changes nothing (brachia_cli/train/bounds.py)
            "mean_beyond_limit": now["bound"].beyond(),
            # the episodes that ended this iteration, as tensorboard's Episode/* scalars
            "episode": episode,
        }
        if getattr(env, "course_curriculum", None) is not None:  # the courses' levels
            record.update(env.course_curriculum.record())
        return record

    if writes and evaluated_courses:
        from brachia_cli.train import start_eval

        state["best"] = start_eval.read_best(ckpt_dir)
    metrics_file = (out / runs.METRICS_FILE).open("a") if writes else None
    progress_bar = report_progress(console, cfg.run_name, total, unit="it",
                                   completed=start_it, every=log_every, quiet=quiet)

    def on_sigterm(signum, frame):
        raise _Interrupted()

    # SIGINT too, explicitly: a job started in the background inherits SIGINT ignored,
    # and Ctrl-C (or kill -INT) must still save and stop it
    previous = {s: signal.signal(s, on_sigterm) for s in (signal.SIGTERM, signal.SIGINT)}
    interrupted = False
    try:
        with progress_bar as reporter:
            while True:
                open_stage(mode)
                first = state["completed"] + 1
                remaining = planned_iterations(stages, progress, cap) - first
                try:
                    if remaining > 0:
                        now["runner"].learn(remaining,
                                            init_at_random_ep_len=cfg.random_episode_start)
                    break  # the cap
                except _StageEnd:
                    if state["recipe_done"] or (cap is not None
                                                and state["completed"] + 1 >= cap):
                        break
                with _signals_held():  # the next stage begins after the boundary
                    close_stage()
                    advance(progress, state["completed"] + 1)
                mode = "enter"
    except (KeyboardInterrupt, _Interrupted):
        interrupted = True
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        write_pending()  # a stop right as an iteration completed: its line first
        if state["completed"] >= 0:  # nothing to save before the first iteration
            save()
        if metrics_file is not None:
            metrics_file.close()
        writer = now["runner"].logger.writer if now.get("runner") is not None \
            else now.get("writer")
        if writer is not None:
            writer.flush()
        if now.get("env") is not None:
            now["env"].close()
        if torch.distributed.is_initialized():
            torch.distributed.destroy_process_group()
    done = state["completed"] + 1
    summary = {"run_dir": str(out), "rank": ranks.rank,
               "completed_iterations": done,
               "total_iterations": done if state["recipe_done"]
               else planned_iterations(stages, progress, cap),
               "interrupted": interrupted,
               # the one rank 0 saved: rank 0 saves whenever an iteration was completed
               "checkpoint": str(latest) if state["completed"] >= 0 else None,
               # the best hardware-start evaluation (eval_every), None without one
               "best": state["best"],
               "stage": (f"stage {progress['index'] + 1}/{len(stages)} "
                         f"{stages[progress['index']].name}") if cfg.recipe else None}
    return summary
