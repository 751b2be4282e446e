"""``brachia bench``: how fast each engine steps, runs the task and trains, on this machine.

For each case (engine, number of envs, workers/threads) three rates are measured, in
one fresh process per case so that peak memory and thread pools are the case's own:

- ``bare``: the engine alone on the training courses — every env hanging, targets held,
  ``Engine.step`` (PD, physics, state read-back) and nothing of the task. The ceiling.
- ``task``: ``BrachiationEnv.step`` with uniform random actions: the bare step plus
  observations, waypoints, terminations, rewards and resets.
- ``train``: rsl-rl's ``OnPolicyRunner`` iterations (rollout of 24 steps with policy
  inference and storage, then the PPO update), samples/s as ``brachia train`` reports.

Every rate is env-steps (samples) per wall-clock second over all envs. A time breakdown
per section of the step comes from :mod:`brachia_cli.timing`.
"""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from brachia_cli.errors import BrachiaError
from brachia_cli.threads import plan_threads, split_update_threads
from brachia_cli.timing import Stopwatch

#: sections of one step, in the order the tables list them
SECTIONS = ("pd", "physics", "read_back", "observations", "waypoints", "terminations",
            "rewards", "resets")


#: what each column of the bench tables means, with its unit; the terminal table (short
#: headers) and the markdown table print the entries of their columns under the table,
#: each within 80 columns
LEGEND = {
    "engine": "physics engine plugin",
    "envs": "environments stepped side by side",
    "workers": "engine worker processes",
    "threads (physics/learn)": "physics threads / torch threads in the PPO update",
    "w/l": "engine worker processes / torch threads in the PPO update",
    "envs/client": "pybullet envs sharing one physics client",
    "bare": "env-steps/s of the engine alone, targets held (PD, physics, read-back)",
    "physics": "env-steps/s of the bare run, counting its physics and PD time only",
    "moving": "env-steps/s of the engine alone, with the task run's random targets",
    "task": "env-steps/s of the whole task (rewards, resets, ...), random actions",
    "train": "samples/s of training, PPO update included (as brachia train shows it)",
    "task/bare": "task rate over bare rate: the share of the engine's ceiling left",
    "task/moving": "task rate over moving rate: what the task logic itself costs",
    "train/task": "train rate over task rate: what is left after inference and update",
    "update ms/sample": "PPO update time per sample, ms",
    "peak MB": "peak resident memory of the case's process and its workers, MiB",
    "MB/env": "resident memory the task added per env, MiB",
}


def legend(columns) -> list[str]:
    """``column: meaning`` for each of ``columns`` (keys of :data:`LEGEND`)."""
    return [f"{column}: {LEGEND[column]}" for column in columns]


#: the markdown table's columns, in order
MARKDOWN_COLUMNS = ("engine", "envs", "workers", "threads (physics/learn)", "envs/client",
                    "bare", "physics", "moving", "task", "train", "task/bare", "task/moving",
                    "train/task", "update ms/sample", "peak MB", "MB/env")


@dataclass(frozen=True)
class BenchCase:
    engine: str = "mujoco"
    num_envs: int = 256
    workers: int = 0  # engine worker processes; 0 = the default plan (threads.py)
    threads: int = 0  # cores to use; 0 = all this process may use
    learn_threads: int = 0  # torch threads in the PPO update; 0 = the default plan
    steps: int = 100  # policy steps timed for bare and task (after warm-up)
    iterations: int = 3  # training iterations timed (after one warm-up iteration)
    seed: int = 0
    #: torch device of the policy and the PPO update, and where a GPU engine (mjx) keeps
    #: its worlds; the CPU engines step on the CPU whatever it is, and the task's tensors
    #: stay on the CPU (as in train)
    device: str = "cpu"
    #: the motors' torque-speed line on every physics step (the task's default since
    #: 2026-12-24, docs/motors.md); False: the constant peak-torque clip, as benchmarks
    #: before that date ran
    motor_model: bool = True

    @property
    def label(self) -> str:
        return (f"{self.engine} n={self.num_envs} w={self.workers} t={self.threads} "
                f"learn={self.learn_threads}"
                + ("" if self.device == "cpu" else f" {self.device}")
                + ("" if self.motor_model else " no-motor-line"))

    @property
    def engine_text(self) -> str:
        """The engine, and the motor model when it is off (the table's first column)."""
        return self.engine + ("" if self.motor_model else " (no motor line)")


