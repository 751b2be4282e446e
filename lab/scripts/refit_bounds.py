"""Bring a policy's mean actions back inside its joints' range without changing what it
does: refit the output-layer rows of the joints whose PD targets lie past a limit
(``brachia_cli.train.bounds.refit_output_rows``) on the states of the policy's own flat400
trials (as ``brachia eval --course flat400``: MuJoCo, the hardware start, eval's
threads), then save it as a checkpoint that ``brachia eval --policy`` and ``brachia train
--init-from`` take.

    python lab/scripts/refit_bounds.py POLICY OUT.pt [--episodes 30] [--seconds 60]
        [--seed 0] [--json REPORT]

Past a limit the env clamps the target, so exploration there changes nothing and PPO
cannot bring the mean back (lab/gap.md, section 9). Prints, per joint, the share
of those states past a limit before and after, and how much the clamped target (what the
robot gets) moved: the mean and the 99th percentile, in rad.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from brachia_cli.course.resolve import resolve_course
from brachia_cli.evaluation.evaluate import watch_trials
from brachia_cli.policy.load import load_checkpoint, load_policy, resolve_checkpoint
from brachia_cli.robot.model import load_robot
from brachia_cli.train.bounds import overshoot, refit_output_rows, robot_action_bounds

REFIT_KEY = "refit_bounds"  # in the saved checkpoint's infos: what was done to it


def trial_states(policy, robot, episodes: int, seconds: float, seed: int) -> torch.Tensor:
    """The actor observations of the policy's flat400 trials' live steps, (B, 27)."""
    states = []
    watch_trials(policy, robot, resolve_course("flat400"), episodes, seconds,
                 lambda env, obs, actions, live: states.append(obs[live].clone()), seed)
    return torch.cat(states)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy")
    parser.add_argument("out", type=Path)
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    robot = load_robot()
    policy = load_policy(args.policy, robot)
    obs = trial_states(policy, robot, args.episodes, args.seconds, args.seed)
    task = policy.task_config()
    lo, hi = robot_action_bounds(robot, task)
    scale = task.action_scale
    with torch.no_grad():
        before = policy.actor.mlp(policy.actor.obs_normalizer(obs))
        joints = refit_output_rows(policy.actor, obs, lo, hi)
        after = policy.actor.mlp(policy.actor.obs_normalizer(obs))
    moved = ((after.clamp(lo, hi) - before.clamp(lo, hi)) * scale).abs()  # (B, J) rad
    rows = {}
    for j, name in enumerate(robot.joint_names):
        rows[name] = {
            "past_limit_before": round(float((overshoot(before, lo, hi)[:, j] > 0)
                                             .float().mean()), 3),
            "past_limit_after": round(float((overshoot(after, lo, hi)[:, j] > 0)
                                            .float().mean()), 3),
            "target_moved_mean_rad": round(float(moved[:, j].mean()), 4),
            "target_moved_p99_rad": round(float(moved[:, j].quantile(0.99)), 4),
            "refitted": j in joints}
        r = rows[name]
        print(f"{name:18s} past its limit {r['past_limit_before']:.2f} -> "
              f"{r['past_limit_after']:.2f}; target moved {r['target_moved_mean_rad']:.4f} "
              f"rad (p99 {r['target_moved_p99_rad']:.3f})" + ("" if r["refitted"] else
                                                               "; not refitted"))
    source = resolve_checkpoint(args.policy)
    saved = dict(load_checkpoint(source))
    saved["actor_state_dict"] = policy.actor.state_dict()
    record = {"policy": str(args.policy), "states": len(obs), "episodes": args.episodes,
              "seconds": args.seconds, "seed": args.seed, "joints": rows}
    infos = dict(saved.get("infos") or {})
    infos[REFIT_KEY] = {"source": str(source), "states": len(obs),
                        "refitted": [robot.joint_names[j] for j in joints]}
    saved["infos"] = infos
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(args.out.name + ".tmp")
    torch.save(saved, tmp)
    tmp.replace(args.out)
    print(f"saved {args.out} ({len(obs)} states; refitted "
          f"{', '.join(infos[REFIT_KEY]['refitted']) or 'nothing'})")
    if args.json:
        from brachia_cli.provenance import machine, versions

        record.update(cpu=machine()["cpu"], versions=versions())
        args.json.write_text(json.dumps(record, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
