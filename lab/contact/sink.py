"""Static two-hook hang sink vs contact softness, both engines, via Engine.set_contact_softness."""
import sys
import numpy as np, mujoco
import pybullet as pb
from brachia_cli.course.resolve import resolve_course
from brachia_cli.engines import EngineConfig, make_engine
from brachia_cli.robot.model import load_robot

robot = load_robot()
course = resolve_course("hw4")

def sink(eng):
    """force-weighted mean penetration (m) of the hook-bar contacts of env 0, and their count"""
    pen, force = [], []
    if eng.name == "mujoco":
        m, d = eng._env_data(0)
        mujoco.mj_forward(m, d)
        hooks, bars, f6 = set(eng._hook_geoms.tolist()), set(eng._bar_geoms.tolist()), np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            if {int(c.geom1), int(c.geom2)} & hooks and {int(c.geom1), int(c.geom2)} & bars:
                mujoco.mj_contactForce(m, d, i, f6)
                pen.append(-c.dist); force.append(f6[0])
    else:
        for p in pb.getContactPoints(bodyA=eng.robots[0], physicsClientId=eng._cids[0]):
            if p[3] in eng._hand_idx:
                pen.append(-p[8]); force.append(p[9])
    pen, force = np.array(pen), np.array(force)
    return float(pen @ force / force.sum()), len(pen)

def hang(name, scale, pd="engine", seconds=2.0):
    eng = make_engine(name, robot, course, num_envs=1, config=EngineConfig(pd=pd))
    if scale is not None:  # the adapter directly: the product's range is 0.25-4, and
        # this measures past it, where the two engines part
        eng._write_contact_softness(np.array([0]), np.array([float(scale)]))
    eng.reset_hanging([0], 0, 0)
    steps = int(round(seconds / eng.config.policy_dt))
    out, z = [], []
    for t in range(steps):
        st = eng.step()
        z.append(st.base_pos[0, 2])
        if t >= steps // 2:
            out.append(sink(eng))
    eng.close()
    out = np.array(out)
    return out[:, 0].mean(), out[:, 1].mean(), np.ptp(z[steps // 2:]), bool(st.hook_engaged.all())

if __name__ == "__main__":
    scales = [None, 0.1, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0]
    for name, pd in (("mujoco", "engine"), ("mujoco", "python"), ("pybullet", "engine")):
        for s in scales:
            mean, n, zp, eng_ok = hang(name, s, pd)
            print(f"{name:8s} {pd:6s} s={s!s:5s} sink {mean*1e3:.4f} mm  contacts {n:.1f}  torso z ptp {zp*1e3:.3f} mm engaged {eng_ok}", flush=True)
