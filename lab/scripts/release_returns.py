"""What the reward pays for letting go: the follower's release against a policy's hang.

Runs one reaching phase per env (MuJoCo, 16 envs, 3 s, thresholds held at 0.5 or a
waypoint's lower cap (w5: 0.3 since the per-waypoint caps), the
bundled reward file or REWARDS) from a two-bar and a one-bar hanging start, driven by the
scripted follower (with today's task defaults) and, if RUN is given, by that run's policy
(deterministic, with its saved task configuration). Prints, per
actor and start, the discounted return from the start (gamma 0.99, as training), the
undiscounted sum per term over the 3 s, and when the reaching hook came off its bar.
If the follower's return is below the policy's, the reward pays for hanging on.

    python lab/scripts/release_returns.py [RUN] [--rewards FILE] [--short-last-leg]
"""

import argparse
from dataclasses import replace

import torch

from brachia_cli.evaluation.follower import START_TYPES, WaypointFollower, _from_bar_axis
from brachia_cli.policy.load import load_policy
from brachia_cli.robot.model import load_robot
from brachia_cli.task.config import TaskConfig
from brachia_cli.task.env import BrachiationEnv
from brachia_cli.task.rewards import DEFAULT_REWARDS, load_reward_config

ENVS, SECONDS, GAMMA, THRESHOLD = 16, 3.0, 0.99, 0.5


def measure(task, rewards, start, actor, policy=None):
    cfg = replace(task, observation_noise=False, fixed_start=START_TYPES[start], seed=0,
                  waypoints=replace(task.waypoints, threshold_start=THRESHOLD,
                                    curriculum_interval=10 ** 9))
    env = BrachiationEnv(load_robot(), rewards, cfg, num_envs=ENVS, engine="mujoco")
    env.training = False
    env.auto_reset = False
    follower = WaypointFollower(env) if actor == "follower" else None
    n = torch.arange(ENVS)
    arm, bar = env.phase.clone(), env.reach_bar.clone()
    held = torch.zeros(ENVS, dtype=torch.bool)
    release_step = torch.full((ENVS,), -1)
    ret = torch.zeros(ENVS)
    alive = torch.ones(ENVS, dtype=torch.bool)  # until the phase's first fall or time-out
    fell = torch.zeros(ENVS, dtype=torch.bool)
    sums = {t.name: torch.zeros(ENVS) for t, _ in env.reward_manager.terms}
    steps = int(round(SECONDS / env.dt))
    for t in range(steps):
        actions = follower.act() if follower else policy.act(env.get_observations()["policy"])
        before = {k: v.clone() for k, v in env.reward_manager.episode_sums.items()}
        _, reward, dones, _ = env.step(actions)
        ret += torch.where(alive, GAMMA ** t * reward, 0.0)
        for k in sums:
            sums[k] += torch.where(alive, env.reward_manager.episode_sums[k] - before[k], 0.0)
        fell |= alive & env.terminated
        alive &= ~dones
        touching = env.hook_touch[n, arm]
        clear = _from_bar_axis(env, env.hook_pos[n, arm], bar) > 0.06
        free = held & ~touching & clear & (release_step < 0)
        release_step = torch.where(free, torch.tensor(t), release_step)
        held |= touching
    env.close()
    released = release_step >= 0
    when = ""
    if released.any():
        when = f", median at {release_step[released].float().median() * env.dt:.2f} s"
    print(f"\n{actor} / {start}: discounted return {ret.mean():+.3f} "
          f"(median {ret.median():+.3f}, min {ret.min():+.3f}, max {ret.max():+.3f}); "
          f"released {int(released.sum())}/{ENVS}, fell {int(fell.sum())}/{ENVS}{when}")
    print("  per env: " + " ".join(f"{r:+.1f}" for r in ret.tolist()))
    print("  r_pos per env: " + " ".join(f"{r:+.1f}" for r in sums["wgrl_position"].tolist()))
    for k, v in sums.items():
        if v.abs().mean() > 1e-3:
            print(f"  {k:24s} {v.mean():+.3f}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("run", nargs="?")
    ap.add_argument("--rewards", default=str(DEFAULT_REWARDS))
    ap.add_argument("--short-last-leg", action="store_true",
                    help="the follower's task with keep_last_leg off (the design before it)")
    args = ap.parse_args()
    follower_task = TaskConfig()
    if args.short_last_leg:
        follower_task = replace(follower_task, waypoints=replace(follower_task.waypoints,
                                                                 keep_last_leg=False))
    robot = load_robot()
    policy = load_policy(args.run, robot) if args.run else None
    rewards = load_reward_config(args.rewards)
    print(f"rewards: {args.rewards}; gamma {GAMMA}; {ENVS} envs x {SECONDS} s, MuJoCo; "
          "the follower with today's task defaults"
          + (" but keep_last_leg off" if args.short_last_leg else "")
          + ", the policy with its saved task")
    for start in ("two-bar", "one-bar"):
        measure(follower_task, rewards, start, "follower")
        if policy:
            task = TaskConfig.from_dict(policy.train_config["task"])
            measure(task, rewards, start, "policy", policy)


if __name__ == "__main__":
    main()