def _rss_mb(pid: int | str = "self", key: str = "VmRSS") -> float:
    """A process's resident memory now (``VmRSS``) or at its peak (``VmHWM``), MiB."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) / 1024.0
    except OSError:  # the process has just exited
        pass
    return 0.0


def _descendants(pid: int | str = "self") -> list[int]:
    out = []
    try:
        tasks = Path(f"/proc/{pid}/task").iterdir()
        for task in tasks:
            for child in (task / "children").read_text().split():
                out.append(int(child))
                out.extend(_descendants(child))
    except OSError:
        pass
    return out


def _tree_rss_mb(key: str = "VmRSS") -> float:
    """Memory of this process and every process it started (engine workers)."""
    return _rss_mb("self", key) + sum(_rss_mb(pid, key) for pid in _descendants())


def _synchronize(device: str) -> None:
    """Wait for the GPU's queued work, so that a timer stopped next counts all of it."""
    if device.startswith("cuda"):
        import torch

        torch.cuda.synchronize(device)


def run_case(case: BenchCase) -> dict:
    """Measure one case in this process; returns the record documented in
    docs/bench.md (keys)."""
    import numpy as np
    import torch

    from brachia_cli.task.config import TaskConfig
    from brachia_cli.train.run import TrainConfig, build_env, envs_per_client, runner_config

    plan = plan_threads(case.engine, case.num_envs, case.threads, case.workers,
                        case.learn_threads)
    torch.set_num_threads(plan.torch_collect)
    torch.manual_seed(case.seed)
    task = TaskConfig()
    task = replace(task, motors=replace(task.motors, torque_speed=case.motor_model))
    cfg = TrainConfig(engine=case.engine, num_envs=case.num_envs, seed=case.seed,
                      threads=case.threads, workers=plan.workers,
                      learn_threads=plan.torch_learn, run_name="bench", device=case.device,
                      task=task)
    rss0 = _tree_rss_mb()
    t0 = time.perf_counter()
    env, _ = build_env(cfg)
    build_s = time.perf_counter() - t0
    memory = {"start": rss0, "built": _tree_rss_mb()}
    rss_env = memory["built"] - rss0
    n, steps = case.num_envs, case.steps
    engine = env.engine
    watch = Stopwatch()
    engine.timer = watch
    env.timer = watch
    record: dict = {"case": asdict(case), "plan": {**plan.to_dict(),
                                                   "envs_per_client": envs_per_client(cfg)},
                    "build_s": build_s,
                    # what the engine was built with (the case asks; this is what ran)
                    "motor_model": bool(engine.config.motor_model),
                    "env_memory_mb": rss_env, "memory_per_env_mb": rss_env / n}

    # (a) bare engine: targets held where the robots hang
    held = engine.q_target.copy()
    for _ in range(3):
        engine.step(held)
    watch.reset()
    t0 = time.perf_counter()
    for _ in range(steps):
        engine.step(held)
    bare_s = time.perf_counter() - t0
    memory["bare"] = _tree_rss_mb()
    record["bare"] = {"env_steps_per_s": n * steps / bare_s,
                      "seconds": dict(watch.seconds)}
    physics_s = watch.seconds.get("physics", 0.0) + watch.seconds.get("pd", 0.0)
    record["bare"]["physics_only_env_steps_per_s"] = n * steps / max(physics_s, 1e-12)

    # (a') the same, with the random targets the task run will send: a moving robot makes
    # more contacts and solver work than a hanging one; this separates that from the task
    gen = torch.Generator().manual_seed(case.seed)  # on the CPU: the same draws on any device

    def actions():
        return (2 * torch.rand(n, env.num_actions, generator=gen) - 1).to(env.device)

    scale, lower, upper = env.task_cfg.action_scale, env.q_lower, env.q_upper

    def random_targets():
        target = env.default_pose + scale * actions()
        return torch.max(torch.min(target, upper), lower).cpu().numpy().astype(np.float64)

    watch.reset()
    t0 = time.perf_counter()
    for _ in range(steps):
        engine.step(random_targets())
    moving_s = time.perf_counter() - t0
    record["bare_moving"] = {"env_steps_per_s": n * steps / moving_s,
                             "seconds": dict(watch.seconds)}

    # (b) the task with random actions
    env.reset_idx(torch.arange(n, device=env.device))
    gen.manual_seed(case.seed)
    for _ in range(3):
        env.step(actions())
    _synchronize(case.device)
    watch.reset()
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(actions())
    _synchronize(case.device)
    task_s = time.perf_counter() - t0
    memory["task"] = _tree_rss_mb()
    record["task"] = {"env_steps_per_s": n * steps / task_s, "seconds": dict(watch.seconds)}
    record["task"]["seconds"]["other"] = task_s - sum(watch.seconds.values())

    # (c) training: the runner's own collect and learn times
    from rsl_rl.runners import OnPolicyRunner

    with contextlib.redirect_stdout(io.StringIO()):
        runner = OnPolicyRunner(env, runner_config(cfg), log_dir=None, device=case.device)
    split_update_threads(runner, plan)
    times: list[tuple[float, float, dict]] = []

    def log(it, start_it, total_it, collect_time, learn_time, **kwargs):
        times.append((collect_time, learn_time, dict(watch.seconds)))
        watch.reset()

    runner.logger.log = log
    runner.save = lambda path, infos=None: None
    watch.reset()
    runner.learn(case.iterations + 1)
    timed = times[1:]  # the first iteration warms up
    collect = sum(t[0] for t in timed)
    learn = sum(t[1] for t in timed)
    samples = n * cfg.ppo.num_steps_per_env * len(timed)
    env_seconds: dict[str, float] = {}
    for _, _, secs in timed:
        for key, value in secs.items():
            env_seconds[key] = env_seconds.get(key, 0.0) + value
    stepping = sum(env_seconds.values())
    record["train"] = {
        "samples_per_s": samples / (collect + learn), "samples": samples,
        "collect_s": collect, "update_s": learn,
        "update_ms_per_sample": 1e3 * learn / samples,
        "seconds": {**env_seconds, "inference_and_storage": max(collect - stepping, 0.0),
                    "update": learn},
    }
    record["ratios"] = {
        "task_over_bare": record["task"]["env_steps_per_s"] / record["bare"]["env_steps_per_s"],
        "task_over_bare_moving": (record["task"]["env_steps_per_s"]
                                  / record["bare_moving"]["env_steps_per_s"]),
        "train_over_task": record["train"]["samples_per_s"] / record["task"]["env_steps_per_s"],
    }
    memory["trained"] = _tree_rss_mb()
    # each process's own high-water mark, summed over the tree (workers included; an upper
    # bound where they peaked at different moments)
    record["peak_memory_mb"] = _tree_rss_mb("VmHWM")
    env.close()
    record["memory_mb"] = memory  # tree RSS at the end of each phase
    return record


