"""Cost of one Engine.set_courses call for 1 and 64 envs (40-bar courses)."""
import math, time
import numpy as np
from brachia_cli.builtin.courses import varied
from brachia_cli.course.resolve import resolve_course
from brachia_cli.engines import EngineConfig, make_engine
from brachia_cli.robot.model import load_robot

robot = load_robot()
flat = resolve_course("flat400")  # 40 bars
for name, pd, sizes in [("mujoco", "engine", True), ("mujoco", "python", True),
                        ("pybullet", "engine", False)]:
    for n in (1, 64):
        eng = make_engine(name, robot, flat, num_envs=n, config=EngineConfig(pd=pd, threads=1))
        draws = [[varied(num_bars=40, turn=math.radians(10) * (1 - 2 * (s % 2)),
                         climb=math.radians(7), height=2.0 + 40 * 0.45 * 0.123,
                         spacing_noise=0.03, height_noise=0.04, yaw_noise=0.2,
                         bar_diameter=0.0325 if sizes else 0.03, diameter_noise=0.0075 if sizes else 0.0,
                         seed=s * 100 + e) for e in range(n)] for s in range(6)]
        ids = np.arange(n)
        times = []
        for courses in draws:
            t = time.perf_counter()
            eng.set_courses(ids, courses)
            times.append(time.perf_counter() - t)
        eng.reset_hanging(ids, 0, 1)
        t = time.perf_counter()
        for _ in range(10):
            eng.step()
        step = (time.perf_counter() - t) / 10
        print(f"{name:8s} pd={pd:6s} envs={n:3d}: set_courses median {1e3 * np.median(times[1:]):7.2f} ms "
              f"(first {1e3 * times[0]:.2f}); one policy step {1e3 * step:7.2f} ms")
        eng.close()
