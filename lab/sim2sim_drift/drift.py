"""How far MuJoCo and PyBullet drift apart under a scripted (open-loop) motion.

`brachia sim2sim` bounds the torso position gap of env 0 between the two engines from the
identical start to the first reach (``BOUNDS["torso_divergence_first_reach_m"]``). With
the policy acting on each engine's own observations, feedback can amplify a small gap;
here the same action sequence goes to both engines, so the gap is the engines' own drift:

- ``hold``: zero actions (the default pose held);
- ``swing``: a sinusoid on both shoulder pitches;
- ``recorded``: the policy's actions recorded in MuJoCo, closed loop from the hardware
  start, replayed open loop in both engines (MuJoCo's replay must reproduce the recording);
- ``closed-loop``: the policy acting in each engine on its own observations, as sim2sim.

Each pair of envs is built as sim2sim builds its sides (:func:`make_eval_env`, eval's
threads, the start-up probes, a fresh reset), in two setups (``SETUPS``): one env per side
with randomisation off, and sim2sim's own (its env count, randomisation on with the same
draws in both engines); env 0 is measured, for ``DIVERGENCE_WINDOW_S``.

    python lab/sim2sim_drift/drift.py [--courses flat400 perturbed] [--setups ...]
        [--seeds 0 ...] [--no-scripts] [--motor-model] [--json FILE] [--traces DIR]

The figures and what they support: lab/sim2sim_drift/README.md.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import torch

from brachia_cli.course.resolve import resolve_course
from brachia_cli.engines.base import EngineConfig
from brachia_cli.errors import BrachiaError
from brachia_cli.evaluation.evaluate import eval_engine_config, make_eval_env
from brachia_cli.evaluation.sim2sim import (
    BOUNDS,
    DIVERGENCE_WINDOW_S,
    _first_reach_divergence,
    agreement_checks,
    side_of,
)
from brachia_cli.policy.load import load_policy
from brachia_cli.provenance import write_report
from brachia_cli.robot.model import load_robot

ENGINES = ("mujoco", "pybullet")  # the default's training engine first, as sim2sim
SAMPLE_TIMES_S = (0.5, 1.0, 2.0, 3.0)
SWING_JOINTS = ("l_shoulder_pitch", "r_shoulder_pitch")
SWING_AMPLITUDE = 1.0  # action units: 0.5 rad of joint target at the action scale 0.5
SWING_HZ = 0.5  # near the hanging robot's swing (a 0.9 m simple pendulum: 0.53 Hz)
EPISODE_S = 30.0  # sim2sim's default trial length (only the time-out depends on it)
SIM2SIM_EPISODES = 5  # sim2sim's default env count
#: how the two sides are built: "identical" (one env, randomisation off: exactly the same
#: start and bodies) and "sim2sim" (as `brachia sim2sim` runs: its default
#: env count, randomisation on with the same draws in both engines; env 0 is measured)
SETUPS = {"identical": {"episodes": 1, "randomize": False},
          "sim2sim": {"episodes": SIM2SIM_EPISODES, "randomize": True}}


def build_pair(policy, robot, course, setup: str, motor_model, seed: int = 0) -> list:
    """The two sides as sim2sim builds them (the policy's task, eval's engine config),
    put through its start-up probes and reset afresh, as sim2sim does before measuring."""
    episodes, randomize = SETUPS[setup]["episodes"], SETUPS[setup]["randomize"]
    envs = [make_eval_env(policy, robot, course, e, episodes, EPISODE_S, seed, randomize,
                          eval_engine_config(e, episodes), motor_model=motor_model)
            for e in ENGINES]
    try:
        failed = [c.name for c in agreement_checks(*[side_of(env) for env in envs])
                  if not c.ok]
        if failed:
            raise BrachiaError(f"the engines disagree on {', '.join(failed)}")
        for env in envs:
            env.reset_idx(torch.arange(env.num_envs))
    except BaseException:
        close(envs)
        raise
    return envs


def close(envs) -> None:
    for env in envs:
        env.close()


def run_pair(policy, robot, course, setup: str, motor_model, seed: int, steps: int,
             actions: torch.Tensor | None = None) -> list[dict]:
    """Both engines' traces from a fresh pair: open loop from ``actions`` (steps, N, J),
    or closed loop (each engine's policy on its own observations) if None."""
    envs = build_pair(policy, robot, course, setup, motor_model, seed)
    try:
        return [rollout(env, steps, policy, actions) for env in envs]
    finally:
        close(envs)


def rollout(env, steps: int, policy, actions: torch.Tensor | None = None) -> dict:
    """Step env 0 from its start for ``steps`` policy steps: closed loop under ``policy``
    or open loop from ``actions`` (steps, N, J) if given. Returns env 0's trace (the
    actions sent to every env) after every step: torso and hook positions, joint angles,
    bars reached."""
    trace = {k: [] for k in ("actions", "base_pos", "hook_pos", "q", "bars_reached")}
    obs = env.get_observations()
    for k in range(steps):
        act = policy.act(obs["policy"]) if actions is None else actions[k]
        trace["actions"].append(act.clone())
        obs, _, _, _ = env.step(act)
        trace["base_pos"].append(env.base_pos[0].clone())
        trace["hook_pos"].append(env.hook_pos[0].clone())  # (2, 3)
        trace["q"].append(env.q[0].clone())
        trace["bars_reached"].append(float(env.bars_reached[0]))
    out = {k: torch.stack(v) if k != "bars_reached" else np.array(v) for k, v in trace.items()}
    out["dt"] = env.dt
    return out


def first_reach_s(trace: dict) -> float | None:
    """The time (s) the first reach counted in this trace; None if none did."""
    hit = np.nonzero(trace["bars_reached"] > 0)[0]
    return None if not len(hit) else round((int(hit[0]) + 1) * trace["dt"], 6)


def window_steps(traces: list[dict], sides: str) -> int:
    """Steps in sim2sim's window: up to and including the step the first reach counts,
    on ``sides`` ("either" as sim2sim, or "first": the first trace's), at most all."""
    reaches = [np.nonzero(t["bars_reached"] > 0)[0] for t in traces]
    if sides == "first":
        reaches = reaches[:1]
    hits = [int(r[0]) for r in reaches if len(r)]
    return min(hits) + 1 if hits else len(traces[0]["bars_reached"])


def gaps(a: dict, b: dict, window: int) -> dict:
    """Torso and hook gaps between two traces, as sim2sim computes them: the max over the
    first ``window`` steps, the torso's at the sample times, and its max over the trace;
    and how far the first trace's torso moved from its start in the window (the motion's
    size, against which the gap reads)."""
    torso = (a["base_pos"] - b["base_pos"]).norm(dim=-1).numpy()  # (T,)
    hooks = (a["hook_pos"] - b["hook_pos"]).norm(dim=-1).amax(dim=-1).numpy()  # (T,)
    dt = a["dt"]
    travel = (a["base_pos"] - a["base_pos"][:1]).norm(dim=-1).numpy()  # (T,) from the start
    at = {f"torso_at_{t:g}s_m": float(torso[int(round(t / dt)) - 1])
          for t in SAMPLE_TIMES_S if int(round(t / dt)) <= len(torso)}
    return {"window_s": round(window * dt, 6), "torso_max_window_m": float(torso[:window].max()),
            "hook_max_window_m": float(hooks[:window].max()), **at,
            "torso_max_trace_m": float(torso.max()), "hook_max_trace_m": float(hooks.max()),
            "torso_travel_window_m": float(travel[:window].max()),
            "first_reach_s": [first_reach_s(a), first_reach_s(b)]}


def swing_actions(robot, steps: int, dt: float, num_envs: int) -> torch.Tensor:
    """(steps, N, J) a sinusoid on the shoulder pitches, the other joints at zero."""
    t = (np.arange(steps) + 1) * dt
    actions = torch.zeros(steps, num_envs, len(robot.joint_names))
    wave = torch.as_tensor(SWING_AMPLITUDE * np.sin(2 * math.pi * SWING_HZ * t),
                           dtype=torch.float32)
    for name in SWING_JOINTS:
        actions[:, :, robot.joint_names.index(name)] = wave[:, None]
    return actions


def reproduction(replay: dict, recording: dict) -> dict:
    """How exactly MuJoCo's open-loop replay reproduces its closed-loop recording."""
    return {"torso_max_m": float((replay["base_pos"] - recording["base_pos"]).abs().max()),
            "q_max_rad": float((replay["q"] - recording["q"]).abs().max()),
            "bars_equal": bool(np.array_equal(replay["bars_reached"],
                                              recording["bars_reached"]))}


def measure(policy, robot, course, setup: str, motor_model, seed: int = 0,
            scripted: bool = True, trace_dir: Path | None = None) -> dict:
    """Every motion on one course in one setup: the gaps, the replay's reproduction
    (``scripted`` False: only the recording's replay and the closed loop); each motion's
    traces into ``trace_dir`` if given."""
    dt = EngineConfig().policy_dt  # eval's engine config sets only threads
    steps = int(round(DIVERGENCE_WINDOW_S / dt))
    n = SETUPS[setup]["episodes"]
    t0 = time.time()

    def pair(actions=None):
        return run_pair(policy, robot, course, setup, motor_model, seed, steps, actions)

    closed = pair()  # MuJoCo's side is the recording
    replay = pair(closed[0]["actions"])
    rows = {"recorded, to MJ's reach": gaps(*replay, window_steps(replay, "first")),
            "recorded, to either's reach": gaps(*replay, window_steps(replay, "either")),
            "recorded, 3 s": gaps(*replay, steps),
            "closed-loop, window": gaps(*closed, window_steps(closed, "either"))}
    scripts = (("hold", torch.zeros(steps, n, len(robot.joint_names))),
               ("swing", swing_actions(robot, steps, dt, n)))
    traces = {"recorded": replay, "closed-loop": closed}
    for name, actions in scripts if scripted else ():
        traces[name] = pair(actions)
        rows[name] = gaps(*traces[name], window_steps(traces[name], "either"))
    if trace_dir is not None:
        for name, both in traces.items():
            save_traces(trace_dir / f"{course.name}_{setup}_s{seed}_{name}.npz", both)
    if setup == "sim2sim":
        rows["sim2sim's own figure"] = sim2sim_figure(policy, robot, course, motor_model,
                                                      seed)
    return {"course": course.name, "setup": setup, "seed": seed, "steps": steps, "dt": dt,
            "recording_reproduced": reproduction(replay[0], closed[0]), "motions": rows,
            "wall_s": round(time.time() - t0, 1)}


def save_traces(path: Path, traces: list[dict]) -> None:
    """Both engines' traces of one motion as one .npz: ``<engine>_<field>`` arrays."""
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {f"{engine}_{k}": np.asarray(v) for engine, t in zip(ENGINES, traces, strict=True)
              for k, v in t.items() if k not in ("actions", "dt")}
    np.savez_compressed(path, dt=traces[0]["dt"], actions=np.asarray(traces[0]["actions"]),
                        **arrays)


def sim2sim_figure(policy, robot, course, motor_model, seed: int) -> dict:
    """sim2sim's own divergence, by its :func:`_first_reach_divergence` on the same pair:
    the closed-loop row must equal it."""
    envs = build_pair(policy, robot, course, "sim2sim", motor_model, seed)
    try:
        d = _first_reach_divergence(envs, policy, course)
    finally:
        close(envs)
    return {"window_s": round(d["divergence_window_s"], 6),
            "torso_max_window_m": d["torso_divergence_first_reach_m"],
            "hook_max_window_m": d["hook_divergence_first_reach_m"]}


COLUMNS = [("window_s", "window s"), ("torso_max_window_m", "torso max, window"),
           ("torso_at_0.5s_m", "0.5 s"), ("torso_at_1s_m", "1 s"), ("torso_at_2s_m", "2 s"),
           ("torso_at_3s_m", "3 s"), ("torso_max_trace_m", "torso max, 3 s"),
           ("hook_max_window_m", "hook max, window"),
           ("torso_travel_window_m", "MJ torso travel, window"),
           ("first_reach_s", "first reach s (MJ, PB)")]


def _cell(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, list):
        return ", ".join(_cell(x) for x in v)
    return f"{v:.3f}" if isinstance(v, float) else str(v)


def table(results: list[dict]) -> str:
    """The figures as one Markdown table (m; the window as sim2sim's, see README)."""
    lines = ["| course | setup | seed | motion | " + " | ".join(h for _, h in COLUMNS) + " |",
             "|" + "---|" * (len(COLUMNS) + 4)]
    for r in results:
        for name, row in r["motions"].items():
            lines.append(f"| {r['course']} | {r['setup']} | {r['seed']} | {name} | "
                         + " | ".join(_cell(row.get(k)) for k, _ in COLUMNS) + " |")
    return "\n".join(lines)


def summary(results: list[dict]) -> str:
    """Per course and setup, over the seeds: the torso gap's max over sim2sim's window,
    open loop (the recording replayed, to MuJoCo's reach) against closed loop (m)."""
    lines = ["| course | setup | seeds | open loop, max (each seed) | closed loop, max "
             "(each seed) | closed / open, max |", "|---|---|---|---|---|---|"]
    groups: dict[tuple, list[dict]] = {}
    for r in results:
        groups.setdefault((r["course"], r["setup"]), []).append(r)
    for (course, setup), rs in groups.items():
        open_ = [r["motions"]["recorded, to MJ's reach"]["torso_max_window_m"] for r in rs]
        closed = [r["motions"]["closed-loop, window"]["torso_max_window_m"] for r in rs]
        ratio = max(c / o for c, o in zip(closed, open_, strict=True))
        lines.append(f"| {course} | {setup} | {len(rs)} | {max(open_):.3f} ("
                     + ", ".join(f"{v:.3f}" for v in open_) + f") | {max(closed):.3f} ("
                     + ", ".join(f"{v:.3f}" for v in closed) + f") | {ratio:.1f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--courses", nargs="+", default=["flat400", "perturbed"])
    parser.add_argument("--policy", default=None, help="default: the shipped default")
    parser.add_argument("--setups", nargs="+", choices=sorted(SETUPS),
                        default=list(SETUPS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0],
                        help="sim2sim's --seed: the randomisation's draws (the identical "
                             "setup draws none: it runs the first seed only)")
    parser.add_argument("--no-scripts", action="store_true",
                        help="only the recording's replay and the closed loop (no hold, "
                             "no swing)")
    parser.add_argument("--motor-model", action="store_true", default=None,
                        help="the torque-speed line on (default: as the policy trained)")
    parser.add_argument("--json", default=None, help="write the figures to this file")
    parser.add_argument("--traces", default=None,
                        help="write each motion's traces (env 0, both engines) into this "
                             "folder, one .npz per course, setup, seed and motion")
    args = parser.parse_args(argv)
    robot = load_robot()
    policy = load_policy(args.policy, robot, None)
    courses = [resolve_course(c) for c in args.courses]
    results = []
    runs = [(course, setup, seed) for course in courses for setup in args.setups
            for seed in (args.seeds if SETUPS[setup]["randomize"] else args.seeds[:1])]
    for course, setup, seed in runs:
        r = measure(policy, robot, course, setup, args.motor_model, seed,
                    scripted=not args.no_scripts,
                    trace_dir=Path(args.traces) if args.traces else None)
        results.append(r)
        print(f"{course.name}, {setup}, seed {seed}: {r['wall_s']} s; MuJoCo's replay "
              f"against its recording: {r['recording_reproduced']}", flush=True)
    print(f"bound now: {BOUNDS['torso_divergence_first_reach_m']} m; motor model "
          f"{'on' if args.motor_model else 'as trained'}")
    print(table(results))
    print()
    print(summary(results))
    if args.json:
        write_report(Path(args.json), {"policy": str(policy.path), "setups": SETUPS,
                                       "motor_model": args.motor_model, "results": results},
                     "python " + " ".join(sys.argv))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BrachiaError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
