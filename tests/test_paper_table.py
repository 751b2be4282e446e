"""scripts/paper_table.py: the paper's table beside ours, every row with its command."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "paper_table.py"
ROWS = ("flat400, bars reached", "perturbed, bars reached and re-grasps",
        "incline5, reach success", "circular36, reach success", "hw4 in simulation",
        "hw4 over the HIL CAN path", "left- vs right-hand reach success", "falls",
        "time per bar")


@pytest.fixture(scope="module")
def paper_table():
    spec = importlib.util.spec_from_file_location("paper_table", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["paper_table"] = module
    spec.loader.exec_module(module)
    return module


def _report(name, engine, bars, attempts=(0, 0), successes=(0, 0), fell=False):
    """An experiment report as `brachia experiment --json` writes it (the fields used)."""
    episodes = [{"bars_reached": b, "fell": fell} for b in bars]
    att, succ = sum(attempts), sum(successes)
    return {"policy": "policies/default/checkpoints/latest.pt", "policy_iteration": 7,
            "seconds": 120.0, "per_episode": episodes,
            "shown": f"brachia experiment {name} --engine {engine} --policy default",
            "total": {"episodes": len(bars), "reach_attempts": att, "reach_successes": succ,
                      "misses": att - succ, "regrasps": 0, "falls": fell * len(bars),
                      "time_per_bar_s_mean": 3.0 if sum(bars) else None,
                      "left_reach_attempts": attempts[0], "left_reach_successes": successes[0],
                      "right_reach_attempts": attempts[1],
                      "right_reach_successes": successes[1]}}


def _table(paper_table, reports, hil=None, quick=False):
    meta = {"command": "python scripts/paper_table.py", "date": "today", "commit": "abc",
            "machine": "x86_64", "json_dir": "j", "wall_min": 1.0}
    return paper_table.build_table(reports, hil, quick, meta)


def test_figures_not_reached_are_said_plainly_and_reached_ones_are_not(paper_table):
    reports = {
        ("flat400", "mujoco"): _report("flat400", "mujoco", [0] * 10),
        ("perturbed", "mujoco"): _report("perturbed", "mujoco", [0] * 10),
        ("incline5", "mujoco"): _report("incline5", "mujoco", [12], (14, 16), (13, 16)),
        ("circular36", "mujoco"): _report("circular36", "mujoco", [0, 0, 0]),
        ("hw4", "mujoco"): _report("hw4", "mujoco", [3, 3, 3]),
    }
    hil = {"command": "brachia deploy --hil --course hw4", "phases_completed": 0,
           "phases_paper": 3, "phases_commanded": 3, "policy_s": 0.5, "exit_code": 1,
           "outcome": "safety stop", "safety": "torque limit: l_shoulder_pitch"}
    table = _table(paper_table, reports, hil)
    rows = {line.split(" | ")[0].lstrip("| "): line for line in table.splitlines()
            if line.startswith("| ")}
    assert "0 of 10 trials > 30 bars (paper: 10 of 10)" in rows[next(
        r for r in rows if r.startswith("flat400"))]
    incline = rows[next(r for r in rows if r.startswith("incline5"))]
    assert "29/30 (96.7 %)" in incline and "reached" in incline and "not reached" not in incline
    assert "no reach attempted (paper: 91 of 100" in rows[next(
        r for r in rows if r.startswith("circular36"))]
    assert "not reached**: 0 of 3 phases completed" in rows[next(
        r for r in rows if r.startswith("hw4 over"))]
    hands = rows[next(r for r in rows if r.startswith("left-"))]
    assert "left 13/14 (92.9 %)" in hands and "right 16/16 (100.0 %)" in hands
    assert all("not run (--engine)" in line for r, line in rows.items()
               if not r.startswith(("figure", "---", "hw4 over")))  # no PyBullet reports
    assert "QUICK" not in table


def test_a_failing_command_is_one_line_naming_it(paper_table, tmp_path, capsys):
    code = paper_table.main(["--policy", str(tmp_path / "nope.pt"), "--engine", "mujoco",
                             "--out", str(tmp_path / "paper.md"),
                             "--json-dir", str(tmp_path / "json")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith("error: `brachia experiment flat400 --engine mujoco --policy")
    assert "failed (exit 2)" in err[0] and "no policy" in err[0]
    assert "Traceback" not in err[0] and not (tmp_path / "paper.md").exists()


@pytest.mark.slow  # six brachia processes, about 40 s on two busy cores
def test_quick_table_has_every_row_and_its_command_with_the_shipped_policy(paper_table,
                                                                          tmp_path):
    out, json_dir = tmp_path / "paper.md", tmp_path / "json"
    code = paper_table.main(["--quick", "--engine", "mujoco", "--out", str(out),
                             "--json-dir", str(json_dir)])
    assert code == 0
    table = out.read_text()
    assert table.startswith("> **QUICK (not the paper's trial counts)**")
    assert "| figure | paper | MuJoCo | PyBullet | command(s) |" in table
    body = [line for line in table.splitlines() if line.startswith("| ")][1:]  # no header
    assert len(body) == len(ROWS)
    for row, line in zip(ROWS, body, strict=True):
        assert line.startswith(f"| {row}"), line
        assert "`brachia " in line or "the five `brachia experiment` commands above" in line
    assert "--episodes 1 --seconds 0.5" in table and "deploy --hil --course hw4" in table
    report = json.loads((json_dir / "experiment_flat400_mujoco.json").read_text())
    assert report["as_paper"] is False and report["policy_iteration"] >= 0
    assert f"(iteration {report['policy_iteration']})" in table
    assert (json_dir / "hil_hw4.jsonl.gz").is_file()
    assert json.loads((json_dir / "hil_hw4.json").read_text())["phases_paper"] == 3
