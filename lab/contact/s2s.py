import numpy as np
from brachia_cli.evaluation import physics_checks as pc
from brachia_cli.robot.model import load_robot
robot = load_robot()
orig = pc._engine
for pb_s, mj_s in [(None, None), (1.0, None), (1.0, 1.0), (0.25, 0.25), (None, 0.25)]:
    def patched(engine, robot, config, _o=orig, pb_s=pb_s, mj_s=mj_s):
        eng = _o(engine, robot, config)
        s = pb_s if eng.name == "pybullet" else mj_s
        if s is not None:
            eng.set_contact_softness([0], s)
        return eng
    pc._engine = patched
    r = pc.sim_to_sim(robot)
    m = r.figures
    print(f"pybullet s={pb_s} mujoco s={mj_s}: torso max {m['torso_diff_max_m']*100:.2f} cm mean {m['torso_diff_mean_m']*100:.2f} cm hooks {m['hook_diff_max_m']*100:.2f} cm joints {m['joint_diff_max_rad']:.3f}", flush=True)
