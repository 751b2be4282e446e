"""When in an episode a training env first goes past a motor's speed limit: the
diagnostic behind TaskConfig.overspeed_ratio's 0.2 s grace after a reset.

RUN's policy, its saved task with ``overspeed_ratio: 1.0``, 64 MuJoCo envs in training
mode (observation noise, randomisation, mid-reach starts) for 600 policy steps, the mean
action plus Gaussian noise of std 0.1 (the fine-tune's cap), torch seed 0. Counts the
overspeed terminations and the episode step each came at; ``--no-settle`` counts them
from an episode's first step (no grace).

    python lab/scripts/overspeed_resets.py lab/runs/wgrl9-finetune2-s0 --no-settle
    python lab/scripts/overspeed_resets.py lab/runs/wgrl9-finetune2-s0
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np
import torch

from brachia_cli.policy.load import load_policy
from brachia_cli.robot.model import load_robot
from brachia_cli.task import env as task_env
from brachia_cli.task.config import TaskConfig
from brachia_cli.task.rewards import load_reward_config

ENVS, STEPS, NOISE = 64, 600, 0.1


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run")
    parser.add_argument("--no-settle", action="store_true",
                        help="count from an episode's first step (no 0.2 s grace)")
    args = parser.parse_args(argv)
    if args.no_settle:
        task_env.RULE_SETTLE_S = 0.0
    robot = load_robot()
    policy = load_policy(args.run, robot)
    cfg = policy.train_config
    task = replace(TaskConfig.from_dict(cfg["task"]), overspeed_ratio=1.0)
    reward = cfg.get("reward", "wgrl-d")
    rewards = (load_reward_config(cfg["reward_config"], reward) if cfg.get("reward_config")
               else load_reward_config(reward=reward))
    env = task_env.BrachiationEnv(robot, rewards, task, num_envs=ENVS, engine="mujoco")
    torch.manual_seed(0)
    obs = env.get_observations()
    at_step = []
    for _ in range(STEPS):
        before = env.episode_length_buf.clone()
        actions = policy.act(obs["policy"]) + NOISE * torch.randn(ENVS, len(robot.joints))
        obs, _, _, _ = env.step(actions)
        at_step += before[env.overspeed].tolist()
    env.close()
    steps = np.asarray(at_step)
    print(f"{len(steps)} overspeed terminations in {ENVS * STEPS} env-steps "
          f"({'no grace' if args.no_settle else f'from {task_env.RULE_SETTLE_S} s'})")
    if len(steps):
        print(f"at an episode's step 0-4: {(steps < 5).sum()}; median step "
              f"{np.median(steps):.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
