"""scripts/paper_table.py: the paper's table beside ours, every row with its command."""

import importlib.util
import json
import os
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


def _table(paper_table, reports, hil=None, quick=False, figures=None, out_dir="j"):
    meta = {"command": "python scripts/paper_table.py", "date": "today", "commit": "abc",
            "machine": "x86_64", "json_dir": "j", "wall_min": 1.0, "out_dir": out_dir}
    return paper_table.build_table(reports, hil, quick, meta, figures)


#: stands in for `brachia` in the figures' tests: logs its argv and MUJOCO_GL, writes what
#: the real command would (FAKE_FAIL: exit 1 in that command; FAKE_SILENT: write nothing)
FAKE_BRACHIA = """
import json, os, sys
from pathlib import Path

argv = sys.argv[1:]
with open(os.environ["FAKE_LOG"], "a") as log:
    log.write(json.dumps({"argv": argv, "MUJOCO_GL": os.environ.get("MUJOCO_GL")}) + "\\n")
if argv[0] == os.environ.get("FAKE_FAIL"):
    print("boom: no renderer")
    sys.exit(1)
if argv[0] == os.environ.get("FAKE_SILENT"):
    sys.exit(0)


def out(flag):
    return Path(argv[argv.index(flag) + 1])


if argv[0] == "eval":
    out("--traces").mkdir(parents=True, exist_ok=True)
    (out("--traces") / "episode_000.npz").write_bytes(b"npz")
    seconds = float(argv[argv.index("--seconds") + 1])
    episode = {"bars_reached": 2, "fell": True, "duration_s": 7.46}
    out("--json").write_text(json.dumps({"seconds": seconds, "per_episode": [episode]}))
elif argv[0] == "plot":
    out("-o").write_bytes(b"png")
elif argv[0] == "render":
    out("-o").write_bytes(b"png")
    out("--video").write_bytes(b"mp4")
"""


@pytest.fixture
def fake_brachia(paper_table, tmp_path, monkeypatch):
    """`brachia` replaced by FAKE_BRACHIA; returns a function giving the calls so far."""
    script, log = tmp_path / "fake_brachia.py", tmp_path / "calls.jsonl"
    script.write_text(FAKE_BRACHIA)
    monkeypatch.setattr(paper_table, "_brachia", lambda: [sys.executable, str(script)])
    monkeypatch.setenv("FAKE_LOG", str(log))
    monkeypatch.delenv("MUJOCO_GL", raising=False)

    def calls():
        lines = log.read_text().splitlines() if log.is_file() else []
        return [json.loads(line) for line in lines]
    return calls


def _figures(paper_table, json_dir, fell=False, video="run_flat400.mp4"):
    """What `run_figures` returns, for a flat400 episode of 3 bars."""
    paths = paper_table.FigurePaths.under(json_dir)
    steps = paper_table.figure_steps("default", paths, False, None)
    return {"course": "flat400", "engine": "mujoco", "seconds": 30.0,
            "episode": {"bars_reached": 3, "fell": fell, "duration_s": 12.34 if fell else 30},
            "eval_json": paths.eval_json, "torso": paths.torso,
            "snapshots": paths.snapshots, "video": json_dir / video,
            "commands": {name: step.shown for name, step in steps.items()}}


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


@pytest.mark.slow  # nine brachia processes, about 50 s on two busy cores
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
    section = table[table.index("## Figures"):]
    assert "--course flat400 --engine mujoco --episodes 1 --seconds 0.5 --traces" in section
    links = [part.split(")")[0] for part in section.split("](")[1:]]
    assert {Path(link).name for link in links} == {
        "eval_flat400_traces.json", "torso_positions_flat400.png", "snapshots_flat400.png",
        "run_flat400.mp4"}
    assert all((out.parent / link).is_file() for link in links), links
    episode = json.loads((json_dir / "eval_flat400_traces.json").read_text())["per_episode"][0]
    assert f"reached {episode['bars_reached']} bar" in section


def test_figures_section_links_each_figure_from_the_page_with_its_command(paper_table):
    reports = {(name, "mujoco"): _report(name, "mujoco", [3]) for name in
               paper_table.EXPERIMENT_ORDER}
    figures = _figures(paper_table, Path("docs/results/paper"))
    table = _table(paper_table, reports, figures=figures, out_dir="docs/results")
    assert table.index("| figure | paper |") < table.index("## Figures")
    section = table[table.index("## Figures"):]
    for link in ("paper/torso_positions_flat400.png", "paper/snapshots_flat400.png",
                 "paper/run_flat400.mp4", "paper/eval_flat400_traces.json"):
        assert f"]({link})" in section, link
    assert ("`brachia eval --policy default --course flat400 --engine mujoco --episodes 1 "
            "--seconds 30 --traces docs/results/paper/traces_flat400 --json "
            "docs/results/paper/eval_flat400_traces.json`") in section
    assert ("`brachia plot trace docs/results/paper/traces_flat400/episode_000.npz -o "
            "docs/results/paper/torso_positions_flat400.png`") in section
    assert ("`MUJOCO_GL=egl brachia render docs/results/paper/traces_flat400/episode_000.npz "
            "-o docs/results/paper/snapshots_flat400.png --video "
            "docs/results/paper/run_flat400.mp4 --frames 8`") in section
    assert "reached 3 bars and did not fall in its 30 s" in section
    assert "## Figures" not in _table(paper_table, reports, out_dir="docs/results")


