"""The paper's results table beside ours, every row with the command that measured it:
what ``brachia experiment all`` writes (one Markdown page and one JSON of its data).

The rows are the paper's five experiments in each engine (brachia_cli/evaluation/
experiments.py), the hardware course over the HIL CAN path, then both hands' reach success,
the falls and the time per bar over the experiments. After the table come the figures of
one flat400 episode in MuJoCo, like the paper's figure of the MuJoCo courses.

How each is measured:

- An experiment runs in this process, as ``brachia experiment NAME --engine E --json FILE``
  runs it, and its row cites that command.
- The HIL row runs ``brachia deploy --hil --course hw4 --phase auto --duration D --yes
  --log FILE`` in its own process: the deploy path over the virtual CAN bus against the HIL
  simulator (MuJoCo), the phase flipped every 2.5 s so that D covers the paper's three
  reaching phases. The deploy log records commanded phases, not grasps: a phase counts as
  completed when its reaching hook ends it within 8 cm of the next bar's axis, estimated
  from the log by forward kinematics from the IMU and encoders with the support hook as the
  anchor (as ``brachia plot deploy`` does), counted from the start until the first phase
  that is not completed (brachia_cli/deploy/summary.py counts them).
- The figures: one episode's trace, as ``brachia eval --course flat400 --engine mujoco
  --episodes 1 --seconds 30 --traces DIR --json FILE`` records it, and the torso's x, y, z
  against time, as ``brachia plot trace`` draws it, both in this process; the snapshot strip
  and the video as ``MUJOCO_GL=egl brachia render`` in its own process (the renderer is
  chosen before MuJoCo loads; docs/rendering.md).

Every report lands in the evidence folder (``json_dir``): experiment_NAME_ENGINE.json,
hil_hw4.json with the gzipped deploy log beside it, eval_flat400_traces.json with
traces_flat400/ and the three figures, and each subprocess's console output as .txt.
"""

from __future__ import annotations

import gzip
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from rich.console import Console

from brachia_cli.analysis.traces import plot_torso_positions
from brachia_cli.course.resolve import resolve_course
from brachia_cli.deploy.loop import DeployConfig
from brachia_cli.deploy.safety import EXIT_NOT_DISABLED, EXIT_OK, EXIT_SAFETY_STOP
from brachia_cli.deploy.summary import read_records, summarize
from brachia_cli.engines.base import EngineConfig
from brachia_cli.errors import BrachiaError
from brachia_cli.evaluation.evaluate import ATTEMPT_RADIUS, eval_engine_config, evaluate
from brachia_cli.evaluation.experiments import (
    EXPERIMENTS,
    PAPER_ENGINES,
    run_experiment,
    trials,
)
from brachia_cli.policy.load import load_policy
from brachia_cli.policy.runs import results_dir
from brachia_cli.progress import report_progress
from brachia_cli.provenance import commit, machine, write_report
from brachia_cli.robot.model import load_robot
from brachia_cli.task.config import TaskConfig

ENGINE_TITLES = {"mujoco": "MuJoCo", "pybullet": "PyBullet"}
EXPERIMENT_ORDER = tuple(EXPERIMENTS)  # the order of the rows
QUICK_EPISODES, QUICK_SECONDS = 1, 0.5  # --quick: per experiment
QUICK_HIL_DURATION_S = 0.5
#: how long the hook holds the bar for a reach to count, s (the task's, at its policy rate)
HOLD_S = TaskConfig().reach_hold_steps * EngineConfig().policy_dt
HIL_PHASES = 3  # the paper's hardware run: three reaching phases on hw4 (4 bars)
#: the deploy exits the HIL row reads: a normal stop, a safety stop, a disable not confirmed
HIL_RESULT_CODES = (EXIT_OK, EXIT_SAFETY_STOP, EXIT_NOT_DISABLED)
FLAT_BARS = 30  # flat400: the paper's trials each traverse more than 30 bars
INCLINE_REACHES, INCLINE_PAPER = 30, (28, 30)
CIRCULAR_REACHES, CIRCULAR_PAPER = 100, (91, 100)
BANNER = "QUICK (not the paper's trial counts)"
FIGURE_COURSE, FIGURE_ENGINE = "flat400", "mujoco"  # the paper's MuJoCo figures
FIGURE_SECONDS, QUICK_FIGURE_SECONDS = 30.0, 0.5  # the one episode the figures show
FIGURE_FRAMES = 8  # snapshots in the strip
RENDER_ENV = {"MUJOCO_GL": "egl"}  # EGL on Mesa's software rasteriser (docs/rendering.md)
EVERY_EXPERIMENT = "the five `brachia experiment` commands above"


