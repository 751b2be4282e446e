"""`brachia experiment all`: the paper's table beside ours, every row with its command, as
one Markdown page and one JSON (brachia_cli/analysis/paper_table.py). The trials are faked
here except in the last two tests; the fixtures are built in tmp_path."""

import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
from click.testing import CliRunner
from rich.console import Console

from brachia_cli.analysis import paper_table
from brachia_cli.cli import cli
from brachia_cli.errors import BrachiaError

ROWS = ("flat400, bars reached", "perturbed, bars reached and re-grasps",
        "incline5, reach success", "circular36, reach success", "hw4 in simulation",
        "hw4 over the HIL CAN path", "left- vs right-hand reach success", "falls",
        "time per bar")
OPTIONS = ("--policy", "--engine", "--out", "--json", "--json-dir", "--threads",
           "--runs-dir", "--no-hil", "--no-figures", "--reuse", "--quick")


def run(*args):
    return CliRunner().invoke(cli, list(args))


def _report(name, engine, bars, attempts=(0, 0), successes=(0, 0), fell=False):
    """An experiment report as `brachia experiment --json` writes it (the fields used)."""
    episodes = [{"bars_reached": b, "fell": fell} for b in bars]
    att, succ = sum(attempts), sum(successes)
    return {"policy": "policies/default/checkpoints/latest.pt", "policy_iteration": 7,
            "seconds": 120.0, "per_episode": episodes, "experiment": name, "engine": engine,
            "shown": f"brachia experiment {name} --engine {engine} --policy default",
            "total": {"episodes": len(bars), "reach_attempts": att, "reach_successes": succ,
                      "misses": att - succ, "regrasps": 0, "falls": fell * len(bars),
                      "time_per_bar_s_mean": 3.0 if sum(bars) else None,
                      "left_reach_attempts": attempts[0], "left_reach_successes": successes[0],
                      "right_reach_attempts": attempts[1],
                      "right_reach_successes": successes[1]}}


def _data(reports, hil=None, quick=False, figures=None, out_dir="j"):
    meta = {"command": "brachia experiment all", "date": "today", "commit": "abc",
            "machine": "x86_64", "json_dir": "j", "wall_min": 1.0, "out_dir": out_dir}
    return paper_table.table_data(reports, hil, meta, quick, figures)


def _rows(page: str) -> dict[str, str]:
    return {line.split(" | ")[0].lstrip("| "): line for line in page.splitlines()
            if line.startswith("| ")}


def _row(rows: dict[str, str], start: str) -> str:
    return rows[next(r for r in rows if r.startswith(start))]


SHORTFALL = {
    ("flat400", "mujoco"): _report("flat400", "mujoco", [0] * 10),
    ("perturbed", "mujoco"): _report("perturbed", "mujoco", [0] * 10),
    ("incline5", "mujoco"): _report("incline5", "mujoco", [12], (14, 16), (13, 16)),
    ("circular36", "mujoco"): _report("circular36", "mujoco", [0, 0, 0]),
    ("hw4", "mujoco"): _report("hw4", "mujoco", [3, 3, 3]),
}
HIL_STOPPED = {"command": "brachia deploy --hil --course hw4", "phases_completed": 0,
               "phases_paper": 3, "phases_commanded": 3, "policy_s": 0.5, "exit_code": 1,
               "outcome": "safety stop", "safety": "torque limit: l_shoulder_pitch"}


# ------------------------------------------------------------------ the page
def test_figures_not_reached_are_said_plainly_and_reached_ones_are_not():
    page = paper_table.render_markdown(_data(SHORTFALL, HIL_STOPPED))
    rows = _rows(page)
    assert "0 of 10 trials > 30 bars (paper: 10 of 10)" in _row(rows, "flat400")
    incline = _row(rows, "incline5")
    assert "29/30 (96.7 %)" in incline and "reached" in incline and "not reached" not in incline
    assert "no reach attempted (paper: 91 of 100" in _row(rows, "circular36")
    assert "not reached**: 0 of 3 phases completed" in _row(rows, "hw4 over")
    hands = _row(rows, "left-")
    assert "left 13/14 (92.9 %)" in hands and "right 16/16 (100.0 %)" in hands
    assert all("not run (--engine)" in line for r, line in rows.items()
               if not r.startswith(("figure", "---", "hw4 over")))  # no PyBullet reports
    assert "QUICK" not in page


