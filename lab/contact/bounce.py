"""Drop the hanging robot 1 cm onto its bar; hook vertical velocity before and after the impact."""
import numpy as np, pybullet as pb
from brachia_cli.course.resolve import resolve_course
from brachia_cli.engines import EngineConfig, make_engine
from brachia_cli.robot.model import load_robot
robot = load_robot(); C = resolve_course("hw4")

def drop(name, setup, height=0.01):
    eng = make_engine(name, robot, C, num_envs=1, config=EngineConfig(pd="python", decimation=1))
    setup(eng)
    pose = eng.hanging_pose(0, 0, 0)
    eng.reset([0], pose.base_pos[None] + [0, 0, height], pose.base_quat[None], pose.q[None])
    vz = []
    for t in range(80):
        s = eng.step()
        vz.append(s.hook_vel[0, :, 2].mean())
    eng.close()
    vz = np.array(vz)
    i = int(np.argmin(vz))  # fastest downward, just before the impact
    return vz[i], vz[i:].max()

def mj_damp(z):
    def f(eng):
        if z is not None:
            eng.models[0].geom_solref[eng._hook_geoms] = [0.01, z]
            eng.models[0].geom_priority[eng._hook_geoms] = 1
    return f

def pb_rest(e):
    def f(eng):
        if e is not None:
            c = eng.clients[0]
            for link in eng._hand_idx:
                c.changeDynamics(eng.robots[0], link, restitution=e)
            for body in eng._bar_bodies[0]:
                c.changeDynamics(body, -1, restitution=1.0)
    return f

for z in (None, 0.5, 0.2, 0.1):
    down, up = drop("mujoco", mj_damp(z)); print(f"mujoco dampratio {z}: hook vz before {down:.3f} after max {up:.3f} m/s  e~{-up/down:.2f}")
for e in (None, 0.3, 0.6, 0.9):
    down, up = drop("pybullet", pb_rest(e)); print(f"pybullet restitution {e}: hook vz before {down:.3f} after max {up:.3f} m/s  e~{-up/down:.2f}")
