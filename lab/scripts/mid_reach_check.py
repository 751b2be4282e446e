"""Bars a trained policy reaches in 10 s from mid-reach starts vs from hanging starts.

64 MuJoCo envs, the run's task configuration (randomised, no observation noise,
thresholds at 0.6), deterministic actions and actions with noise of std 0.3
(lab/training.md, issue 9 run).

    python lab/scripts/mid_reach_check.py RUN
"""

import sys
from dataclasses import replace

import torch

from brachia_cli.policy.load import load_policy
from brachia_cli.robot.model import load_robot
from brachia_cli.task.config import TaskConfig
from brachia_cli.task.env import BrachiationEnv
from brachia_cli.task.rewards import load_reward_config

robot = load_robot()
pol = load_policy(sys.argv[1], robot)
base = TaskConfig.from_dict(pol.train_config["task"])
for prob in (1.0, 0.0):
    for stochastic in (False, True):
        waypoints = replace(base.waypoints, threshold_start=0.6, curriculum_interval=10**9)
        task = replace(base, mid_reach_prob=prob, observation_noise=False,
                       waypoints=waypoints)
        env = BrachiationEnv(robot, load_reward_config(), task, num_envs=64, engine="mujoco")
        env.auto_reset = False
        env.training = False
        torch.manual_seed(0)
        for _ in range(500):
            a = pol.act(env.get_observations()["policy"])
            if stochastic:
                a = a + torch.randn_like(a) * 0.3
            env.step(a)
        reached = env.bars_reached
        print(f"mid_reach_prob {prob}, noise {0.3 if stochastic else 0}: bars reached in "
              f"10 s, mean {reached.mean():.3f}, envs with a reach "
              f"{float((reached > 0).float().mean()):.2f}, falls "
              f"{float(env.terminated.float().mean()):.2f}", flush=True)
        env.close()
