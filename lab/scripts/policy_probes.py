"""Probes of where a policy's flat400 trials stop: the same evaluation as ``brachia eval
--course flat400`` (MuJoCo, the hardware start, seed 0, and its threads: torch's thread
count changes the policy's last bits, and a trial can diverge from them) of the policy
changed in one way, or the state it ends in.

    python lab/scripts/policy_probes.py POLICY PROBE [--other CHECKPOINT] [--sigma S]
        [--noise-seed K] [--episodes 30] [--seconds 60] [--seed 0] [--json OUT]

PROBE is one of:

- ``plain``: the policy as it is (``brachia eval``'s figure).
- ``sampled``: the actions drawn as in training, around the policy's mean with its
  learned noise std (``brachia eval`` takes the mean), or with ``--std S`` on every joint.
  PPO improves this policy; the deterministic one can differ. Does exploration of that
  size get out of the still hang?
- ``obs-noise``: the actor's observations with its training's noise added (uniform, the
  task's ``noise`` amplitudes; ``brachia eval`` has none). Does sensor noise shake the
  policy out of a still hang?
- ``mirror-left`` / ``mirror-right``: both hands reach with one hand's skill: an
  observation of the other hand's phase is mirrored (``brachia_cli.train.symmetry``),
  and the action mirrored back.
- ``normaliser-of``: the policy with ``--other``'s observation normaliser (the running
  mean and std a fine-tune moves along with the weights).
- ``perturbed``: Gaussian noise of std ``--sigma`` added to every layer weight and bias
  of the actor (not the normaliser, not the action std), drawn from torch seed
  ``--noise-seed``: the policy's neighbourhood, at the size of a fine-tune's change
  (``lab/scripts/weight_drift.py``). Is the policy's figure its neighbourhood's?
- ``saturation``: no changed policy; for each joint, over the trials' live steps, the
  share of steps whose PD target, before the env clamps it, lies past the joint's limit,
  the share past it by more than three of the policy's noise stds, and the median
  overshoot there (rad). Exploration past a limit changes nothing the env does
  (``brachia_cli/train/bounds.py``).
- ``end-state``: no changed policy; for each trial, the state at its last step (before
  a fall or the time limit): the bars, the phase, the reaching hand's waypoint target and
  l~, and each joint's position against the PD target the env sends (the policy's,
  clamped to the joint's limits).

Prints the bars of each trial, their mean, how many reach none, and the falls (or the
end states); ``--json`` writes them.
"""

from __future__ import annotations

import argparse
import copy
import json
from pathlib import Path

import torch

from brachia_cli.course.resolve import resolve_course
from brachia_cli.evaluation.evaluate import eval_engine_config, evaluate, watch_trials
from brachia_cli.policy.load import load_policy
from brachia_cli.robot.model import load_robot
from brachia_cli.task.observations import ACTOR_LAYOUT
from brachia_cli.train.bounds import overshoot, robot_action_bounds
from brachia_cli.train.search import perturbed
from brachia_cli.train.symmetry import mirror_actor, mirror_joints

PROBES = ("plain", "sampled", "obs-noise", "mirror-left", "mirror-right", "normaliser-of",
          "perturbed", "end-state", "saturation")


def with_act(policy, act):
    """A shallow copy of ``policy`` whose ``act`` is ``act(original_act, obs)``."""
    changed = copy.copy(policy)
    original = policy.act
    changed.act = lambda obs: act(original, obs)
    return changed


def mirrored(policy, skill: int):
    """Both hands reach with phase ``skill``'s (0 left, 1 right) behaviour."""
    def act(original, obs):
        other = (obs[:, -1] != skill)[:, None]
        actions = original(torch.where(other, mirror_actor(obs), obs))
        return torch.where(other, mirror_joints(actions), actions)
    return with_act(policy, act)


#: the NoiseConfig field of each actor observation term (the env's jitter); none on phase
NOISE_FIELDS = {"base_ang_vel": "ang_vel", "projected_gravity": "gravity", "q": "q",
                "qd": "qd"}


def noise_scale(noise) -> torch.Tensor:
    """(27,) the uniform noise amplitude of each actor observation entry, by the actor's
    layout, from a task's ``NoiseConfig``."""
    return torch.cat([torch.full((size,), getattr(noise, NOISE_FIELDS[name])
                                 if name in NOISE_FIELDS else 0.0)
                      for name, size in ACTOR_LAYOUT])


def noisy(policy, scale: torch.Tensor, seed: int = 0):
    generator = torch.Generator().manual_seed(seed)

    def act(original, obs):
        u = torch.rand(obs.shape, generator=generator)
        return original(obs + (2 * u - 1) * scale)
    return with_act(policy, act)


def action_std(policy) -> torch.Tensor:
    """(J,) the actor's learned action noise std."""
    return policy.actor.distribution.std_param.detach().reshape(-1).clone()


def sampled(policy, std: torch.Tensor, seed: int = 0):
    generator = torch.Generator().manual_seed(seed)

    def act(original, obs):
        mean = original(obs)
        return mean + torch.randn(mean.shape, generator=generator) * std
    return with_act(policy, act)


def with_normaliser(policy, other):
    """``policy`` with ``other``'s observation normaliser."""
    changed = copy.copy(policy)
    changed.actor = copy.deepcopy(policy.actor)
    changed.actor.obs_normalizer.load_state_dict(other.actor.obs_normalizer.state_dict())
    return changed