def test_the_json_holds_each_cell_with_its_verdict_and_renders_the_same_page(tmp_path):
    data = _data(SHORTFALL, HIL_STOPPED)
    fixture = tmp_path / "paper.json"
    fixture.write_text(json.dumps(data))
    read = json.loads(fixture.read_text())
    assert paper_table.render_markdown(read) == paper_table.render_markdown(data)
    verdicts = {row["figure"].split(",")[0]: row["cells"]["mujoco"]["reached"]
                for row in read["rows"]}
    assert verdicts == {"flat400": False, "perturbed": None, "incline5": True,
                        "circular36": False, "hw4 in simulation": True,
                        "hw4 over the HIL CAN path": False, "left- vs right-hand reach "
                        "success (all experiments above)": None,
                        "falls (trials that fell / trials)": None,
                        "time per bar (mean over trials that reached one)": None}
    assert all(row["cells"]["pybullet"]["reached"] is None for row in read["rows"])
    assert [r["commands"] for r in read["rows"][:5]] == [
        [SHORTFALL[name, "mujoco"]["shown"]] for name in paper_table.EXPERIMENT_ORDER]


def test_the_quick_banner_names_only_what_ran():
    page = paper_table.render_markdown(_data(SHORTFALL, quick=True))
    banner = page.splitlines()[0]
    assert banner.startswith("> **QUICK (not the paper's trial counts)**: every experiment")
    assert "HIL" not in banner and "figures" not in banner
    assert "the HIL 0.5 s" in paper_table.render_markdown(_data(SHORTFALL, HIL_STOPPED, True))


def test_the_policy_line_says_the_swap_rule_the_reports_ran_under():
    reports = {(name, "mujoco"): _report(name, "mujoco", [1] * n) for name, n in
               (("flat400", 10), ("perturbed", 10), ("incline5", 1), ("circular36", 3),
                ("hw4", 3))}

    def policy_line(swap):
        for report in reports.values():
            report["lost_support_s"] = swap
        return next(x for x in paper_table.render_markdown(_data(reports)).splitlines()
                    if x.startswith("Policy:"))
    assert "after a lost support (`lost_support_s`): 0.5 s. MuJoCo" in policy_line(0.5)
    assert "after a lost support (`lost_support_s`): off. MuJoCo" in policy_line(0.0)


# ------------------------------------------------------------------ the figures
def _figures(json_dir, fell=False, video="run_flat400.mp4"):
    """What `run_figures` returns, for a flat400 episode of 3 bars."""
    paths = paper_table.FigurePaths.under(json_dir)
    steps = paper_table.figure_steps("default", paths, False)
    return {"course": "flat400", "engine": "mujoco", "seconds": 30.0,
            "episode": {"bars_reached": 3, "fell": fell, "duration_s": 12.34 if fell else 30},
            "eval_json": str(paths.eval_json), "torso": str(paths.torso),
            "snapshots": str(paths.snapshots), "video": str(json_dir / video),
            "commands": {name: step.shown for name, step in steps.items()}}