class CommandFailed(BrachiaError):
    """A step that did not produce its report: one line, naming the command."""


@dataclass(frozen=True)
class PaperTableSettings:
    """What ``brachia experiment all`` is asked for; paths as :func:`page_paths` gives."""

    out: Path  # the Markdown page
    json_path: Path  # the page's data
    json_dir: Path  # every report, log and figure
    policy: str | None = None  # as --policy: None is the shipped default
    engines: tuple[str, ...] = PAPER_ENGINES
    threads: int = 0
    runs_dir: str | None = None
    hil: bool = True
    figures: bool = True
    reuse: bool = False
    quick: bool = False

    def argv(self) -> list[str]:
        """The ``brachia`` arguments that ask for exactly this."""
        argv = ["experiment", "all"]
        if self.policy is not None:
            argv += ["--policy", self.policy]
        for engine in self.engines:
            argv += ["--engine", engine]
        argv += ["--out", str(self.out)]
        if self.json_path != default_json_path(self.out):
            argv += ["--json", str(self.json_path)]
        if self.json_dir != default_json_dir(self.out):
            argv += ["--json-dir", str(self.json_dir)]
        if self.threads:
            argv += ["--threads", str(self.threads)]
        if self.runs_dir:
            argv += ["--runs-dir", self.runs_dir]
        argv += [flag for flag, on in (("--no-hil", not self.hil),
                                       ("--no-figures", not self.figures),
                                       ("--reuse", self.reuse), ("--quick", self.quick)) if on]
        return argv


def default_json_path(out: Path) -> Path:
    """The page's data beside it: paper.md -> paper.json."""
    return out.with_suffix(".json") if out.suffix != ".json" else out.with_suffix(".data.json")


def default_json_dir(out: Path) -> Path:
    """The evidence folder beside the page: paper.md -> paper/."""
    return out.with_suffix("") if out.suffix else out.with_name(out.name + "_reports")


def page_paths(checkpoint: Path | None, out: str | Path | None = None,
               json_path: str | Path | None = None, json_dir: str | Path | None = None,
               runs_dir: str | Path | None = None) -> tuple[Path, Path, Path]:
    """The page, its data and the evidence folder: as given, else ``paper.md``,
    ``paper.json`` and ``paper/`` in the policy's results folder (never a committed run or
    a shipped policy: brachia_cli/policy/runs.py; ``checkpoint`` is the policy's, needed
    only without ``out``)."""
    page = Path(out) if out else results_dir(checkpoint, None, runs_dir) / "paper.md"
    return (page, Path(json_path) if json_path else default_json_path(page),
            Path(json_dir) if json_dir else default_json_dir(page))


# ----------------------------------------------------------------------- running
def _brachia() -> list[str]:
    exe = Path(sys.executable).with_name("brachia")
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "brachia_cli.cli"]


def _shown(argv: list[str] | tuple[str, ...], env: dict[str, str] | None = None) -> str:
    prefix = "".join(f"{k}={v} " for k, v in (env or {}).items())
    return prefix + "brachia " + " ".join(argv)


def run_command(argv: list[str], console_path: Path, console: Console, ok_codes=(0,),
                env: dict[str, str] | None = None) -> tuple[int, str, float]:
    """Run ``brachia ARGV`` in its own process (``env``: variables set in its environment
    only), its console output saved to ``console_path``; returns the exit code, the last
    console line and the wall time. Raises :class:`CommandFailed`."""
    shown = _shown(argv, env)
    console.print(f"running: {shown}", highlight=False, soft_wrap=True, markup=False)
    start = time.monotonic()
    try:
        proc = subprocess.run(_brachia() + argv, capture_output=True, text=True,
                              env={**os.environ, **env} if env else None)
    except OSError as exc:
        raise CommandFailed(f"`{shown}` could not start: {exc.strerror or exc}") from exc
    wall = time.monotonic() - start
    output = proc.stdout + proc.stderr
    console_path.parent.mkdir(parents=True, exist_ok=True)
    console_path.write_text(f"$ {shown}\n{output}")
    lines = [line.strip() for line in output.splitlines() if line.strip()]
    last = lines[-1] if lines else "(no output)"
    if proc.returncode not in ok_codes:
        raise CommandFailed(f"`{shown}` failed (exit {proc.returncode}): {last} "
                            f"(output: {console_path})")
    console.print(f"  done in {wall:.0f} s", highlight=False)
    return proc.returncode, last, wall


