"""How many reaches a trained policy makes with its mean action and with action or
observation noise: what the exploration noise does to the catch.

64 MuJoCo envs × 8 s, the run's saved task (training starts: random bars and phases,
mid-reach starts, randomised courses and bodies), thresholds held at 1.0 (the curriculum
does not move), torch seed 0. Modes (any number, in order):

    mean      the policy's mean action, no observation noise
    obsnoise  the mean action, with the task's training observation noise
    std       the mean plus the policy's own exploration noise (its learned std)
    stdK      the same with the std scaled by K (e.g. std0.5)
    fixS      the mean plus Gaussian noise of std S on every joint (e.g. fix0.1)

    python lab/scripts/noise_reaches.py RUN mean obsnoise std std0.5 fix0.1 fix0.2
"""

import sys
from dataclasses import replace

import torch

from brachia_cli.policy.load import load_policy
from brachia_cli.robot.model import load_robot
from brachia_cli.task.config import TaskConfig
from brachia_cli.task.env import BrachiationEnv
from brachia_cli.task.rewards import load_reward_config

ENVS, STEPS = 64, 400


def noise(mode: str, action: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    if mode.startswith("fix"):
        return torch.randn_like(action) * float(mode[3:])
    if mode.startswith("std"):
        return torch.randn_like(action) * std * float(mode[3:] or 1)
    if mode in ("mean", "obsnoise"):
        return torch.zeros_like(action)
    raise SystemExit(f"unknown mode {mode!r}: mean, obsnoise, std, stdK, fixS")


def main(run: str, modes: list[str]) -> None:
    robot = load_robot()
    policy = load_policy(run, robot)
    checkpoint = torch.load(policy.path, weights_only=True, map_location="cpu")
    std = checkpoint["actor_state_dict"]["distribution.std_param"]
    task = TaskConfig.from_dict(policy.train_config["task"])
    task = replace(task, seed=1, waypoints=replace(task.waypoints, threshold_start=1.0,
                                                   curriculum_interval=10 ** 9))
    print(f"{policy.path} (iteration {policy.iteration}); learned std "
          f"{[round(x, 2) for x in std.tolist()]}")
    for mode in modes:
        env = BrachiationEnv(robot, load_reward_config(), task, num_envs=ENVS,
                             engine="mujoco")
        env.training = mode == "obsnoise"  # observation noise only while training
        torch.manual_seed(0)
        obs = env.get_observations()
        reaches = 0
        for _ in range(STEPS):
            action = policy.act(obs["policy"])
            obs, _, _, _ = env.step(action + noise(mode, action, std))
            reaches += int(env.reached.sum())
        print(f"{mode}: {reaches} reaches in {ENVS} envs x {STEPS * env.dt:.0f} s", flush=True)
        env.close()


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