def test_figures_section_links_each_figure_from_the_page_with_its_command():
    reports = {(name, "mujoco"): _report(name, "mujoco", [3]) for name in
               paper_table.EXPERIMENT_ORDER}
    figures = _figures(Path("results/paper"))
    page = paper_table.render_markdown(_data(reports, figures=figures, out_dir="results"))
    assert page.index("| figure | paper |") < page.index("## Figures")
    section = page[page.index("## Figures"):]
    for link in ("paper/torso_positions_flat400.png", "paper/snapshots_flat400.png",
                 "paper/run_flat400.mp4", "paper/eval_flat400_traces.json"):
        assert f"]({link})" in section, link
    assert ("`brachia eval --policy default --course flat400 --engine mujoco --episodes 1 "
            "--seconds 30 --traces results/paper/traces_flat400 --json "
            "results/paper/eval_flat400_traces.json`") in section
    assert ("`brachia plot trace results/paper/traces_flat400/episode_000.npz -o "
            "results/paper/torso_positions_flat400.png`") in section
    assert ("`MUJOCO_GL=egl brachia render results/paper/traces_flat400/episode_000.npz "
            "-o results/paper/snapshots_flat400.png --video "
            "results/paper/run_flat400.mp4 --frames 8`") in section
    assert "reached 3 bars and did not fall in its 30 s" in section
    assert "## Figures" not in paper_table.render_markdown(_data(reports, out_dir="results"))


def test_figures_say_what_the_eval_episode_shows_as_its_report_says(tmp_path):
    figures = _figures(tmp_path / "json", fell=True, video="run_flat400.gif")
    figures["episode"]["bars_reached"] = 1
    section = "\n".join(paper_table.figures_section(figures, tmp_path))
    assert "reached 1 bar and fell after 12.3 s" in section and "did not fall" not in section
    assert "](json/run_flat400.gif)" in section  # the GIF `brachia render` wrote instead


#: stands in for `brachia` in the subprocess steps: logs its argv and MUJOCO_GL, writes what
#: the real command would (FAKE_FAIL: exit FAKE_EXIT or 1 in that command; FAKE_SILENT:
#: write nothing)
FAKE_BRACHIA = """
import json, os, sys
from pathlib import Path

argv = sys.argv[1:]
with open(os.environ["FAKE_LOG"], "a") as log:
    log.write(json.dumps({"argv": argv, "MUJOCO_GL": os.environ.get("MUJOCO_GL")}) + "\\n")
if argv[0] == os.environ.get("FAKE_FAIL"):
    print("boom: no renderer")
    sys.exit(int(os.environ.get("FAKE_EXIT", "1")))
if argv[0] == os.environ.get("FAKE_SILENT"):
    sys.exit(0)


def out(flag):
    return Path(argv[argv.index(flag) + 1])


if argv[0] == "render":
    out("-o").write_bytes(b"png")
    out("--video").write_bytes(b"mp4")
elif argv[0] == "deploy":  # a header, two policy cycles hanging still, the stop
    names = json.loads(os.environ["FAKE_JOINTS"])
    cycle = {"q": [0.0] * len(names), "qd": [0.0] * len(names),
             "imu_quat": [1.0, 0.0, 0.0, 0.0], "phase": 1, "stage": "policy"}
    records = [{"header": True, "joint_names": names}, {**cycle, "t": 0.0},
               {**cycle, "t": 0.5}, {"event": "stopped", "outcome": "finished", "t": 0.5}]
    out("--log").write_text("".join(json.dumps(r) + "\\n" for r in records))
    print("stopped: finished")
    sys.exit(int(os.environ.get("FAKE_EXIT", "0")))
"""


@pytest.fixture
def fake_brachia(tmp_path, monkeypatch, robot):
    """`brachia` replaced by FAKE_BRACHIA, the in-process figure steps by stand-ins that
    log themselves alike; returns a function giving the calls so far."""
    script, log = tmp_path / "fake_brachia.py", tmp_path / "calls.jsonl"
    script.write_text(FAKE_BRACHIA)
    monkeypatch.setattr(paper_table, "_brachia", lambda: [sys.executable, str(script)])
    monkeypatch.setenv("FAKE_LOG", str(log))
    monkeypatch.setenv("FAKE_JOINTS", json.dumps(list(robot.joint_names)))
    monkeypatch.delenv("MUJOCO_GL", raising=False)

    def logged(step):
        with log.open("a") as f:
            f.write(json.dumps({"argv": [step], "MUJOCO_GL": os.environ.get("MUJOCO_GL")})
                    + "\n")

    def record(policy, robot, paths, seconds, threads):
        logged("eval")
        paths.traces.mkdir(parents=True, exist_ok=True)
        paths.trace.write_bytes(b"npz")
        return {"seconds": seconds,
                "per_episode": [{"bars_reached": 2, "fell": True, "duration_s": 7.46}]}

    def plot(traces, out):
        logged("plot")
        Path(out).write_bytes(b"png")

    monkeypatch.setattr(paper_table, "record_figure_episode", record)
    monkeypatch.setattr(paper_table, "plot_torso_positions", plot)

    def calls():
        lines = log.read_text().splitlines() if log.is_file() else []
        return [json.loads(line) for line in lines]
    return calls


