"""lab/scripts/trace_stalls.py: where a trial stops making progress, from eval traces."""


import numpy as np
from lab_scripts import load_script


def test_the_last_reach_the_hooks_after_it_and_the_hands_crossing(tmp_path, capsys):
    n = 100  # 2 s at 50 Hz
    t = np.arange(1, n + 1) * 0.02
    bars = np.zeros(n)
    bars[30:] = 1  # one reach, counted at t = 0.62 s
    engaged = np.zeros((n, 2), dtype=bool)
    engaged[30:55] = True  # both hooks on bars for 25 of the 70 steps after it
    hooks = np.zeros((n, 2, 3))
    hooks[:, 0, 1], hooks[:, 1, 1] = 0.19, -0.18
    hooks[-1, 0, 1], hooks[-1, 1, 1] = -0.1, 0.2  # the hands crossed
    quat = np.zeros((n, 4))
    quat[:, 0] = 1.0
    quat[50] = [np.cos(np.radians(20)), 0.0, 0.0, -np.sin(np.radians(20))]  # turned -40 deg
    phase = np.ones(n)
    phase[30:] = 0  # after the reach the left hand reaches
    engaged[55:, 0] = True  # and its hook is the only one on a bar for the last 45 steps
    base = np.zeros((n, 3))
    base[80:, 0] = 0.5 + np.linspace(0.0, 0.01, 20)  # at 0.5 m from 1.6 s on, within 1 cm
    q = np.zeros((n, 10))
    q[:10, 0] = 0.59  # the left roll at its limit for 10 of the 30 steps before the reach
    q[:3, 5] = -0.6  # the right one for 3
    q[40:, 5] = -0.6  # after the reach: not counted
    np.savez(tmp_path / "episode_000.npz", t=t, bars_reached=bars, hook_engaged=engaged,
             hook_pos=hooks, base_quat=quat, phase=phase, base_pos=base, q=q)
    still = np.zeros(n)
    np.savez(tmp_path / "episode_001.npz", t=t, bars_reached=still, hook_engaged=engaged,
             hook_pos=hooks, base_quat=quat, phase=phase)
    script = load_script("trace_stalls")
    first, second = script.stall_rows(tmp_path)
    assert first == {"episode": "episode_000", "bars": 1, "last_reach_s": 0.62,
                     "length_s": 2.0, "both_hooked_after": round(25 / 70, 2),
                     "reacher_only_after": round(45 / 70, 2),
                     "separation_start_m": 0.37, "separation_end_m": -0.3,
                     "yaw_max_deg": 40, "yaw_end_deg": 0, "reaching_end": "left",
                     "still_end_s": 0.4, "l_roll_at_limit_before": round(10 / 30, 2),
                     "r_roll_at_limit_before": 0.1}
    assert second["bars"] == 0 and second["last_reach_s"] is None
    assert second["still_end_s"] is None  # a trace without the torso's position
    assert second["l_roll_at_limit_before"] is None  # nor the joints
    assert script.main([str(tmp_path)]) == 0
    assert "| episode_000 | 1 | 0.62 |" in capsys.readouterr().out
