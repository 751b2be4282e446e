"""Where a trained policy's reaching phases stand: the waypoint index of each env over
time, and, for the envs flying toward w5, where the tip is from the target bar and how
the arms are bent.

Runs RUN's policy (deterministic, no observation noise) in 64 MuJoCo envs for 8 s with
its saved task (training starts: random bars, phases and mid-reach starts; randomised
courses and bodies) and thresholds held at their caps. Every second prints the histogram
of waypoint indices (0..5: the target is w_{index+1}; 5 = past w5), the reaches so far,
for the envs whose target is w2: how many have the reaching hook on a bar and how many
started the phase with the hooks on two bars; for the envs whose target is w5: the median
tip position (along, up) from the target bar's axis, the reaching elbow, the support
elbow and the torso's horizontal speed; then how far the torso is ahead of the support
bar, and the reaching shoulder's distance from the target bar's axis (in the sagittal
plane) against the arm's full reach (shoulder to the hook's arc centre, arm straight; a
seated hook has its arc centre about on the bar's axis): a distance above the reach
means the bar is out of reach from where the body is, whatever the arm does.

    python lab/scripts/reach_state.py RUN
"""

import sys
from dataclasses import replace

import torch

from brachia_cli.policy.load import load_policy
from brachia_cli.robot.kinematics import arm_geometry
from brachia_cli.robot.model import load_robot
from brachia_cli.task.config import TaskConfig
from brachia_cli.task.env import BrachiationEnv
from brachia_cli.task.rewards import load_reward_config

ENVS, SECONDS = 64, 8.0


def main(run: str) -> None:
    robot = load_robot()
    policy = load_policy(run, robot)
    task = TaskConfig.from_dict(policy.train_config["task"])
    wp = task.waypoints
    task = replace(task, seed=1, waypoints=replace(wp, threshold_start=1.0,
                                                   curriculum_interval=10 ** 9))
    env = BrachiationEnv(robot, load_reward_config(), task, num_envs=ENVS, engine="mujoco")
    env.training = False
    n = torch.arange(ENVS)
    obs = env.get_observations()
    reaches = 0
    per_second = int(round(1.0 / env.dt))
    thresholds = [round(x, 3) for x in env.waypoints.threshold.tolist()]
    geometry = [arm_geometry(robot, k) for k in range(2)]
    shoulders = torch.tensor([list(g[0]) for g in geometry], dtype=torch.float32)  # torso
    arc = robot.hooks[0].arc_centre
    full_reach = geometry[0][1] + geometry[0][2] + float(torch.tensor(arc[[0, 2]]).norm())
    print(f"{policy.path} (iteration {policy.iteration}); thresholds {thresholds}")
    for t in range(int(round(SECONDS / env.dt))):
        obs, _, _, _ = env.step(policy.act(obs["policy"]))
        reaches += int(env.reached.sum())
        if (t + 1) % per_second:
            continue
        index = env.waypoints.index
        counts = torch.bincount(index, minlength=6).tolist()
        line = f"t={(t + 1) * env.dt:.0f} s  index 0..5: {counts}  reaches so far {reaches}"
        to_w2 = index == 1
        if to_w2.any():
            hooked = env.hook_touch[n, env.phase][to_w2].float().mean()
            start = (env.reach_bar != env.support_bar)[to_w2].float().mean()
            line += (f"\n    toward w2: reaching hook on a bar {hooked:.0%}, "
                     f"hooks on two bars {start:.0%}")
        to_w5 = index == 4
        if to_w5.any():
            bar = env._sagittal(env.bar_centre[n, env.target_bar])
            tip = (env.waypoints.hand - bar)[to_w5] * 100
            arm = env.phase[to_w5]
            q = env.q[to_w5]
            rows = torch.arange(len(arm))
            reach_elbow = q[rows, 5 * arm + 3].median()
            support_elbow = q[rows, 5 * (1 - arm) + 3].median()
            speed = env.base_lin_vel[to_w5][:, :2].norm(dim=-1).median()
            line += (f"\n    toward w5: tip from the target bar {tip[:, 0].median():+.1f} along, "
                     f"{tip[:, 1].median():+.1f} up (cm); reaching elbow {reach_elbow:+.2f}, "
                     f"support elbow {support_elbow:+.2f} rad; torso {speed:.2f} m/s")
            sup = env.bar_centre[n, env.support_bar]
            ahead = ((env.base_pos - sup) * env.bar_forward[n, env.support_bar]).sum(-1)
            shoulder = env.base_pos + torch.einsum("nij,nj->ni", env.base_rot,
                                                   shoulders[env.phase])
            gap = (env._sagittal(shoulder) - bar).norm(dim=-1)[to_w5]
            line += (f"\n      torso ahead of the support bar {ahead[to_w5].median() * 100:+.1f} "
                     f"cm; reaching shoulder to the target bar {gap.median() * 100:.1f} cm "
                     f"(min {gap.min() * 100:.1f}) against a full reach of "
                     f"{full_reach * 100:.1f} cm")
        print(line)
    env.close()


if __name__ == "__main__":
    main(sys.argv[1])