def _settings(tmp_path, **kwargs):
    out = tmp_path / "paper.md"
    return paper_table.PaperTableSettings(out=out, json_path=out.with_suffix(".json"),
                                          json_dir=tmp_path / "json", **kwargs)


POLICY = SimpleNamespace(path=Path("policies/default/checkpoints/latest.pt"), iteration=7)
QUIET = Console(quiet=True)


def test_figures_run_eval_plot_render_in_order_with_egl_only_for_render(tmp_path, fake_brachia,
                                                                        robot):
    settings = _settings(tmp_path, quick=True)
    figures = paper_table.run_figures(settings, POLICY, robot, QUIET)
    calls = fake_brachia()
    assert [c["argv"][0] for c in calls] == ["eval", "plot", "render"]
    assert [c["MUJOCO_GL"] for c in calls] == [None, None, "egl"]
    assert "MUJOCO_GL" not in os.environ  # set for the render process only
    json_dir = settings.json_dir
    assert calls[2]["argv"][:2] == ["render",
                                    str(json_dir / "traces_flat400" / "episode_000.npz")]
    assert calls[2]["argv"][-2:] == ["--frames", "8"]
    assert figures["episode"]["bars_reached"] == 2 and figures["seconds"] == 0.5
    assert figures["video"] == str(json_dir / "run_flat400.mp4")
    assert figures["commands"]["render"].startswith("MUJOCO_GL=egl brachia render ")
    assert "--episodes 1 --seconds 0.5 --traces" in figures["commands"]["eval"]  # --quick
    report = json.loads((json_dir / "eval_flat400_traces.json").read_text())
    assert report["wall_s"] >= 0 and report["command"] == figures["commands"]["eval"]
    assert (json_dir / "snapshots_flat400.txt").read_text().startswith("$ MUJOCO_GL=egl")
    assert "--seconds 30 " in " ".join(paper_table.figure_steps(
        None, paper_table.FigurePaths.under(json_dir), False)["eval"].argv) + " "


def test_figures_reuse_keeps_what_exists_and_reruns_what_reads_a_rerun(tmp_path, fake_brachia,
                                                                       robot):
    settings = _settings(tmp_path, quick=True)
    reuse = _settings(tmp_path, quick=True, reuse=True)
    paper_table.run_figures(settings, POLICY, robot, QUIET)
    paper_table.run_figures(reuse, POLICY, robot, QUIET)
    assert len(fake_brachia()) == 3  # all three reused
    (settings.json_dir / "run_flat400.mp4").unlink()
    paper_table.run_figures(reuse, POLICY, robot, QUIET)
    assert [c["argv"][0] for c in fake_brachia()[3:]] == ["render"]
    (settings.json_dir / "traces_flat400" / "episode_000.npz").unlink()
    paper_table.run_figures(reuse, POLICY, robot, QUIET)
    assert [c["argv"][0] for c in fake_brachia()[4:]] == ["eval", "plot", "render"]
    paper_table.run_figures(settings, POLICY, robot, QUIET)
    assert len(fake_brachia()) == 10  # without --reuse everything runs again


