"""Per-term reward per step of a trained policy, and the share of clipped steps.

Runs the policy (its actions plus noise of std 0.5, as in exploration) in 64 MuJoCo envs for
200 steps with the run's task configuration (thresholds held at 0.55, near where the runs
leave them) and the bundled reward file. Prints each term's mean weighted value per step,
and the fraction of steps whose sum without termination is negative: the steps that
``only_positive_rewards`` clips to 0 (docs/wgrl.md, "The failure penalty").

    python lab/scripts/reward_terms.py RUN
"""

import sys
from dataclasses import replace

import torch

from brachia_cli.policy.load import load_policy
from brachia_cli.robot.model import load_robot
from brachia_cli.task.config import TaskConfig
from brachia_cli.task.env import BrachiationEnv
from brachia_cli.task.rewards import load_reward_config

STEPS, ENVS = 200, 64


def main(run: str) -> None:
    robot = load_robot()
    policy = load_policy(run, robot)
    task = TaskConfig.from_dict(policy.train_config["task"])
    task = replace(task, waypoints=replace(task.waypoints, threshold_start=0.55,
                                           curriculum_interval=10**9))
    env = BrachiationEnv(robot, load_reward_config(), task, num_envs=ENVS, engine="mujoco")
    manager = env.reward_manager
    sums = {t.name: 0.0 for t, _ in manager.terms}
    negative = total = 0.0
    torch.manual_seed(0)
    obs = env.get_observations()
    for _ in range(STEPS):
        actions = policy.act(obs["policy"])
        obs, _, _, _ = env.step(actions + 0.5 * torch.randn_like(actions))
        step_sum = torch.zeros(ENVS)
        for term, func in manager.terms:
            w = manager.weight(term)
            if w == 0:
                continue
            value = func(env, **term.params) * (w * env.dt if term.per_second else w)
            sums[term.name] += float(value.mean())
            if term.plugin != "termination":
                step_sum += value
        negative += float((step_sum < 0).float().mean())
        total += float(step_sum.mean())
    print(f"steps with a negative sum (clipped to 0 by only_positive_rewards): "
          f"{negative / STEPS:.2f}; mean sum per step without termination {total / STEPS:+.4f}")
    for name, value in sorted(sums.items(), key=lambda kv: kv[1]):
        print(f"{name:25s} {value / STEPS:+.4f}")
    env.close()


if __name__ == "__main__":
    main(sys.argv[1])