def test_figures_say_what_the_eval_episode_shows_as_its_report_says(paper_table, tmp_path):
    figures = _figures(paper_table, tmp_path / "json", fell=True, video="run_flat400.gif")
    figures["episode"]["bars_reached"] = 1
    section = "\n".join(paper_table.figures_section(figures, tmp_path))
    assert "reached 1 bar and fell after 12.3 s" in section and "did not fall" not in section
    assert "](json/run_flat400.gif)" in section  # the GIF `brachia render` wrote instead


def test_figures_run_eval_plot_render_in_order_with_egl_only_for_render(paper_table, tmp_path,
                                                                        fake_brachia):
    json_dir = tmp_path / "json"
    figures = paper_table.run_figures("default", json_dir, True, None, reuse=False)
    calls = fake_brachia()
    assert [c["argv"][0] for c in calls] == ["eval", "plot", "render"]
    assert [c["MUJOCO_GL"] for c in calls] == [None, None, "egl"]
    assert "MUJOCO_GL" not in os.environ  # set for the render process only
    eval_argv = calls[0]["argv"]
    assert eval_argv[eval_argv.index("--seconds") + 1] == "0.5"  # --quick
    assert calls[1]["argv"][:3] == ["plot", "trace",
                                    str(json_dir / "traces_flat400" / "episode_000.npz")]
    assert calls[2]["argv"][-2:] == ["--frames", "8"]
    assert figures["episode"]["bars_reached"] == 2 and figures["seconds"] == 0.5
    assert figures["video"] == json_dir / "run_flat400.mp4"
    assert figures["commands"]["render"].startswith("MUJOCO_GL=egl brachia render ")
    assert json.loads((json_dir / "eval_flat400_traces.json").read_text())["wall_s"] > 0
    for console in ("eval_flat400_traces.txt", "torso_positions_flat400.txt",
                    "snapshots_flat400.txt"):
        assert (json_dir / console).read_text().startswith("$ "), console
    assert "--seconds 30 " in " ".join(paper_table.figure_steps(
        "default", paper_table.FigurePaths.under(json_dir), False, None)["eval"].argv) + " "


def test_figures_reuse_keeps_what_exists_and_reruns_what_reads_a_rerun(paper_table, tmp_path,
                                                                       fake_brachia):
    json_dir = tmp_path / "json"
    paper_table.run_figures("default", json_dir, True, None, reuse=False)
    paper_table.run_figures("default", json_dir, True, None, reuse=True)
    assert len(fake_brachia()) == 3  # all three reused
    (json_dir / "run_flat400.mp4").unlink()
    paper_table.run_figures("default", json_dir, True, None, reuse=True)
    assert [c["argv"][0] for c in fake_brachia()[3:]] == ["render"]
    (json_dir / "traces_flat400" / "episode_000.npz").unlink()
    paper_table.run_figures("default", json_dir, True, None, reuse=True)
    assert [c["argv"][0] for c in fake_brachia()[4:]] == ["eval", "plot", "render"]
    paper_table.run_figures("default", json_dir, True, None, reuse=False)
    assert len(fake_brachia()) == 10  # without --reuse everything runs again


def test_a_failing_figure_command_is_one_line_naming_it(paper_table, tmp_path, fake_brachia,
                                                        monkeypatch):
    monkeypatch.setenv("FAKE_FAIL", "render")
    with pytest.raises(paper_table.CommandFailed) as failed:
        paper_table.run_figures("default", tmp_path / "json", True, None, reuse=False)
    message = str(failed.value)
    assert message.startswith("`MUJOCO_GL=egl brachia render ") and "\n" not in message
    assert "failed (exit 1): boom: no renderer" in message
    monkeypatch.delenv("FAKE_FAIL")
    monkeypatch.setenv("FAKE_SILENT", "plot")  # exits 0, writes no figure, an old one there
    with pytest.raises(paper_table.CommandFailed, match=r"^`brachia plot trace .* wrote no "
                       r".*torso_positions_flat400\.png$"):
        paper_table.run_figures("default", tmp_path / "json", True, None, reuse=False)


def test_the_policy_line_says_the_swap_rule_the_reports_ran_under(paper_table):
    reports = {(name, "mujoco"): _report(name, "mujoco", [1] * n) for name, n in
               (("flat400", 10), ("perturbed", 10), ("incline5", 1), ("circular36", 3),
                ("hw4", 3))}

    def policy_line(swap):
        for report in reports.values():
            report["lost_support_s"] = swap
        return next(x for x in _table(paper_table, reports).splitlines()
                    if x.startswith("Policy:"))
    assert "after a lost support (`lost_support_s`): 0.5 s. MuJoCo" in policy_line(0.5)
    assert "after a lost support (`lost_support_s`): off. MuJoCo" in policy_line(0.0)