def test_a_failing_figure_step_is_one_line_naming_it(tmp_path, fake_brachia, monkeypatch,
                                                     robot):
    settings = _settings(tmp_path, quick=True)
    monkeypatch.setenv("FAKE_FAIL", "render")
    with pytest.raises(paper_table.CommandFailed) as failed:
        paper_table.run_figures(settings, POLICY, robot, QUIET)
    message = str(failed.value)
    assert message.startswith("`MUJOCO_GL=egl brachia render ") and "\n" not in message
    assert "failed (exit 1): boom: no renderer" in message
    monkeypatch.delenv("FAKE_FAIL")

    def draws_nothing(traces, out):
        pass
    monkeypatch.setattr(paper_table, "plot_torso_positions", draws_nothing)
    with pytest.raises(paper_table.CommandFailed, match=r"^`brachia plot trace .* wrote no "
                       r".*torso_positions_flat400\.png$"):
        paper_table.run_figures(settings, POLICY, robot, QUIET)


# ------------------------------------------------------------------ the HIL row
def test_the_hil_row_runs_deploy_and_reads_its_log(tmp_path, fake_brachia, monkeypatch, robot):
    settings = _settings(tmp_path)
    hil = paper_table.run_hil(settings, POLICY, robot, QUIET)
    argv = fake_brachia()[0]["argv"]
    assert argv[:4] == ["deploy", "--hil", "--course", "hw4"]
    assert argv[argv.index("--duration") + 1] == "7.5"  # three phases of 2.5 s
    assert hil["exit_code"] == 0 and hil["phases_paper"] == 3 and hil["outcome"] == "finished"
    assert hil["phases_commanded"] == 1 and hil["policy_s"] == 0.5
    assert (settings.json_dir / "hil_hw4.jsonl.gz").is_file()
    assert not (settings.json_dir / "hil_hw4.jsonl").exists()
    assert json.loads((settings.json_dir / "hil_hw4.json").read_text()) == hil
    assert hil["policy"] == str(POLICY.path) and "commit" in hil  # stamped as every report
    monkeypatch.setenv("FAKE_FAIL", "deploy")
    monkeypatch.setenv("FAKE_EXIT", "2")  # a setup error: no row to read
    with pytest.raises(paper_table.CommandFailed, match=r"^`brachia deploy --hil .* failed "
                       r"\(exit 2\)"):
        paper_table.run_hil(settings, POLICY, robot, QUIET)


# ------------------------------------------------------------------ the command
def test_experiment_lists_the_papers_five_then_all():
    out = run("experiment", "--help").output
    commands = out[out.index("Commands:"):].split()
    names = [w for w in commands if w in (*paper_table.EXPERIMENT_ORDER, "all")]
    assert names == [*paper_table.EXPERIMENT_ORDER, "all"]


def test_experiment_help_imports_no_heavy_library():
    from test_startup import HEAVY, PROBE

    for args in (["experiment", "--help"], ["experiment", "all", "--help"]):
        out = subprocess.run([sys.executable, "-c", PROBE.format(heavy=HEAVY), *args],
                             capture_output=True, text=True, check=True).stdout
        assert json.loads(out.strip().splitlines()[-1]) == [], args


def test_experiment_all_help_lists_its_options():
    result = run("experiment", "all", "--help")
    assert result.exit_code == 0
    for option in OPTIONS:
        assert f"{option} " in result.output, option
    assert "[mujoco|pybullet]" in result.output


@pytest.fixture
def fake_trials(monkeypatch):
    """No physics: each experiment returns a fixture report (flat400 all the way); returns
    the list of experiments run."""
    ran = []

    def experiment(name, policy, robot, engine, episodes=None, seconds=None, threads=0,
                   on_step=None):
        ran.append((name, engine, episodes, seconds))
        report = _report(name, engine, [40] if name == "flat400" else [3], (2, 2), (1, 2))
        report.pop("shown")
        # as run_experiment marks its report (brachia_cli/evaluation/experiments.py)
        return {**report, "lost_support_s": 0.5, "policy": str(POLICY.path),
                "as_paper": episodes is None and seconds is None}

    monkeypatch.setattr(paper_table, "run_experiment", experiment)
    monkeypatch.setattr(paper_table, "load_policy", lambda policy, robot, runs_dir: POLICY)
    return ran


