"""scripts/hil_log.py, a thin reader over brachia_cli.deploy.summary: the summary as JSON,
fastest replies and one joint's cycles from a deploy log."""

import json

import numpy as np
from conftest import load_script
from test_deploy import FAST, cycles, deploy, hil  # noqa: F401 - the fixture


def test_it_reads_what_the_deploy_logged(robot, hil, tmp_path, capsys):  # noqa: F811
    code, loop, records = deploy(robot, hil, tmp_path, FAST)
    assert code == 0, loop.fault
    log = tmp_path / "log.jsonl"
    script = load_script("hil_log")
    assert script.main([str(log), "--joint", "r_wrist_pitch", "--last", "3"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert json.loads(out[0])["outcome"] == "finished"
    peak = np.abs(np.array([c["qd"] for c in cycles(records, "policy")])).max(axis=0)
    assert out[1] == "fastest reply (rad/s): " + ", ".join(
        f"{n} {v:.1f}" for n, v in zip(robot.joint_names, peak, strict=True))
    last = cycles(records, "policy")[-1]
    assert len(out) == 5 and out[-1].startswith(f"t {last['t']:.4f}  q {last['q'][9]:+.3f}")