@contextmanager
def _in_process(shown: str, console: Console):
    """Run the block as ``shown`` would: its error becomes one line naming the command."""
    console.print(f"running: {shown}", highlight=False, soft_wrap=True, markup=False)
    start = time.monotonic()
    try:
        yield
    except CommandFailed:
        raise
    except BrachiaError as exc:
        raise CommandFailed(f"`{shown}` failed: {exc}") from exc
    console.print(f"  done in {time.monotonic() - start:.0f} s", highlight=False)


def _trial_progress(console: Console, title: str, episodes: int, seconds: float):
    """An ``on_step`` callback printing the trials' progress, as ``brachia eval`` does."""
    steps = max(1, int(round(seconds / EngineConfig().policy_dt)))
    block = report_progress(console, title, steps, unit="step", every=max(1, steps // 10),
                            quiet=console.quiet)

    @contextmanager
    def watching():
        with block as reporter:
            def on_step(step, max_steps, done, bars):
                reporter.update(step, {"episodes": f"{done}/{episodes}",
                                       "bars so far": str(bars)})
            yield on_step
    return watching()


def _read_json(path: Path, shown: str) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise CommandFailed(f"`{shown}` left no readable report at {path} ({exc})") from exc


def _reusable(path: Path, shown: str, settings: PaperTableSettings, policy,
              console: Console) -> dict | None:
    """With ``--reuse``, the report already at ``path`` if it was made for this policy and
    with these trial counts (the paper's, or ``--quick``'s); None: measure again."""
    if not (settings.reuse and path.is_file()):
        return None
    report = _read_json(path, shown)
    if (report.get("policy") != str(policy.path)
            or report.get("as_paper") != (not settings.quick)):
        console.print(f"not reusing {path}: made for another policy or trial count",
                      highlight=False, soft_wrap=True)
        return None
    console.print(f"reusing {path}", highlight=False, soft_wrap=True)
    return report


# ------------------------------------------------------------------ experiments
def experiment_argv(name: str, engine: str, settings: PaperTableSettings,
                    json_path: Path) -> list[str]:
    """The ``brachia experiment NAME`` arguments that measure the row's cell."""
    argv = ["experiment", name, "--engine", engine]
    if settings.policy is not None:
        argv += ["--policy", settings.policy]
    argv += ["--json", str(json_path)]
    if settings.quick:
        argv += ["--episodes", str(QUICK_EPISODES), "--seconds", str(QUICK_SECONDS)]
    if settings.threads:
        argv += ["--threads", str(settings.threads)]
    if settings.runs_dir:
        argv += ["--runs-dir", settings.runs_dir]
    return argv


def run_experiments(settings: PaperTableSettings, policy, robot,
                    console: Console) -> dict[tuple[str, str], dict]:
    """Every experiment in every engine of ``settings``, in this process; each report is
    written to the evidence folder (``reuse``: one already there is kept)."""
    reports: dict[tuple[str, str], dict] = {}
    episodes, seconds = (QUICK_EPISODES, QUICK_SECONDS) if settings.quick else (None, None)
    for engine in settings.engines:
        for name in EXPERIMENT_ORDER:
            path = settings.json_dir / f"experiment_{name}_{engine}.json"
            shown = _shown(experiment_argv(name, engine, settings, path))
            report = _reusable(path, shown, settings, policy, console)
            if report is None:
                n, length = trials(name, episodes, seconds)
                start = time.monotonic()
                with _in_process(shown, console), _trial_progress(
                        console, f"experiment {name} in {engine}", n, length) as on_step:
                    report = run_experiment(name, policy, robot, engine, episodes=episodes,
                                            seconds=seconds, threads=settings.threads,
                                            on_step=on_step)
                report["wall_s"] = time.monotonic() - start
                report = write_report(path, report, shown)
            reports[name, engine] = {**report, "shown": shown, "report": str(path)}
    return reports


# ------------------------------------------------------------------------ HIL
def hil_argv(checkpoint: str, log_path: Path, quick: bool) -> list[str]:
    """``brachia deploy --hil`` on hw4, long enough for the paper's three phases."""
    duration = QUICK_HIL_DURATION_S if quick else HIL_PHASES * DeployConfig().auto_period_s
    return ["deploy", "--hil", "--course", "hw4", "--policy", checkpoint, "--phase", "auto",
            "--duration", f"{duration:g}", "--yes", "--log", str(log_path)]


def run_hil(settings: PaperTableSettings, policy, robot, console: Console) -> dict:
    """The HIL row: deploy in its own process, then the phases read from its log (which is
    gzipped beside the report)."""
    report_path = settings.json_dir / "hil_hw4.json"
    log = settings.json_dir / "hil_hw4.jsonl"
    argv = hil_argv(_relative(str(policy.path)), log, settings.quick)
    reused = _reusable(report_path, _shown(argv), settings, policy, console)
    if reused is not None:
        return reused
    log.parent.mkdir(parents=True, exist_ok=True)
    code, last, wall = run_command(argv, settings.json_dir / "hil_hw4.txt", console,
                                   ok_codes=HIL_RESULT_CODES)
    try:
        summary = summarize(read_records(log), robot, resolve_course("hw4").bars,
                            ATTEMPT_RADIUS, HIL_PHASES)
    except BrachiaError as exc:
        raise CommandFailed(f"`{_shown(argv)}`: its log cannot be read: {exc}") from exc
    gz = log.with_name(log.name + ".gz")
    with log.open("rb") as src, gzip.open(gz, "wb") as dst:
        shutil.copyfileobj(src, dst)
    log.unlink()
    report = {"exit_code": code, "last_line": last, "wall_s": wall, "log": str(gz),
              "phases_paper": HIL_PHASES, "policy": str(policy.path),
              "as_paper": not settings.quick, **summary.as_dict()}
    return write_report(report_path, report, _shown(argv))


# ---------------------------------------------------------------------- figures
@dataclass(frozen=True)
class FigureStep:
    """One step of the figures, standing for ``brachia ARGV`` with ``env`` set: it writes
    ``outputs``; ``subprocess`` steps run as that command, the others in this process."""

    argv: tuple[str, ...]
    outputs: tuple[Path, ...]
    env: tuple[tuple[str, str], ...] = ()
    subprocess: bool = False

    @property
    def shown(self) -> str:
        return _shown(list(self.argv), dict(self.env))


@dataclass(frozen=True)
class FigurePaths:
    """Where the figures' steps write, all in the evidence folder."""

    eval_json: Path
    traces: Path
    trace: Path  # the one episode's trace, traces/episode_000.npz
    torso: Path
    snapshots: Path
    video: Path

    @classmethod
    def under(cls, json_dir: Path, course: str = FIGURE_COURSE) -> FigurePaths:
        traces = json_dir / f"traces_{course}"
        return cls(eval_json=json_dir / f"eval_{course}_traces.json", traces=traces,
                   trace=traces / "episode_000.npz",
                   torso=json_dir / f"torso_positions_{course}.png",
                   snapshots=json_dir / f"snapshots_{course}.png",
                   video=json_dir / f"run_{course}.mp4")


def figure_seconds(quick: bool) -> float:
    return QUICK_FIGURE_SECONDS if quick else FIGURE_SECONDS


def figure_steps(policy: str | None, paths: FigurePaths, quick: bool,
                 threads: int = 0, runs_dir: str | None = None) -> dict[str, FigureStep]:
    """The three steps, in order: eval (the trace), plot trace, render."""
    eval_argv = ["eval"] + (["--policy", policy] if policy is not None else []) + [
        "--course", FIGURE_COURSE, "--engine", FIGURE_ENGINE, "--episodes", "1",
        "--seconds", f"{figure_seconds(quick):g}", "--traces", str(paths.traces),
        "--json", str(paths.eval_json)]
    if threads:
        eval_argv += ["--threads", str(threads)]
    if runs_dir:
        eval_argv += ["--runs-dir", runs_dir]
    return {
        "eval": FigureStep(tuple(eval_argv), (paths.eval_json, paths.trace)),
        "plot": FigureStep(("plot", "trace", str(paths.trace), "-o", str(paths.torso)),
                           (paths.torso,)),
        "render": FigureStep(("render", str(paths.trace), "-o", str(paths.snapshots),
                              "--video", str(paths.video), "--frames", str(FIGURE_FRAMES)),
                             (paths.snapshots, paths.video), tuple(RENDER_ENV.items()),
                             subprocess=True),
    }


def _candidates(path: Path) -> tuple[Path, ...]:
    """``path``; for an MP4 also the GIF that `brachia render` writes instead where it has
    no MP4 encoder."""
    return (path, path.with_suffix(".gif")) if path.suffix == ".mp4" else (path,)


def _written(path: Path) -> Path | None:
    return next((c for c in _candidates(path) if c.is_file()), None)


def record_figure_episode(policy, robot, paths: FigurePaths, seconds: float,
                          threads: int) -> dict:
    """The figures' episode, as ``brachia eval --episodes 1 --traces DIR`` records it."""
    report = evaluate(policy, robot, resolve_course(FIGURE_COURSE), FIGURE_ENGINE, 1, seconds,
                      0, trace_dir=paths.traces,
                      engine_config=eval_engine_config(FIGURE_ENGINE, 1, threads))
    report["policy"] = str(policy.path)
    return report


def run_figures(settings: PaperTableSettings, policy, robot, console: Console) -> dict:
    """Run the figures' steps; returns their paths, commands and the eval's episode.

    With ``reuse`` a step whose outputs all exist is kept, until one step has to run: the
    steps after it then run too, since they read what it writes."""
    paths = FigurePaths.under(settings.json_dir)
    steps = figure_steps(settings.policy, paths, settings.quick, settings.threads,
                         settings.runs_dir)
    seconds = figure_seconds(settings.quick)
    stale = not settings.reuse
    for name, step in steps.items():
        if not stale and all(_written(p) for p in step.outputs):
            console.print(f"reusing {', '.join(str(p) for p in step.outputs)}",
                          highlight=False, soft_wrap=True)
            continue
        stale = True
        for path in step.outputs:  # an earlier run's file must not pass for this run's
            for candidate in _candidates(path):
                candidate.unlink(missing_ok=True)
        if step.subprocess:
            run_command(list(step.argv), step.outputs[0].with_suffix(".txt"), console,
                        env=dict(step.env) or None)
        elif name == "eval":
            start = time.monotonic()
            with _in_process(step.shown, console):
                report = record_figure_episode(policy, robot, paths, seconds, settings.threads)
            report["wall_s"] = time.monotonic() - start
            write_report(paths.eval_json, report, step.shown)
        else:
            with _in_process(step.shown, console):
                plot_torso_positions([paths.trace], paths.torso)
        missing = [str(p) for p in step.outputs if _written(p) is None]
        if missing:
            raise CommandFailed(f"`{step.shown}` wrote no {', '.join(missing)}")
    report = _read_json(paths.eval_json, steps["eval"].shown)
    try:
        episode = report["per_episode"][0]
        seconds = float(report["seconds"])
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        raise CommandFailed(f"`{steps['eval'].shown}` left no episode in "
                            f"{paths.eval_json} ({exc!r})") from exc
    return {"course": FIGURE_COURSE, "engine": FIGURE_ENGINE, "seconds": seconds,
            "episode": episode, "eval_json": str(paths.eval_json), "torso": str(paths.torso),
            "snapshots": str(paths.snapshots), "video": str(_written(paths.video)),
            "commands": {name: step.shown for name, step in steps.items()}}


def _link(path: str | Path, base: Path) -> str:
    return Path(os.path.relpath(Path(path).resolve(), Path(base).resolve())).as_posix()


def trace_summary(fig: dict) -> str:
    """What the eval trace shows, read from its report: bars reached, fell or not."""
    e = fig["episode"]
    bars = e["bars_reached"]
    ending = (f"fell after {e['duration_s']:.1f} s" if e["fell"] else
              f"did not fall in its {fig['seconds']:g} s")
    return (f"In the episode these figures show ({fig['course']} in "
            f"{ENGINE_TITLES[fig['engine']]}) the policy reached {bars} "
            f"bar{'' if bars == 1 else 's'} and {ending}.")


def figures_section(fig: dict, base: Path) -> list[str]:
    """The "Figures" section's lines, links relative to ``base`` (the page's folder)."""
    cmd = fig["commands"]
    video = Path(fig["video"])
    return [
        "## Figures",
        "",
        f"{trace_summary(fig)} Recorded by `{cmd['eval']}` (report: "
        f"[{Path(fig['eval_json']).name}]({_link(fig['eval_json'], base)})).",
        "",
        f"Torso x, y, z against time (the paper's MuJoCo-courses figure): "
        f"`{cmd['plot']}`",
        "",
        f"![torso positions, {fig['course']}]({_link(fig['torso'], base)})",
        "",
        f"Snapshot strip, {FIGURE_FRAMES} frames evenly spaced over the episode, and the "
        f"video ([{video.name}]({_link(video, base)})): `{cmd['render']}`",
        "",
        f"![snapshots, {fig['course']}]({_link(fig['snapshots'], base)})",
        "",
    ]


# ------------------------------------------------------------------------ cells
@dataclass(frozen=True)
class Cell:
    """One engine's result in a row; ``reached``: whether it matches the paper (None where
    the row states no verdict)."""

    text: str
    reached: bool | None = None


NOT_RUN = Cell("not run (--engine)")


def _pct(successes: int, attempts: int) -> str:
    return f"{successes}/{attempts} ({100 * successes / attempts:.1f} %)"


def _bars(report: dict) -> str:
    return ", ".join(str(e["bars_reached"]) for e in report["per_episode"])


def _verdict(reached: bool) -> str:
    return "reached" if reached else "**not reached**"


def cell_flat(r: dict) -> Cell:
    n = len(r["per_episode"])
    over = sum(e["bars_reached"] > FLAT_BARS for e in r["per_episode"])
    return Cell(f"{_verdict(over == n)}: {over} of {n} trials > {FLAT_BARS} bars (paper: 10 "
                f"of 10); bars per trial: {_bars(r)}", over == n)


def cell_perturbed(r: dict) -> Cell:
    t = r["total"]
    stuck = sum(e["bars_reached"] == 0 for e in r["per_episode"])
    progress = ("no progress in any trial" if stuck == len(r["per_episode"]) else
                f"{stuck} of {len(r['per_episode'])} trials without progress" if stuck else
                "progress in every trial")
    regrasp = (f"{t['regrasps']} re-grasps after {t['misses']} misses" if t["regrasps"] else
               f"no re-grasp ({t['misses']} misses)")
    return Cell(f"{progress}; {regrasp}; bars per trial: {_bars(r)}")


def cell_reaches(r: dict, needed: int, paper: tuple[int, int]) -> Cell:
    t = r["total"]
    att, succ = t["reach_attempts"], t["reach_successes"]
    if not att:
        return Cell(f"**not reached**: no reach attempted (paper: {paper[0]} of {paper[1]} "
                    f"succeed)", False)
    reached = succ / att >= paper[0] / paper[1] and att >= needed
    note = "" if att >= needed else f"; only {att} reaches, fewer than the paper's {needed}"
    return Cell(f"{_verdict(reached)}: {_pct(succ, att)} reaches succeed{note}", reached)


def cell_hw4_sim(r: dict) -> Cell:
    n = len(r["per_episode"])
    full = sum(e["bars_reached"] >= HIL_PHASES and not e["fell"] for e in r["per_episode"])
    return Cell(f"{_verdict(full == n)}: {full} of {n} trials complete {HIL_PHASES} of "
                f"{HIL_PHASES} phases without a fall; bars per trial: {_bars(r)}", full == n)


def cell_hil(h: dict) -> Cell:
    done, paper = h["phases_completed"], h["phases_paper"]
    text = f"{_verdict(done == paper)}: {done} of {paper} phases completed (paper: {paper} of "
    text += f"{paper})"
    if h["phases_commanded"] < paper:
        text += f", only {h['phases_commanded']} commanded"
    text += f"; {h['policy_s']:.2f} s of policy control, exit {h['exit_code']}"
    if h.get("safety"):
        text += f", {h['outcome']}: {h['safety']}"
    return Cell(text, done == paper)


def cell_hands(reports: list[dict]) -> Cell:
    parts = []
    for hand in ("left", "right"):
        att = sum(r["total"][f"{hand}_reach_attempts"] for r in reports)
        succ = sum(r["total"][f"{hand}_reach_successes"] for r in reports)
        parts.append(f"{hand} {_pct(succ, att)}" if att else f"{hand}: no reach attempted")
    return Cell("; ".join(parts))


def cell_falls(reports: dict[str, dict]) -> Cell:
    return Cell(", ".join(f"{name} {r['total']['falls']}/{r['total']['episodes']}"
                          for name, r in reports.items()))


def cell_time_per_bar(reports: dict[str, dict]) -> Cell:
    def one(t):
        return "no bar" if t is None else f"{t:.2f} s"
    return Cell(", ".join(f"{name} {one(r['total']['time_per_bar_s_mean'])}"
                          for name, r in reports.items()))


# ------------------------------------------------------------------------ rows
@dataclass(frozen=True)
class Row:
    """One row of the table: the paper's figure, its result, one cell per engine column
    and the commands that measured them (``note`` where they are the rows above)."""

    figure: str
    paper: str
    cells: tuple[Cell, ...]  # one per PAPER_ENGINES column
    commands: tuple[str, ...] = ()
    note: str = ""


def table_rows(reports: dict[tuple[str, str], dict], hil: dict | None) -> list[Row]:
    """The rows, in order: the experiments, the HIL, then hands, falls and time per bar."""
    def by_engine(cell: Callable[[dict], Cell], name: str) -> tuple[Cell, ...]:
        return tuple(cell(reports[name, e]) if (name, e) in reports else NOT_RUN
                     for e in PAPER_ENGINES)

    def commands(name: str) -> tuple[str, ...]:
        return tuple(reports[name, e]["shown"] for e in PAPER_ENGINES if (name, e) in reports)

    def trials_of(name: str) -> str:
        r = next(reports[name, e] for e in PAPER_ENGINES if (name, e) in reports)
        return f"{r['total']['episodes']} × {r['seconds']:g} s"

    rows = [
        Row(f"flat400, bars reached per trial ({trials_of('flat400')})",
            "all 10 trials > 30 bars", by_engine(cell_flat, "flat400"), commands("flat400")),
        Row(f"perturbed, bars reached and re-grasps ({trials_of('perturbed')})",
            "continuous progress, re-grasps after misses",
            by_engine(cell_perturbed, "perturbed"), commands("perturbed")),
        Row(f"incline5, reach success, >= {INCLINE_REACHES} reaches "
            f"({trials_of('incline5')})", "28/30 (93.3 %)",
            by_engine(lambda r: cell_reaches(r, INCLINE_REACHES, INCLINE_PAPER), "incline5"),
            commands("incline5")),
        Row(f"circular36, reach success, >= {CIRCULAR_REACHES} reaches "
            f"({trials_of('circular36')})", "91/100 (91 %)",
            by_engine(lambda r: cell_reaches(r, CIRCULAR_REACHES, CIRCULAR_PAPER),
                      "circular36"), commands("circular36")),
        Row(f"hw4 in simulation, phases completed ({trials_of('hw4')})", "3/3 (hardware)",
            by_engine(cell_hw4_sim, "hw4"), commands("hw4")),
    ]
    if hil is not None:
        rows.append(Row("hw4 over the HIL CAN path, phases completed (estimated from the "
                        "deploy log)", "3/3 (hardware)",
                        (cell_hil(hil), Cell("not available (the HIL simulator runs MuJoCo)")),
                        (hil["command"],)))
    per_engine = {e: {n: reports[n, e] for n in EXPERIMENT_ORDER if (n, e) in reports}
                  for e in PAPER_ENGINES}

    def over_experiments(cell: Callable[[dict[str, dict]], Cell]) -> tuple[Cell, ...]:
        return tuple(cell(per_engine[e]) if per_engine[e] else NOT_RUN for e in PAPER_ENGINES)

    rows += [
        Row("left- vs right-hand reach success (all experiments above)",
            "the hands differ (the paper's asymmetry)",
            over_experiments(lambda rs: cell_hands(list(rs.values()))), note=EVERY_EXPERIMENT),
        Row("falls (trials that fell / trials)", "no fall on hw4",
            over_experiments(cell_falls), note=EVERY_EXPERIMENT),
        Row("time per bar (mean over trials that reached one)", "—",
            over_experiments(cell_time_per_bar), note=EVERY_EXPERIMENT),
    ]
    return rows


# ------------------------------------------------------------------------ page
def _relative(path: str | None) -> str | None:
    """``path`` relative to the working folder where it lies inside it, else as given."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except (TypeError, ValueError):
        return path


def policy_line(reports: dict) -> str:
    """The policy (or policies) the reports ran, with the swap rule they ran under."""
    seen = sorted({(_relative(r.get("policy")), r.get("policy_iteration"))
                   for r in reports.values()}, key=str)
    text = "; ".join(f"`{p}` (iteration {'unknown' if i is None else i})" for p, i in seen)
    swaps = sorted({r["lost_support_s"] for r in reports.values() if "lost_support_s" in r})
    if swaps:  # TaskConfig.lost_support_s, as the policy runs (a shipped rules.yaml)
        text += ", the hands swapping roles after a lost support (`lost_support_s`): " + \
            ", ".join("off" if s == 0 else f"{s:g} s" for s in swaps)
    return text


def table_data(reports: dict[tuple[str, str], dict], hil: dict | None, meta: dict,
               quick: bool = False, figures: dict | None = None) -> dict:
    """The page's data (what the JSON holds and :func:`render_markdown` reads): ``meta``
    (command, date, commit, machine, wall_min, json_dir, out_dir), the policy line, the
    rows, the HIL report, the figures (:func:`run_figures`) and each experiment's report."""
    return {
        "title": "The paper's results beside ours", "quick": quick, "meta": meta,
        "policy": policy_line(reports),
        "columns": [ENGINE_TITLES[e] for e in PAPER_ENGINES],
        "rows": [{"figure": row.figure, "paper": row.paper,
                  "cells": {e: {"text": c.text, "reached": c.reached}
                            for e, c in zip(PAPER_ENGINES, row.cells, strict=True)},
                  "commands": list(row.commands), "note": row.note}
                 for row in table_rows(reports, hil)],
        "hil": hil, "figures": figures,
        "experiments": {name: {e: reports[name, e].get("report") for e in PAPER_ENGINES
                               if (name, e) in reports} for name in EXPERIMENT_ORDER},
    }


def render_markdown(data: dict) -> str:
    """The Markdown page from :func:`table_data`'s data: header, the table, a note on what
    counts, then the figures, linked from the page's folder (``meta["out_dir"]``)."""
    meta = data["meta"]
    lines = []
    if data["quick"]:
        ran = [f"every experiment ran {QUICK_EPISODES} × {QUICK_SECONDS:g} s"]
        ran += [f"the HIL {QUICK_HIL_DURATION_S:g} s"] if data["hil"] is not None else []
        ran += ([f"the figures' episode {QUICK_FIGURE_SECONDS:g} s"]
                if data["figures"] is not None else [])
        lines += [f"> **{BANNER}**: {', '.join(ran)}; for trying the command out only.", ""]
    lines += [
        f"# {data['title']}",
        "",
        f"Generated by `{meta['command']}` on {meta['date']}, commit {meta['commit']}, "
        f"on {meta['machine']}; {meta['wall_min']:.1f} min of wall time.",
        "",
        f"Policy: {data['policy']}. MuJoCo is the paper's simulator and our training "
        "engine; PyBullet is the second simulator (sim2sim). Reports: "
        f"`{meta['json_dir']}` (one JSON per experiment"
        + ("; the HIL's deploy log and console output beside its report)."
           if data["hil"] is not None else ")."),
        "",
        "| figure | paper | " + " | ".join(data["columns"]) + " | command(s) |",
        "|---|---|" + "---|" * len(data["columns"]) + "---|",
    ]
    for row in data["rows"]:
        source = "<br>".join(f"`{c}`" for c in row["commands"]) or row["note"]
        cells = [c["text"] for c in row["cells"].values()]
        lines.append("| " + " | ".join([row["figure"], row["paper"], *cells, source]) + " |")
    lines += [
        "",
        f"A reach attempt is the reaching hook coming within {ATTEMPT_RADIUS * 100:g} cm of "
        "the target bar's axis; it succeeds when the reach counts (the hook holds the bar "
        f"{HOLD_S:g} s) (brachia_cli/evaluation/evaluate.py). A HIL phase counts as "
        f"completed when its reaching hook ends it within {ATTEMPT_RADIUS * 100:g} cm of the "
        "next bar's axis, estimated from the deploy log (brachia_cli/deploy/summary.py).",
        "",
    ]
    if data["figures"] is not None:
        lines += figures_section(data["figures"], Path(meta["out_dir"]))
    return "\n".join(lines)


# ------------------------------------------------------------------------ all
def machine_line() -> str:
    """The page header's machine: architecture, CPU and cores, GPU."""
    m = machine("cuda")
    return (f"{platform.machine()}, {m['cpu']} ({m['cores']} cores), "
            f"{m.get('gpu') or 'no GPU'}")


@dataclass
class PaperTable:
    """What :func:`make_paper_table` wrote: the page, its data, and the data itself."""

    out: Path
    json_path: Path
    data: dict = field(repr=False)


def make_paper_table(settings: PaperTableSettings, console: Console | None = None,
                     clock: Callable[[], float] = time.monotonic) -> PaperTable:
    """Run every experiment (then the HIL and the figures, unless left out), and write the
    Markdown page and its JSON. The policy is loaded first, so a wrong one stops it before
    anything runs; a step that fails raises one :class:`CommandFailed` line naming its
    command, and nothing is written to ``out``."""
    console = console or Console(quiet=True)
    start = clock()
    robot = load_robot()
    policy = load_policy(settings.policy, robot, settings.runs_dir)
    console.print(f"policy {policy.path} (iteration {policy.iteration})", highlight=False,
                  soft_wrap=True)
    settings.json_dir.mkdir(parents=True, exist_ok=True)
    meta = {"command": _shown(settings.argv()),
            "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "commit": commit(), "machine": machine_line(), "json_dir": str(settings.json_dir),
            "out_dir": str(settings.out.parent)}
    reports = run_experiments(settings, policy, robot, console)
    hil = (run_hil(settings, policy, robot, console) if settings.hil
           else None)
    figures = run_figures(settings, policy, robot, console) if settings.figures else None
    meta["wall_min"] = (clock() - start) / 60
    data = table_data(reports, hil, meta, settings.quick, figures)
    for path, text in ((settings.json_path, json.dumps(data, indent=2, default=str) + "\n"),
                       (settings.out, render_markdown(data))):
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
        except OSError as exc:
            raise BrachiaError(f"{path}: cannot write it ({exc.strerror or exc})") from exc
    return PaperTable(settings.out, settings.json_path, data)