def run_isolated(case: BenchCase, timeout: float | None = None) -> dict:
    """``run_case`` in a fresh Python process (own peak memory, own thread pools)."""
    cmd = [sys.executable, "-m", "brachia_cli.release.bench", json.dumps(asdict(case))]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        raise BrachiaError(f"bench case {case.label}: no result after {timeout:.0f} s") from exc
    if out.returncode != 0:
        tail = (out.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise BrachiaError(f"bench case {case.label} failed: {tail}")
    for line in reversed(out.stdout.splitlines()):
        if line.startswith("{"):
            return json.loads(line)
    raise BrachiaError(f"bench case {case.label}: printed no result")


def markdown(report: dict) -> str:
    """The markdown page ``brachia bench --out`` writes: the rates, their legend, and where
    the time goes."""
    lines = [
        "# Bench: engine ceiling, task and training rates",
        "",
        f"- command: `{report['command']}`",
        f"- commit: `{report['commit']}`, date {report['date']}",
        f"- machine: {report['machine']['cpu']}, {report['machine']['cores']} cores, "
        f"{report['machine']['memory_gb']} GB; load average at start "
        f"{', '.join(f'{x:.2f}' for x in report['machine']['load_average_at_start'])}"
        + (f"; GPU {report['machine']['gpu']}" if report["machine"].get("gpu") else ""),
        f"- versions: {', '.join(f'{k} {v}' for k, v in report['versions'].items())}",
        "",
        "Rates are env-steps (policy steps of 4 x 5 ms, one per env) per second, summed "
        "over all envs. A moving robot costs the physics more than a hanging "
        "one, so `task/moving` is what the task logic costs. Each case ran in a fresh "
        "process.",
        "",
        "| " + " | ".join(MARKDOWN_COLUMNS) + " |",
        "|" + "---|" * len(MARKDOWN_COLUMNS),
    ]
    for r in report["results"]:
        if "error" in r:
            c = r["case"]
            lines.append(f"| {c['engine']} | {c['num_envs']} | {c['workers']} | "
                         f"{c['threads']} | | failed: {r['error']} |||||||||||")
            continue
        c, p = r["case"], r["plan"]
        lines.append(
            f"| {BenchCase(**c).engine_text} | {c['num_envs']} | {p['workers']} | "
            f"{p['physics_threads']}/{p['torch_learn']} | "
            f"{p['envs_per_client'] if c['engine'] == 'pybullet' else '-'} | "
            f"{r['bare']['env_steps_per_s']:.0f} | "
            f"{r['bare']['physics_only_env_steps_per_s']:.0f} | "
            f"{r['bare_moving']['env_steps_per_s']:.0f} | "
            f"{r['task']['env_steps_per_s']:.0f} | {r['train']['samples_per_s']:.0f} | "
            f"{r['ratios']['task_over_bare']:.0%} | "
            f"{r['ratios']['task_over_bare_moving']:.0%} | {r['ratios']['train_over_task']:.0%} | "
            f"{r['train']['update_ms_per_sample']:.3f} | {r['peak_memory_mb']:.0f} | "
            f"{r['memory_per_env_mb']:.2f} |")
    lines += ["", *(f"- `{column}`: {LEGEND[column]}" for column in MARKDOWN_COLUMNS)]
    lines += ["", "## Where the time goes", "",
              "Seconds per 1000 env-steps, by section of the step, in the task run "
              "(random actions) and in training (per sample; `inference_and_storage` is "
              "the rollout's policy forward pass and rsl-rl's storage, `update` the PPO "
              "update). Sections are charged their own time only.", ""]
    keys = list(SECTIONS) + ["other"]
    lines.append("| case | phase | " + " | ".join(keys + ["inference_and_storage", "update"])
                 + " |")
    lines.append("|---|---|" + "---|" * (len(keys) + 2))
    for r in report["results"]:
        if "error" in r:
            continue
        c = r["case"]
        label = f"{c['engine']} {c['num_envs']} w{r['plan']['workers']}"
        task_samples = c["num_envs"] * c["steps"] / 1000.0
        train_samples = r["train"]["samples"] / 1000.0
        for phase, secs, per in (("task", r["task"]["seconds"], task_samples),
                                 ("train", r["train"]["seconds"], train_samples)):
            cells = [f"{secs.get(k, 0.0) / per:.3f}" if k in secs else "-"
                     for k in keys + ["inference_and_storage", "update"]]
            lines.append(f"| {label} | {phase} | " + " | ".join(cells) + " |")
    lines += ["", "JSON keys: see `docs/bench.md`.", ""]
    return "\n".join(lines)


def parse_case(spec: str, threads: int, steps: int, iterations: int,
               device: str = "cpu", motor_model: bool = True) -> BenchCase:
    """``ENGINE:ENVS[:WORKERS[:LEARN_THREADS]]``, e.g. ``pybullet:1024:2``."""
    parts = spec.split(":")
    try:
        if not 2 <= len(parts) <= 4 or not parts[0]:
            raise ValueError
        numbers = [int(x) for x in parts[1:]] + [0] * (4 - len(parts))
        if numbers[0] < 1 or min(numbers[1:]) < 0:
            raise ValueError
    except ValueError:
        raise BrachiaError(f"--case {spec!r}: expected ENGINE:ENVS[:WORKERS[:LEARN_THREADS]] "
                           "with ENVS >= 1, e.g. mujoco:256 or pybullet:1024:2") from None
    return BenchCase(engine=parts[0], num_envs=numbers[0], workers=numbers[1],
                     learn_threads=numbers[2], threads=threads, steps=steps,
                     iterations=iterations, device=device, motor_model=motor_model)


def expand(engines, num_envs, workers, threads, steps, iterations,
           learn_threads=(0,), device: str = "cpu",
           motor_models=(True,)) -> list[BenchCase]:
    """Every combination, engines outermost, the motor model innermost."""
    return [BenchCase(engine=engine, num_envs=n, workers=w, threads=threads,
                      learn_threads=lt, steps=steps, iterations=iterations, device=device,
                      motor_model=mm)
            for engine in engines for n in num_envs for w in workers for lt in learn_threads
            for mm in motor_models]


def _main() -> None:  # the isolated child: one case in, one JSON line out
    case = BenchCase(**json.loads(sys.argv[1]))
    with contextlib.redirect_stdout(sys.stderr):
        record = run_case(case)
    print(json.dumps(record), flush=True)


if __name__ == "__main__":
    _main()


