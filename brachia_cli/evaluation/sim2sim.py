"""Sim-to-sim: the same policy and observation pipeline in the other engine, measured.

The paper's Sec. V-A (and humanoid-gym's sim2sim, which it follows) only looks at a
viewer; here the two engines run the same trials side by side and the gap is numbers:
metric differences, and the divergence of the torso and hook trajectories over the first
reach from identical starts. Before anything runs, the two sides must agree on joint
order, units, quaternion convention, timing and gains/limits; otherwise it refuses.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from brachia_cli.errors import BrachiaError
from brachia_cli.evaluation.evaluate import make_eval_env, run_episodes, summarize

#: pass/fail bounds (docs/sim2sim.md)
BOUNDS = {
    # max torso position gap over the window: the engines' own drift under the same
    # actions (open loop) reaches 0.32 m over it, 10 starts on flat400 and perturbed with
    # the default policy's recorded actions; 0.40 is that and 25 % (lab/sim2sim_drift/)
    "torso_divergence_first_reach_m": 0.40,
    "bars_reached_mean_diff": 1.0,
    "reach_success_rate_diff": 0.25,
}
DIVERGENCE_WINDOW_S = 3.0  # the first reach, or this long if none completes sooner


@dataclass
class Check:
    name: str
    ok: bool
    detail: str


@dataclass
class Side:
    """What one side (engine + policy config) believes; compared before running."""

    engine: object
    policy_dt: float | None = None
    decimation: int | None = None
    kp: np.ndarray | None = None
    kd: np.ndarray | None = None
    torque_limit: np.ndarray | None = None
    joint_names: tuple[str, ...] = field(default_factory=tuple)


def static_checks(a: Side, b: Side) -> list[Check]:
    """What both sides state: joint order, timing, gains and torque limits."""
    checks = [Check("joint order", a.joint_names == b.joint_names,
                    f"{a.joint_names[:2]}... vs {b.joint_names[:2]}...")]
    for name in ("policy_dt", "decimation"):
        va, vb = getattr(a, name), getattr(b, name)
        checks.append(Check(f"timing: {name}", va == vb, f"{va} vs {vb}"))
    for name in ("kp", "kd", "torque_limit"):
        va, vb = getattr(a, name), getattr(b, name)
        ok = va is not None and vb is not None and np.allclose(va, vb)
        checks.append(Check(f"gains/limits: {name}", ok, "equal" if ok else f"{va} vs {vb}"))
    return checks


def agreement_checks(a: Side, b: Side) -> list[Check]:
    """Both sides: joint order, units (rad), quaternion convention, timing, gains, limits."""
    checks = static_checks(a, b)
    # units and conventions, measured through each engine: put both in the same known
    # state and read it back
    probe_q = np.linspace(-0.3, 0.3, 10)
    yaw = 0.4
    quat = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    reads = []
    for side in (a, b):
        eng = side.engine
        eng.reset([0], [[0.0, 0.0, 1.0]], quat[None], probe_q[None])
        s = eng.state
        reads.append((s.q[0].copy(), s.base_quat[0].copy()))
    q_ok = np.allclose(reads[0][0], probe_q, atol=1e-6) and np.allclose(reads[1][0], probe_q,
                                                                        atol=1e-6)
    checks.append(Check("units: joint angles read back in rad", q_ok,
                        f"{reads[0][0][:2]} / {reads[1][0][:2]} for {probe_q[:2]}"))
    quat_ok = np.allclose(reads[0][1], quat, atol=1e-6) and np.allclose(reads[1][1], quat,
                                                                        atol=1e-6)
    checks.append(Check("quaternion convention (w, x, y, z)", quat_ok,
                        f"{np.round(reads[0][1], 3)} / {np.round(reads[1][1], 3)}"))
    return checks


def side_of(env) -> Side:
    eng = env.engine
    return Side(engine=eng, policy_dt=eng.config.policy_dt, decimation=eng.config.decimation,
                kp=eng.kp[0].copy(), kd=eng.kd[0].copy(),
                torque_limit=env.robot.torque_limit.copy(),
                joint_names=tuple(env.robot.joint_names))


def trained_side(policy, engine) -> Side | None:
    """What the policy was trained with, as its checkpoint records it."""
    resolved = (policy.train_config or {}).get("resolved", {}) if policy else {}
    if "policy_dt" not in resolved:
        return None
    return Side(engine=engine, policy_dt=resolved["policy_dt"],
                decimation=resolved["decimation"], kp=np.asarray(resolved["kp"]),
                kd=np.asarray(resolved["kd"]), torque_limit=np.asarray(resolved["torque_limit"]),
                joint_names=tuple(resolved["joint_names"]))


def sim2sim(policy, robot, course, train_engine: str = "pybullet",
            other_engine: str | None = None, episodes: int = 5, seconds: float = 30.0,
            seed: int = 0, engine_configs=(None, None), sides_hook=None,
            on_step=None) -> dict:
    """Run ``policy`` in both engines; refuse if they disagree; report the gap.

    ``on_step(engine, step, max_steps, episodes_done, bars_so_far)``, if given, is called
    after every step of the trials (for progress)."""
    other_engine = other_engine or ("mujoco" if train_engine == "pybullet" else "pybullet")
    envs = [make_eval_env(policy, robot, course, eng, episodes, seconds, seed, True, cfg)
            for eng, cfg in zip((train_engine, other_engine), engine_configs, strict=True)]
    try:
        sides = [side_of(env) for env in envs]
        if sides_hook is not None:
            sides_hook(sides)
        checks = agreement_checks(*sides)
        trained = trained_side(policy, envs[0].engine)
        if trained is not None:  # the policy's own timing and gains against the engines
            for c in static_checks(trained, sides[1]):
                checks.append(Check(f"policy vs {other_engine}: {c.name}", c.ok, c.detail))
        failed = [c for c in checks if not c.ok]
        if failed:
            raise BrachiaError(
                "sim2sim refused: the engines disagree on "
                + "; ".join(f"{c.name} ({c.detail})" for c in failed)
            )
        for env in envs:  # the probes moved the robots: start the trials afresh
            env.reset_idx(torch.arange(env.num_envs))
        divergence = _first_reach_divergence(envs, policy, course)
        for env in envs:
            env.reset_idx(torch.arange(env.num_envs))
        results = [
            run_episodes(env, policy, course, on_step=None if on_step is None else
                         (lambda *a, name=name: on_step(name, *a)))
            for env, name in zip(envs, (train_engine, other_engine), strict=True)
        ]
    finally:
        for env in envs:
            env.close()
    totals = [summarize(r["episodes"]) for r in results]
    gap = {
        "bars_reached_mean_diff": abs(totals[0]["bars_reached_mean"]
                                      - totals[1]["bars_reached_mean"]),
        "reach_success_rate_diff": (abs(totals[0]["reach_success_rate"]
                                        - totals[1]["reach_success_rate"])
                                    if None not in (totals[0]["reach_success_rate"],
                                                    totals[1]["reach_success_rate"])
                                    else 0.0),
        "falls_diff": abs(totals[0]["falls"] - totals[1]["falls"]),
        **divergence,
    }
    verdicts = {k: gap[k] <= bound for k, bound in BOUNDS.items()}
    return {
        "course": course.name, "engines": [train_engine, other_engine],
        "checks": [c.__dict__ for c in checks],
        "totals": dict(zip((train_engine, other_engine), totals, strict=True)),
        "gap": gap, "bounds": BOUNDS, "verdicts": verdicts, "passed": all(verdicts.values()),
    }


def _first_reach_divergence(envs, policy, course) -> dict:
    """Torso and hook position gaps, env 0 of each side, from the identical start until
    the first reach counts on either side (at most DIVERGENCE_WINDOW_S)."""
    steps = int(round(DIVERGENCE_WINDOW_S / envs[0].dt))
    torso, hooks = [], []
    obs = [env.get_observations() for env in envs]
    for _ in range(steps):
        for k, env in enumerate(envs):
            with torch.no_grad():
                act = policy.act(obs[k]["policy"]) if policy else torch.zeros(env.num_envs, 10)
            obs[k], _, _, _ = env.step(act)
        torso.append(float((envs[0].base_pos[0] - envs[1].base_pos[0]).norm()))
        hooks.append(float((envs[0].hook_pos[0] - envs[1].hook_pos[0]).norm(dim=-1).max()))
        if envs[0].bars_reached[0] > 0 or envs[1].bars_reached[0] > 0:
            break
    return {"torso_divergence_first_reach_m": max(torso),
            "torso_divergence_mean_m": float(np.mean(torso)),
            "hook_divergence_first_reach_m": max(hooks),
            "divergence_window_s": len(torso) * envs[0].dt}