def test_all_writes_the_page_and_its_json_every_row_with_its_command(tmp_path, fake_trials):
    out = tmp_path / "site" / "paper.md"
    result = run("experiment", "all", "--no-hil", "--no-figures", "--out", str(out))
    assert result.exit_code == 0, result.output
    assert f"wrote {out} and {out.with_suffix('.json')}" in result.output
    page, data = out.read_text(), json.loads(out.with_suffix(".json").read_text())
    assert page == paper_table.render_markdown(data)
    assert f"Generated by `brachia experiment all --engine mujoco --engine pybullet --out {out}" \
           f" --no-hil --no-figures` on " in page
    body = [line for line in page.splitlines() if line.startswith("| ")][1:]
    assert [r for r in ROWS if r != "hw4 over the HIL CAN path"] == [
        next(r for r in ROWS if line.startswith(f"| {r}")) for line in body]
    assert len(fake_trials) == 10 and {e for _, e, _, _ in fake_trials} == {"mujoco",
                                                                              "pybullet"}
    evidence = out.with_suffix("")
    for name in paper_table.EXPERIMENT_ORDER:
        for engine in ("mujoco", "pybullet"):
            report = evidence / f"experiment_{name}_{engine}.json"
            command = (f"brachia experiment {name} --engine {engine} --json {report}")
            assert json.loads(report.read_text())["command"] == command
            assert f"`{command}`" in page
            assert data["experiments"][name][engine] == str(report)
    assert "reached: 1 of 1 trials > 30 bars" in _row(_rows(page), "flat400")
    assert data["hil"] is None and data["figures"] is None


def test_reuse_keeps_the_reports_already_there_and_quick_says_so(tmp_path, fake_trials):
    out = tmp_path / "paper.md"
    args = ["experiment", "all", "--engine", "mujoco", "--no-hil", "--no-figures", "--quick",
            "--out", str(out)]
    assert run(*args).exit_code == 0
    assert fake_trials == [(name, "mujoco", 1, 0.5) for name in paper_table.EXPERIMENT_ORDER]
    first = out.read_text()
    result = run(*args, "--reuse")
    assert result.exit_code == 0 and len(fake_trials) == 5  # nothing ran again
    assert result.output.count("reusing ") == 5
    assert _rows(out.read_text()) == _rows(first)
    assert first.startswith("> **QUICK (not the paper's trial counts)**")
    assert "--episodes 1 --seconds 0.5" in _row(_rows(first), "hw4 in simulation")


def test_reuse_measures_again_what_was_made_for_other_trial_counts(tmp_path, fake_trials):
    """A --quick report is not kept for a run at the paper's trial counts."""
    out = tmp_path / "paper.md"
    args = ["experiment", "all", "--engine", "mujoco", "--no-hil", "--no-figures",
            "--out", str(out)]
    assert run(*args, "--quick").exit_code == 0
    result = run(*args, "--reuse")
    assert result.exit_code == 0 and result.output.count("not reusing ") == 5
    assert fake_trials[5:] == [(name, "mujoco", None, None)
                               for name in paper_table.EXPERIMENT_ORDER]
    assert not out.read_text().startswith("> **QUICK")


def test_the_header_command_asks_for_the_same_run(tmp_path, monkeypatch):
    asked = []
    monkeypatch.setattr(paper_table, "make_paper_table",
                        lambda settings, console: asked.append(settings) or SimpleNamespace(
                            out=settings.out, json_path=settings.json_path))
    out = tmp_path / "p.md"
    assert run("experiment", "all", "--engine", "pybullet", "--out", str(out),
               "--json-dir", str(tmp_path / "ev"), "--threads", "2", "--policy", "mine",
               "--no-hil", "--reuse").exit_code == 0
    assert asked[0].json_path == tmp_path / "p.json" and asked[0].engines == ("pybullet",)
    assert run(*asked[0].argv()).exit_code == 0
    assert asked[1] == asked[0]