def end_states(policy, robot, course, episodes: int, seconds: float) -> list[dict]:
    """Each trial's last live step (before a fall or the time limit ended it)."""
    last: dict[str, torch.Tensor] = {}

    def record(env, obs, actions, live):
        clip = env.task_cfg.action_clip  # the PD target as the env sends it
        target = (env.default_pose + env.task_cfg.action_scale * actions.clamp(-clip, clip))
        for key, value in (("target", target.clamp(env.q_lower, env.q_upper)),
                           ("index", env.waypoints.index), ("l", env.waypoints.target_dist_norm),
                           ("phase", env.phase), ("q", env.q), ("bars", env.bars_reached)):
            last[key] = value.clone() if key not in last else torch.where(
                live.reshape(-1, *[1] * (value.dim() - 1)), value, last[key])
    watch_trials(policy, robot, course, episodes, seconds, record)
    names = robot.joint_names
    return [{"episode": e, "bars": int(last["bars"][e]),
             "reaching": ("left", "right")[int(last["phase"][e])],
             "waypoint": f"w{int(last['index'][e]) + 1}", "l": round(float(last["l"][e]), 2),
             "q": {n: round(float(last["q"][e, j]), 2) for j, n in enumerate(names)},
             "target": {n: round(float(last["target"][e, j]), 2)
                        for j, n in enumerate(names)}}
            for e in range(episodes)]


def saturation(policy, robot, course, episodes: int, seconds: float) -> dict:
    """Per joint, how far past its limits the policy's mean PD targets lie in its trials."""
    task = policy.task_config()  # the eval env's, but for the trial settings
    std_rad = action_std(policy) * task.action_scale  # (J,)
    lo, hi = robot_action_bounds(robot, task)
    past: list[torch.Tensor] = []  # per step, (episodes, J) rad past a limit, nan: ended

    def record(env, obs, actions, live):
        over = overshoot(actions.clamp(-task.action_clip, task.action_clip), lo, hi)
        past.append(torch.where(live[:, None], over * task.action_scale, torch.nan))
    watch_trials(policy, robot, course, episodes, seconds, record)
    steps = torch.stack(past).flatten(0, 1)  # (live and finished steps, J)
    joints = {}
    for j, name in enumerate(robot.joint_names):
        live = steps[:, j][~steps[:, j].isnan()]
        beyond = live[live > 0]
        joints[name] = {
            "past_limit": round(float((live > 0).float().mean()), 3),
            "past_by_3_std": round(float((live > 3 * std_rad[j]).float().mean()), 3),
            "median_overshoot_rad": round(float(beyond.median()), 3) if len(beyond) else 0.0,
            "noise_std_rad": round(float(std_rad[j]), 4)}
    return joints


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy")
    parser.add_argument("probe", choices=PROBES)
    parser.add_argument("--other", help="normaliser-of: the checkpoint whose normaliser")
    parser.add_argument("--sigma", type=float, default=1e-4,
                        help="perturbed: the std of the noise on each layer weight")
    parser.add_argument("--noise-seed", type=int, default=0, help="perturbed: its torch seed")
    parser.add_argument("--std", type=float, default=None,
                        help="sampled: this action noise std on every joint (default: the "
                             "policy's learned one)")
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=0, help="the evaluation's seed")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    robot = load_robot()
    policy = load_policy(args.policy, robot)
    course = resolve_course("flat400")
    if args.probe == "saturation":
        joints = saturation(policy, robot, course, args.episodes, args.seconds)
        for name, row in joints.items():
            print(f"{name:18s} past its limit {row['past_limit']:.2f}, by > 3 std "
                  f"{row['past_by_3_std']:.2f}, median {row['median_overshoot_rad']:.3f} "
                  f"rad (noise std {row['noise_std_rad']:.4f} rad)")
        record = {"policy": args.policy, "probe": args.probe, "seconds": args.seconds,
                  "episodes": args.episodes, "joints": joints}
    elif args.probe == "end-state":
        rows = end_states(policy, robot, course, args.episodes, args.seconds)
        for r in rows:
            print(r)
        record = {"policy": args.policy, "probe": args.probe, "seconds": args.seconds,
                  "end_states": rows}
    else:
        if args.probe == "sampled":
            std = action_std(policy) if args.std is None else torch.full_like(
                action_std(policy), args.std)
            policy = sampled(policy, std)
        elif args.probe == "obs-noise":
            policy = noisy(policy, noise_scale(policy.task_config().noise))
        elif args.probe.startswith("mirror-"):
            policy = mirrored(policy, 0 if args.probe == "mirror-left" else 1)
        elif args.probe == "normaliser-of":
            if not args.other:
                parser.error("normaliser-of needs --other CHECKPOINT")
            policy = with_normaliser(policy, load_policy(args.other, robot))
        elif args.probe == "perturbed":
            policy = perturbed(policy, args.sigma, args.noise_seed)
        report = evaluate(policy, robot, course, "mujoco", episodes=args.episodes,
                          seconds=args.seconds, seed=args.seed,
                          engine_config=eval_engine_config("mujoco", args.episodes))
        bars = [e["bars_reached"] for e in report["per_episode"]]
        record = {"policy": args.policy, "probe": args.probe, "other": args.other,
                  "seconds": args.seconds, "seed": args.seed, "bars": bars,
                  "bars_mean": round(sum(bars) / len(bars), 2),
                  "no_bar": bars.count(0), "falls": report["total"]["falls"]}
        if args.probe == "perturbed":
            record.update(sigma=args.sigma, noise_seed=args.noise_seed)
        if args.probe == "sampled":
            record.update(std=args.std)
        print(f"{args.policy} {args.probe}: bars {bars}, mean {record['bars_mean']}, "
              f"{record['no_bar']} reach none, {record['falls']} fall")
    if args.json:
        from brachia_cli.provenance import machine, versions

        record.update(cpu=machine()["cpu"], versions=versions())  # outcomes depend on both
        args.json.write_text(json.dumps(record, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
