import sys, torch, numpy as np
sys.path.insert(0, '/work/main')
from brachia_cli.policy import load_policy
from brachia_cli.robot.model import load_robot
from brachia_cli.task.config import TaskConfig
from brachia_cli.task.env import BrachiationEnv
from brachia_cli.task.rewards import load_reward_config
robot = load_robot()
pol = load_policy(sys.argv[1], robot)
task = TaskConfig.from_dict(pol.train_config["task"])
from dataclasses import replace
task = replace(task, waypoints=replace(task.waypoints, threshold_start=0.55, curriculum_interval=10**9))
rw = load_reward_config()
env = BrachiationEnv(robot, rw, task, num_envs=64, engine="mujoco")
m = env.reward_manager
sums = {t.name: 0.0 for t, _ in m.terms}; clipped = 0; total = 0; n = 0
obs = env.get_observations()
for k in range(200):
    a = pol.act(obs["policy"])
    a = a + torch.randn_like(a) * 0.5
    obs, r, d, ex = env.step(a)
    # recompute unclipped terms
    raw = torch.zeros(64)
    for t, f in m.terms:
        w = m.weight(t)
        if w == 0: continue
        v = f(env, **t.params) * w * env.dt
        sums[t.name] += float(v.mean())
        if t.name != "termination": raw += v
    clipped += float((raw < 0).float().mean()); total += float(raw.mean()); n += 1
print("fraction of steps with a negative sum (clipped to 0): %.2f, mean unclipped sum per step %.4f" % (clipped/n, total/n))
for k, v in sorted(sums.items(), key=lambda kv: kv[1]): print("%-25s %+.4f" % (k, v/n))