def test_a_failing_experiment_is_one_line_naming_its_command(tmp_path, fake_trials,
                                                             monkeypatch):
    def broken(name, *args, **kwargs):
        raise BrachiaError("course perturbed: a bar is missing")
    monkeypatch.setattr(paper_table, "run_experiment", broken)
    out = tmp_path / "paper.md"
    result = run("experiment", "all", "--engine", "mujoco", "--out", str(out))
    assert result.exit_code == 2
    error = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert error == [f"error: `brachia experiment flat400 --engine mujoco --json "
                     f"{tmp_path / 'paper' / 'experiment_flat400_mujoco.json'}` failed: "
                     "course perturbed: a bar is missing"]
    assert not out.exists() and not out.with_suffix(".json").exists()


def test_a_bad_policy_is_one_line_and_nothing_runs(tmp_path):
    out = tmp_path / "paper.md"
    result = run("experiment", "all", "--policy", str(tmp_path / "nope.pt"), "--out", str(out))
    assert result.exit_code == 2 and "no policy" in result.output
    assert result.output.count("\n") <= 3 and "Traceback" not in result.output
    assert not out.exists() and not (tmp_path / "paper").exists()


# ------------------------------------------------------------------ real trials
def test_quick_all_in_one_engine_runs_the_shipped_policy(tmp_path):
    """End to end with the real trials, 0.5 s each (about 10 s on two cores)."""
    out = tmp_path / "paper.md"
    result = run("experiment", "all", "--quick", "--engine", "mujoco", "--no-hil",
                 "--no-figures", "--out", str(out))
    assert result.exit_code == 0, result.output
    page = out.read_text()
    report = json.loads((tmp_path / "paper" / "experiment_flat400_mujoco.json").read_text())
    assert report["as_paper"] is False and report["total"]["episodes"] == 1
    assert f"(iteration {report['policy_iteration']})" in page
    assert len([line for line in page.splitlines() if line.startswith("| ")]) == 1 + 8


@pytest.mark.slow  # the HIL and the render in their own processes, about a minute
def test_quick_table_has_every_row_and_its_command_with_the_shipped_policy(tmp_path):
    out, json_dir = tmp_path / "paper.md", tmp_path / "json"
    result = run("experiment", "all", "--quick", "--out", str(out), "--json-dir",
                 str(json_dir))
    assert result.exit_code == 0, result.output
    page = out.read_text()
    assert page.startswith("> **QUICK (not the paper's trial counts)**")
    assert "| figure | paper | MuJoCo | PyBullet | command(s) |" in page
    body = [line for line in page.splitlines() if line.startswith("| ")][1:]
    assert len(body) == len(ROWS)
    for row, line in zip(ROWS, body, strict=True):
        assert line.startswith(f"| {row}"), line
        assert "`brachia " in line or paper_table.EVERY_EXPERIMENT in line
        assert "not run" not in line
    assert "--episodes 1 --seconds 0.5" in page and "deploy --hil --course hw4" in page
    assert (json_dir / "hil_hw4.jsonl.gz").is_file()
    assert json.loads((json_dir / "hil_hw4.json").read_text())["phases_paper"] == 3
    section = page[page.index("## Figures"):]
    assert "--course flat400 --engine mujoco --episodes 1 --seconds 0.5 --traces" in section
    links = [part.split(")")[0] for part in section.split("](")[1:]]
    assert {Path(link).name for link in links} == {
        "eval_flat400_traces.json", "torso_positions_flat400.png", "snapshots_flat400.png",
        "run_flat400.mp4"}
    assert all((out.parent / link).is_file() for link in links), links
    episode = json.loads((json_dir / "eval_flat400_traces.json").read_text())["per_episode"][0]
    assert f"reached {episode['bars_reached']} bar" in section
