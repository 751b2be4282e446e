"""What a new user meets first: the progress line at 80 columns and piped, the first ETA,
bench's table and legend, and one-line usage errors (time injected, never measured)."""

import importlib
import io
import re

import pytest
from click.testing import CliRunner
from rich.console import Console

from brachia_cli.cli import cli
from brachia_cli.progress import Reporter, report_progress

TRAINING_FIELDS = {"stage": "1", "samples/s": "155", "reward": "-75.98", "bars": "0.00",
                   "pass w1-w5": "0.00 0.00 0.00 0.00 0.00"}
_CONTROL = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")


def run(*args):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def screen_lines(text: str) -> list[str]:
    """The lines a terminal shows for ``text``: cursor moves gone, one piece per redraw."""
    return [part for part in re.split(r"[\r\n]", _CONTROL.sub("", text)) if part.strip()]


class Clock:
    """Seconds that move only when the test says so."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def terminal(width: int | None = 80) -> Console:
    return Console(file=io.StringIO(), force_terminal=True, width=width)


def timed_reporter(console, title="wgrl-quick-s1", total=1500, unit="it", startup=30.0,
                   step=2.5, steps=5, fields=TRAINING_FIELDS):
    """A reporter that has seen ``steps`` updates: the first after ``startup`` seconds,
    the next ones ``step`` seconds apart."""
    clock = Clock()
    reporter = Reporter(console, title, total, unit, 0, 10, False, clock=clock)
    for i in range(1, steps + 1):
        clock.now += startup if i == 1 else step
        reporter.update(i, fields)
    return reporter


@pytest.mark.parametrize("width", [80, 60])
def test_the_live_line_keeps_name_iteration_elapsed_and_eta_at_the_terminals_width(width):
    line = timed_reporter(terminal(width)).line(width)
    assert len(line) <= width, line
    for essential in ("wgrl-quick-s1", "it 5/1500", "elapsed 0:40", "ETA 1:02:18"):
        assert essential in line, line
    assert "stage 1" in line


def test_the_live_line_shows_more_fields_and_a_bar_where_there_is_room():
    reporter = timed_reporter(terminal(160))
    assert "pass w1-w5" not in reporter.line(80)
    wide = reporter.line(160)
    assert all(f"{k} {v}" in wide for k, v in TRAINING_FIELDS.items()) and "━" in wide


def test_a_long_run_name_is_shortened_before_the_count_or_the_times_are_lost():
    line = timed_reporter(terminal(), title="a-very-long-run-name-" * 4).line(80)
    assert len(line) <= 80 and "…" in line
    assert "it 5/1500" in line and "elapsed" in line and "ETA" in line


def test_the_terminal_shows_lines_no_wider_than_80_columns_with_columns_set(monkeypatch):
    monkeypatch.setenv("COLUMNS", "80")
    console = terminal(width=None)
    clock = Clock()
    with report_progress(console, "wgrl-quick-s1", 1500, unit="it", clock=clock) as reporter:
        for i in range(1, 6):
            clock.now += 2.5
            reporter.update(i, TRAINING_FIELDS)
    lines = screen_lines(console.file.getvalue())
    assert lines and max(len(line) for line in lines) <= 80, lines
    assert "wgrl-quick-s1" in lines[-1] and "it 5/1500" in lines[-1] and "ETA" in lines[-1]


def test_training_at_80_columns_shows_run_iteration_elapsed_and_eta(tmp_path, monkeypatch):
    console = terminal(80)
    monkeypatch.setattr(importlib.import_module("brachia_cli.commands.train"), "console",
                        console)
    result = run("train", "--num-envs", "2", "--engine", "mujoco", "--iterations", "1",
                 "--runs-dir", str(tmp_path), "--run-name", "wgrl-quick-s1")
    assert result.exit_code == 0, result.output
    progress = [line for line in screen_lines(console.file.getvalue())
                if line.startswith("wgrl-quick-s1 ")]  # not the summary: that may wrap
    assert progress and max(len(line) for line in progress) <= 80, progress
    assert "it 1/1" in progress[-1], progress
    assert "elapsed" in progress[-1] and "ETA 0:00" in progress[-1]


def test_a_piped_run_prints_plain_whole_lines_every_n_steps():
    console = Console(file=io.StringIO(), width=80)  # not a terminal
    clock = Clock()
    with report_progress(console, "eval flat400 in mujoco", 30, unit="step", every=10,
                         clock=clock) as reporter:
        for i in range(1, 31):
            clock.now += 0.5
            reporter.update(i, {"episodes": "0/10", "bars so far": str(i),
                                "note": "a field long enough to pass 80 columns " * 2})
    lines = console.file.getvalue().splitlines()
    assert [line.split()[5] for line in lines] == ["1/30", "11/30", "21/30", "30/30"]
    assert "\x1b" not in console.file.getvalue()
    assert all("note a field long" in line for line in lines)  # nothing laid out or cut
    assert lines[0].endswith("ETA -") and lines[-1].endswith("ETA 0:00")


def test_a_piped_run_that_ends_early_still_prints_its_last_state():
    console = Console(file=io.StringIO(), width=80)
    with report_progress(console, "eval hw4", 300, unit="step", every=100,
                         clock=Clock()) as reporter:
        for i in range(1, 151):  # every episode over at step 150
            reporter.update(i, {"episodes": f"{i // 150}/4"})
    lines = console.file.getvalue().splitlines()
    assert [line.split()[3] for line in lines] == ["1/300", "101/300", "150/300"]
    assert "episodes 1/4" in lines[-1]


def test_the_first_eta_leaves_out_the_start_up():
    """Evaluation: 12 s of start-up before step 1, then 10 ms a step. Timed from the
    start, the first ETA read 5 hours; it is none until steps after the first are timed,
    then the pace of those steps."""
    clock = Clock()
    console = Console(file=io.StringIO(), width=200)
    reporter = Reporter(console, "eval flat400 in mujoco", 1500, "step", 0, 1, False,
                        clock=clock)
    etas = []
    for i in range(1, 6):
        clock.now += 12.0 if i == 1 else 0.01
        reporter.update(i, {"episodes": "0/10"})
        etas.append(reporter.line().split("ETA ")[-1])
    assert etas[:2] == ["-", "-"]
    assert etas[2:] == ["0:15", "0:15", "0:15"]  # 1497 steps x 10 ms
    assert "elapsed 0:12" in reporter.line()  # the elapsed time keeps the start-up


def test_a_resumed_run_times_its_pace_from_its_first_new_iteration():
    clock = Clock()
    reporter = Reporter(Console(file=io.StringIO()), "r", 100, "it", 90, 1, False,
                        clock=clock)
    for i, t in ((91, 20.0), (92, 21.0), (93, 22.0)):
        clock.now = t
        reporter.update(i, {})
    assert reporter.line().endswith("ETA 0:07")  # 7 left at 1 s each


def _bench_record(engine="pybullet", num_envs=1024):
    seconds = {"physics": 1.0, "rewards": 0.1}
    return {
        "case": {"engine": engine, "num_envs": num_envs, "workers": 16, "threads": 0,
                 "learn_threads": 0, "steps": 100, "iterations": 3, "seed": 0,
                 "device": "cpu"},
        "plan": {"workers": 16, "torch_learn": 8, "physics_threads": 16,
                 "envs_per_client": 16},
        "bare": {"env_steps_per_s": 123456.0, "physics_only_env_steps_per_s": 234567.0,
                 "seconds": seconds},
        "bare_moving": {"env_steps_per_s": 111111.0, "seconds": seconds},
        "task": {"env_steps_per_s": 99999.0, "seconds": seconds},
        "train": {"samples_per_s": 55555.0, "samples": 73728, "update_ms_per_sample": 0.012,
                  "seconds": {**seconds, "update": 0.5}},
        "ratios": {"task_over_bare": 0.81, "task_over_bare_moving": 0.9,
                   "train_over_task": 0.56},
        "peak_memory_mb": 12345.0, "memory_per_env_mb": 1.25,
    }


def test_bench_table_fits_80_columns_with_whole_headers_and_a_legend(monkeypatch):
    from brachia_cli.release import bench as lib

    command = importlib.import_module("brachia_cli.commands.bench")

    monkeypatch.setattr(lib, "run_isolated", lambda case, timeout=None: _bench_record())
    monkeypatch.setattr(command.console, "width", 80)
    result = run("bench", "--case", "pybullet:1024:16")
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert max(len(line) for line in lines) <= 80, result.output
    table = result.output.split("└")[0]
    assert "…" not in table and "123456" in table and "81%" in table
    for header in ("engine", "envs", "w/l", "bare", "task", "train", "peak"):
        assert header in table
    for key, _ in command.COLUMNS:
        assert f"{key}: {lib.LEGEND[key]}" in lines, key
    assert "env-steps/s" in lib.LEGEND["bare"] and "MiB" in lib.LEGEND["peak MB"]


def test_the_bench_markdown_has_the_same_legend():
    from brachia_cli.release import bench as lib

    report = {"command": "brachia bench", "commit": "abc", "date": "2026-12-24",
              "machine": {"cpu": "x", "cores": 2, "memory_gb": 8,
                          "load_average_at_start": [0.1, 0.2, 0.3]},
              "versions": {"mujoco": "3"}, "results": [_bench_record("mujoco", 64)]}
    md = lib.markdown(report)
    header = next(line for line in md.splitlines() if line.startswith("| engine |"))
    assert [c.strip() for c in header.strip("|").split("|")] == list(lib.MARKDOWN_COLUMNS)
    for column in lib.MARKDOWN_COLUMNS:
        assert f"- `{column}`: {lib.LEGEND[column]}" in md


@pytest.mark.parametrize("args,named", [
    (["train", "--num-envs", "0"], "'--num-envs': 0 is not in the range x>=1"),
    (["bench", "--num-envs", "0"], "'--num-envs': 0 is not in the range x>=1"),
    (["ablate", "--num-envs", "0"], "'--num-envs': 0 is not in the range x>=1"),
    (["sim2sim", "--engine", "nosuch"], "no such option '--engine'"),
    (["eval", "--engine", "nosuch"], "'nosuch' is not one of"),
    (["train", "--nums-envs", "3"], "Did you mean '--num-envs'?"),
    (["nosuch"], "no such command 'nosuch'"),
    (["--bogus"], "no such option '--bogus'"),
])
def test_a_usage_error_is_one_red_line_and_exit_2(args, named):
    result = run(*args)
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and named in lines[0], lines
    assert "Usage:" not in result.output and "--help" in lines[0]


def test_a_missing_argument_keeps_the_usage_line_and_help_stays_help():
    result = run("ship")
    assert result.exit_code == 2 and "Usage:" in result.output
    assert "ship [OPTIONS] RUN" in result.output and "Missing argument 'RUN'" in result.output
    result = run("eval", "--help")
    assert result.exit_code == 0 and "--course" in result.output


@pytest.mark.parametrize("command", ["eval", "sim2sim"])
def test_an_unknown_course_is_refused_before_the_policy_loads(command, monkeypatch):
    from brachia_cli.policy import load

    def never(*args, **kwargs):
        raise AssertionError("the policy was loaded before the course was checked")

    monkeypatch.setattr(load, "load_policy", never)
    result = run(command, "--course", "nosuch")
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "unknown course 'nosuch'" in lines[0], lines
