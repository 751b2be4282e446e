"""The paper's results table beside ours, every row with the command that measured it.

Regenerate docs/results/paper.md (the paper's trial counts, both engines, the HIL, then
the figures; the page's header records the run's wall time: 13.6 min on 2026-12-18, two
AMD EPYC cores shared with a training run):
    python scripts/paper_table.py --policy default --engine mujoco --engine pybullet \\
        --out docs/results/paper.md --json-dir docs/results/paper/
(`--reuse` resumes after a failure; `--quick` is for testing the script only.)

Each experiment runs as its own ``brachia experiment NAME --engine E --policy P --json FILE``
process (docs/sim2sim.md lists the trials), the hardware course as ``brachia deploy --hil
--course hw4 --phase auto --duration D --yes --log FILE``: the deploy path over the virtual
CAN bus against the HIL simulator (MuJoCo), with the phase flipped every 2.5 s so that D
covers the paper's three reaching phases. The deploy log records commanded phases, not
grasps: a phase counts as completed here when its reaching hook ends it within 8 cm of the
next bar's axis, estimated from the log by forward kinematics from the IMU and encoders with
the support hook as the anchor (as ``brachia plot deploy`` does), counted from the start
until the first phase that is not completed.

After the table rows come the figures of one flat400 run in MuJoCo, like the paper's (its
Fig. of the MuJoCo courses), each command its own process: ``brachia eval --course flat400
--engine mujoco --episodes 1 --seconds 30 --traces DIR --json FILE`` records one episode's
trace, ``brachia plot trace`` draws the torso's x, y, z against time from it, and
``MUJOCO_GL=egl brachia render`` (the variable set in that process's environment only;
docs/rendering.md) makes the snapshot strip and the video. The page's "Figures" section
links each, relative to --out's folder, with the command that made it, and says what the
episode shows (bars reached, fell or not) as read from the eval report.

Every report lands in --json-dir (experiment_NAME_ENGINE.json, hil_hw4.json with the
gzipped deploy log beside it, eval_flat400_traces.json with traces_flat400/ and the three
figures, and each command's console output as .txt); the table goes to --out. A failing
command stops the script with one line naming it (exit 2).
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

ENGINES = ("mujoco", "pybullet")
ENGINE_TITLES = {"mujoco": "MuJoCo", "pybullet": "PyBullet"}
#: the order of the rows; each is one ``brachia experiment`` per engine
EXPERIMENT_ORDER = ("flat400", "perturbed", "incline5", "circular36", "hw4")
QUICK_EPISODES, QUICK_SECONDS = 1, 0.5  # --quick: per experiment
QUICK_HIL_DURATION_S = 0.5
HIL_PHASES = 3  # the paper's hardware run: three reaching phases on hw4 (4 bars)
HIL_RESULT_CODES = (0, 1, 5)  # a normal stop, a safety stop, a disable not confirmed
FLAT_BARS = 30  # flat400: the paper's trials each traverse more than 30 bars
INCLINE_REACHES, INCLINE_PAPER = 30, (28, 30)
CIRCULAR_REACHES, CIRCULAR_PAPER = 100, (91, 100)
BANNER = "QUICK (not the paper's trial counts)"
FIGURE_COURSE, FIGURE_ENGINE = "flat400", "mujoco"  # the paper's MuJoCo figures
FIGURE_SECONDS, QUICK_FIGURE_SECONDS = 30.0, 0.5  # the one episode the figures show
FIGURE_FRAMES = 8  # snapshots in the strip
RENDER_ENV = {"MUJOCO_GL": "egl"}  # EGL on Mesa's software rasteriser (docs/rendering.md)


class CommandFailed(Exception):
    """A subprocess that did not produce its report: one line, naming the command."""


# ----------------------------------------------------------------------- running
def _brachia() -> list[str]:
    exe = Path(sys.executable).with_name("brachia")
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "brachia_cli.cli"]


def _shown(argv: list[str], env: dict[str, str] | None = None) -> str:
    prefix = "".join(f"{k}={v} " for k, v in (env or {}).items())
    return prefix + "brachia " + " ".join(argv)


def experiment_argv(name: str, engine: str, policy: str, json_path: Path, quick: bool,
                    threads: int | None) -> list[str]:
    argv = ["experiment", name, "--engine", engine, "--policy", policy,
            "--json", str(json_path)]
    if quick:
        argv += ["--episodes", str(QUICK_EPISODES), "--seconds", str(QUICK_SECONDS)]
    if threads is not None:
        argv += ["--threads", str(threads)]
    return argv


def hil_argv(policy: str, log_path: Path, quick: bool) -> list[str]:
    from brachia_cli.deploy.loop import DeployConfig

    duration = QUICK_HIL_DURATION_S if quick else HIL_PHASES * DeployConfig().auto_period_s
    return ["deploy", "--hil", "--course", "hw4", "--policy", policy, "--phase", "auto",
            "--duration", f"{duration:g}", "--yes", "--log", str(log_path)]


def run_command(argv: list[str], console_path: Path, ok_codes=(0,),
                env: dict[str, str] | None = None) -> tuple[int, str, float]:
    """Run ``brachia ARGV`` (``env``: variables set in its environment only), its console
    output saved to ``console_path``; returns the exit code, the last console line and the
    wall time. Raises :class:`CommandFailed`."""
    shown = _shown(argv, env)
    print(f"running: {shown}", flush=True)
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
    print(f"  done in {wall:.0f} s", flush=True)
    return proc.returncode, last, wall


def _read_json(path: Path, shown: str) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise CommandFailed(f"`{shown}` left no readable report at {path} ({exc})") from exc


# ------------------------------------------------------------------- HIL phases
def hil_phases(log_path: Path, course_name: str, phases: int) -> dict:
    """Reaching phases completed in a HIL deploy log (the estimate the docstring defines)."""
    import numpy as np

    from brachia_cli.analysis.deploy_log import read_log
    from brachia_cli.course.resolve import resolve_course
    from brachia_cli.evaluation.evaluate import ATTEMPT_RADIUS
    from brachia_cli.robot.kinematics import link_frames
    from brachia_cli.robot.model import load_robot
    from brachia_cli.robot.rotations import quat_to_rot

    robot = load_robot()
    bars = resolve_course(course_name).bars
    _, cycles, events = read_log(log_path)
    origin = np.asarray(bars[0].center)  # the first support hook hangs on bar 0
    anchor, support, segments = origin, None, []  # segments: [phase, last reaching hook]
    torso = origin
    for c in cycles:
        R = quat_to_rot(np.asarray(c["imu_quat"]))
        frames = link_frames(robot, np.asarray(c["q"]))
        hooks = [R @ (frames[h.link] @ np.append(h.arc_centre, 1.0))[:3] for h in robot.hooks]
        reaching = int(c["phase"])
        side = 1 - reaching
        if support is not None and side != support:  # the new support hook is the anchor
            anchor = torso + hooks[side]  # where it is now (the last torso)
        support = side
        torso = anchor - hooks[side]
        if c.get("stage") != "policy":
            continue
        if not segments or segments[-1][0] != reaching:
            segments.append([reaching, None])
        segments[-1][1] = torso + hooks[reaching]
    distances = []
    for k, (_, hook) in enumerate(segments[:phases]):
        bar = bars[min(k + 1, len(bars) - 1)]
        rel = hook - np.asarray(bar.center)
        axis = np.asarray(bar.axis)
        distances.append(float(np.linalg.norm(rel - (rel @ axis) * axis)))
    completed = 0
    for d in distances:
        if d >= ATTEMPT_RADIUS:
            break
        completed += 1
    policy_t = [c["t"] for c in cycles if c.get("stage") == "policy"]
    safety = next((e for e in events if e.get("event") == "safety"), None)
    stopped = next((e for e in events if e.get("event") == "stopped"), None)
    return {"phases_commanded": min(len(segments), phases), "phases_completed": completed,
            "phase_end_distance_m": distances, "radius_m": ATTEMPT_RADIUS,
            "policy_s": (policy_t[-1] - policy_t[0]) if policy_t else 0.0,
            "outcome": (stopped or {}).get("outcome", "finished"),
            "safety": None if safety is None else f"{safety['rule']}: {safety['detail']}"}


def run_hil(policy: str, json_dir: Path, quick: bool, reuse: bool) -> dict:
    report_path = json_dir / "hil_hw4.json"
    if reuse and report_path.is_file():
        print(f"reusing {report_path}", flush=True)
        return json.loads(report_path.read_text())
    log = json_dir / "hil_hw4.jsonl"
    argv = hil_argv(policy, log, quick)
    code, last, wall = run_command(argv, json_dir / "hil_hw4.txt", ok_codes=HIL_RESULT_CODES)
    from brachia_cli.errors import BrachiaError

    try:
        phases = hil_phases(log, "hw4", HIL_PHASES)
    except BrachiaError as exc:
        raise CommandFailed(f"`{_shown(argv)}`: its log cannot be read: {exc}") from exc
    gz = log.with_name(log.name + ".gz")
    with log.open("rb") as src, gzip.open(gz, "wb") as dst:
        shutil.copyfileobj(src, dst)
    log.unlink()
    report = {"command": _shown(argv), "exit_code": code, "last_line": last,
              "wall_s": wall, "log": str(gz), "phases_paper": HIL_PHASES, **phases}
    report_path.write_text(json.dumps(report, indent=2) + "\n")
    return report


def run_experiments(policy: str, engines, json_dir: Path, quick: bool, threads, reuse: bool):
    reports: dict[tuple[str, str], dict] = {}
    for engine in engines:
        for name in EXPERIMENT_ORDER:
            path = json_dir / f"experiment_{name}_{engine}.json"
            argv = experiment_argv(name, engine, policy, path, quick, threads)
            if reuse and path.is_file():
                print(f"reusing {path}", flush=True)
            else:
                _, _, wall = run_command(argv, path.with_suffix(".txt"))
                report = _read_json(path, _shown(argv))
                report["wall_s"] = wall
                path.write_text(json.dumps(report, indent=2) + "\n")
            reports[name, engine] = {**_read_json(path, _shown(argv)),
                                     "shown": _shown(argv)}
    return reports


# ---------------------------------------------------------------------- figures
@dataclass(frozen=True)
class FigureStep:
    """One command of the figures: ``brachia ARGV`` with ``env`` set, writing ``outputs``."""

    argv: tuple[str, ...]
    outputs: tuple[Path, ...]
    env: tuple[tuple[str, str], ...] = ()

    @property
    def shown(self) -> str:
        return _shown(list(self.argv), dict(self.env))


@dataclass(frozen=True)
class FigurePaths:
    """Where the figures' commands write, all under --json-dir."""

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


def figure_steps(policy: str, paths: FigurePaths, quick: bool,
                 threads: int | None) -> dict[str, FigureStep]:
    """The three commands, in order: eval (the trace), plot trace, render."""
    seconds = QUICK_FIGURE_SECONDS if quick else FIGURE_SECONDS
    eval_argv = ["eval", "--policy", policy, "--course", FIGURE_COURSE, "--engine",
                 FIGURE_ENGINE, "--episodes", "1", "--seconds", f"{seconds:g}", "--traces",
                 str(paths.traces), "--json", str(paths.eval_json)]
    if threads is not None:
        eval_argv += ["--threads", str(threads)]
    return {
        "eval": FigureStep(tuple(eval_argv), (paths.eval_json, paths.trace)),
        "plot": FigureStep(("plot", "trace", str(paths.trace), "-o", str(paths.torso)),
                           (paths.torso,)),
        "render": FigureStep(("render", str(paths.trace), "-o", str(paths.snapshots),
                              "--video", str(paths.video), "--frames", str(FIGURE_FRAMES)),
                             (paths.snapshots, paths.video), tuple(RENDER_ENV.items())),
    }


def _candidates(path: Path) -> tuple[Path, ...]:
    """``path``; for an MP4 also the GIF that `brachia render` writes instead where it has
    no MP4 encoder."""
    return (path, path.with_suffix(".gif")) if path.suffix == ".mp4" else (path,)


def _written(path: Path) -> Path | None:
    return next((c for c in _candidates(path) if c.is_file()), None)


def run_figures(policy: str, json_dir: Path, quick: bool, threads: int | None,
                reuse: bool) -> dict:
    """Run the figures' commands; returns their paths, commands and the eval's episode.

    With ``reuse`` a step whose outputs all exist is kept, until one step has to run: the
    steps after it then run too, since they read what it writes."""
    paths = FigurePaths.under(json_dir)
    steps = figure_steps(policy, paths, quick, threads)
    stale = not reuse
    for step in steps.values():
        if not stale and all(_written(p) for p in step.outputs):
            print(f"reusing {', '.join(str(p) for p in step.outputs)}", flush=True)
            continue
        stale = True
        for path in step.outputs:  # an earlier run's file must not pass for this run's
            for candidate in _candidates(path):
                candidate.unlink(missing_ok=True)
        _, _, wall = run_command(list(step.argv), step.outputs[0].with_suffix(".txt"),
                                 env=dict(step.env) or None)
        missing = [str(p) for p in step.outputs if _written(p) is None]
        if missing:
            raise CommandFailed(f"`{step.shown}` wrote no {', '.join(missing)}")
        if step is steps["eval"]:
            report = _read_json(paths.eval_json, step.shown)
            report["wall_s"] = wall
            paths.eval_json.write_text(json.dumps(report, indent=2) + "\n")
    report = _read_json(paths.eval_json, steps["eval"].shown)
    try:
        episode = report["per_episode"][0]
        seconds = float(report["seconds"])
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        raise CommandFailed(f"`{steps['eval'].shown}` left no episode in "
                            f"{paths.eval_json} ({exc!r})") from exc
    return {"course": FIGURE_COURSE, "engine": FIGURE_ENGINE, "seconds": seconds,
            "episode": episode, "eval_json": paths.eval_json, "torso": paths.torso,
            "snapshots": paths.snapshots, "video": _written(paths.video),
            "commands": {name: step.shown for name, step in steps.items()}}


def _link(path: Path, base: Path) -> str:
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
    video = fig["video"]
    return [
        "## Figures",
        "",
        f"{trace_summary(fig)} Recorded by `{cmd['eval']}` (report: "
        f"[{fig['eval_json'].name}]({_link(fig['eval_json'], base)})).",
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
def _pct(successes: int, attempts: int) -> str:
    return f"{successes}/{attempts} ({100 * successes / attempts:.1f} %)"


def _bars(report: dict) -> str:
    return ", ".join(str(e["bars_reached"]) for e in report["per_episode"])


def _verdict(reached: bool) -> str:
    return "reached" if reached else "**not reached**"


def cell_flat(r: dict) -> str:
    n = len(r["per_episode"])
    over = sum(e["bars_reached"] > FLAT_BARS for e in r["per_episode"])
    return (f"{_verdict(over == n)}: {over} of {n} trials > {FLAT_BARS} bars (paper: 10 of "
            f"10); bars per trial: {_bars(r)}")


def cell_perturbed(r: dict) -> str:
    t = r["total"]
    stuck = sum(e["bars_reached"] == 0 for e in r["per_episode"])
    progress = ("no progress in any trial" if stuck == len(r["per_episode"]) else
                f"{stuck} of {len(r['per_episode'])} trials without progress" if stuck else
                "progress in every trial")
    regrasp = (f"{t['regrasps']} re-grasps after {t['misses']} misses" if t["regrasps"] else
               f"no re-grasp ({t['misses']} misses)")
    return f"{progress}; {regrasp}; bars per trial: {_bars(r)}"


def cell_reaches(r: dict, needed: int, paper: tuple[int, int]) -> str:
    t = r["total"]
    att, succ = t["reach_attempts"], t["reach_successes"]
    if not att:
        return (f"**not reached**: no reach attempted (paper: {paper[0]} of {paper[1]} "
                f"succeed)")
    rate_ok = succ / att >= paper[0] / paper[1]
    enough = att >= needed
    note = "" if enough else f"; only {att} reaches, fewer than the paper's {needed}"
    return f"{_verdict(rate_ok and enough)}: {_pct(succ, att)} reaches succeed{note}"


def cell_hw4_sim(r: dict) -> str:
    n = len(r["per_episode"])
    full = sum(e["bars_reached"] >= HIL_PHASES and not e["fell"] for e in r["per_episode"])
    return (f"{_verdict(full == n)}: {full} of {n} trials complete {HIL_PHASES} of "
            f"{HIL_PHASES} phases without a fall; bars per trial: {_bars(r)}")


def cell_hil(h: dict) -> str:
    done, paper = h["phases_completed"], h["phases_paper"]
    cell = f"{_verdict(done == paper)}: {done} of {paper} phases completed (paper: {paper} of "
    cell += f"{paper})"
    if h["phases_commanded"] < paper:
        cell += f", only {h['phases_commanded']} commanded"
    cell += f"; {h['policy_s']:.2f} s of policy control, exit {h['exit_code']}"
    if h.get("safety"):
        cell += f", {h['outcome']}: {h['safety']}"
    return cell


def cell_hands(reports: list[dict]) -> str:
    parts = []
    for hand in ("left", "right"):
        att = sum(r["total"][f"{hand}_reach_attempts"] for r in reports)
        succ = sum(r["total"][f"{hand}_reach_successes"] for r in reports)
        parts.append(f"{hand} {_pct(succ, att)}" if att else f"{hand}: no reach attempted")
    return "; ".join(parts)


def cell_falls(reports: dict[str, dict]) -> str:
    return ", ".join(f"{name} {r['total']['falls']}/{r['total']['episodes']}"
                     for name, r in reports.items())


def cell_time_per_bar(reports: dict[str, dict]) -> str:
    def one(t):
        return "no bar" if t is None else f"{t:.2f} s"
    return ", ".join(f"{name} {one(r['total']['time_per_bar_s_mean'])}"
                     for name, r in reports.items())


# ------------------------------------------------------------------------ table
def _commit() -> str:
    def git(*args):
        return subprocess.run(["git", *args], capture_output=True, text=True, cwd=REPO)

    head = git("rev-parse", "--short", "HEAD").stdout.strip() or "unknown"
    dirty = git("status", "--porcelain", "--untracked-files=no").stdout.strip()
    return head + ("-dirty" if dirty else "")


def _machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    gpu = "no GPU"
    if shutil.which("nvidia-smi"):
        out = subprocess.run(["nvidia-smi", "--query-gpu=name", "--format=csv,noheader"],
                             capture_output=True, text=True)
        names = [n.strip() for n in out.stdout.splitlines() if n.strip()]
        gpu = ", ".join(names) if out.returncode == 0 and names else gpu
    return f"{platform.machine()}, {cpu} ({os.cpu_count()} cores), {gpu}"


def _relative(path: str | None) -> str | None:
    try:
        return str(Path(path).resolve().relative_to(REPO))
    except (TypeError, ValueError):
        return path


def _policies(reports: dict) -> str:
    seen = sorted({(_relative(r.get("policy")), r.get("policy_iteration"))
                   for r in reports.values()}, key=str)
    text = "; ".join(f"`{p}` (iteration {'unknown' if i is None else i})" for p, i in seen)
    swaps = sorted({r["lost_support_s"] for r in reports.values() if "lost_support_s" in r})
    if swaps:  # TaskConfig.lost_support_s, as the policy runs (a shipped rules.yaml)
        text += ", the hands swapping roles after a lost support (`lost_support_s`): " + \
            ", ".join("off" if s == 0 else f"{s:g} s" for s in swaps)
    return text


def build_table(reports: dict, hil: dict | None, quick: bool, meta: dict,
                figures: dict | None = None) -> str:
    """The Markdown page: header, one row per paper figure, then hands, falls, time/bar;
    then the figures (``figures``: :func:`run_figures`), linked from ``meta["out_dir"]``."""
    def by_engine(cell, name):
        out = []
        for engine in ENGINES:
            r = reports.get((name, engine))
            out.append(cell(r) if r else "not run (--engine)")
        return out

    def commands(name):
        return "<br>".join(f"`{reports[name, e]['shown']}`" for e in ENGINES
                           if (name, e) in reports)

    def trials(name):
        r = next(reports[name, e] for e in ENGINES if (name, e) in reports)
        return f"{r['total']['episodes']} × {r['seconds']:g} s"

    rows = [
        (f"flat400, bars reached per trial ({trials('flat400')})", "all 10 trials > 30 bars",
         *by_engine(cell_flat, "flat400"), commands("flat400")),
        (f"perturbed, bars reached and re-grasps ({trials('perturbed')})",
         "continuous progress, re-grasps after misses",
         *by_engine(cell_perturbed, "perturbed"), commands("perturbed")),
        (f"incline5, reach success, >= {INCLINE_REACHES} reaches ({trials('incline5')})",
         "28/30 (93.3 %)",
         *by_engine(lambda r: cell_reaches(r, INCLINE_REACHES, INCLINE_PAPER), "incline5"),
         commands("incline5")),
        (f"circular36, reach success, >= {CIRCULAR_REACHES} reaches "
         f"({trials('circular36')})", "91/100 (91 %)",
         *by_engine(lambda r: cell_reaches(r, CIRCULAR_REACHES, CIRCULAR_PAPER),
                    "circular36"), commands("circular36")),
        (f"hw4 in simulation, phases completed ({trials('hw4')})", "3/3 (hardware)",
         *by_engine(cell_hw4_sim, "hw4"), commands("hw4")),
    ]
    if hil is not None:
        rows.append(("hw4 over the HIL CAN path, phases completed (estimated from the "
                     "deploy log)", "3/3 (hardware)", cell_hil(hil),
                     "not available (the HIL simulator runs MuJoCo)",
                     f"`{hil['command']}`"))
    per_engine = {e: {n: reports[n, e] for n in EXPERIMENT_ORDER if (n, e) in reports}
                  for e in ENGINES}
    every = "the five `brachia experiment` commands above"
    rows += [
        ("left- vs right-hand reach success (all experiments above)",
         "the hands differ (the paper's asymmetry)",
         *[cell_hands(list(per_engine[e].values())) if per_engine[e] else
           "not run (--engine)" for e in ENGINES], every),
        ("falls (trials that fell / trials)", "no fall on hw4",
         *[cell_falls(per_engine[e]) if per_engine[e] else "not run (--engine)"
           for e in ENGINES], every),
        ("time per bar (mean over trials that reached one)", "—",
         *[cell_time_per_bar(per_engine[e]) if per_engine[e] else "not run (--engine)"
           for e in ENGINES], every),
    ]
    lines = []
    if quick:
        lines += [f"> **{BANNER}**: every experiment ran {QUICK_EPISODES} × "
                  f"{QUICK_SECONDS:g} s, the HIL {QUICK_HIL_DURATION_S:g} s and the figures' "
                  f"episode {QUICK_FIGURE_SECONDS:g} s; for testing the script only.", ""]
    lines += [
        "# The paper's results beside ours",
        "",
        f"Generated by `{meta['command']}` on {meta['date']}, commit {meta['commit']}, "
        f"on {meta['machine']}; {meta['wall_min']:.1f} min of wall time.",
        "",
        f"Policy: {_policies(reports)}. MuJoCo is the paper's simulator and our training "
        "engine; PyBullet is the second simulator (sim2sim). Reports: "
        f"`{meta['json_dir']}` (one JSON per command, its console output beside it).",
        "",
        "| figure | paper | MuJoCo | PyBullet | command(s) |",
        "|---|---|---|---|---|",
    ]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    lines += [
        "",
        "A reach attempt is the reaching hook coming within 8 cm of the target bar's axis; "
        "it succeeds when the reach counts (the hook holds the bar 0.2 s) "
        "(brachia_cli/evaluation/evaluate.py). A HIL phase counts as completed when its reaching hook "
        "ends it within 8 cm of the next bar's axis, estimated from the deploy log "
        "(scripts/paper_table.py).",
        "",
    ]
    if figures is not None:
        lines += figures_section(figures, Path(meta["out_dir"]))
    return "\n".join(lines)


# ------------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default="default",
                        help="anything `brachia experiment --policy` takes (default: the "
                        "shipped default policy)")
    parser.add_argument("--engine", action="append", choices=ENGINES,
                        help="repeatable; default: mujoco and pybullet")
    parser.add_argument("--out", default="docs/results/paper.md", help="the Markdown table")
    parser.add_argument("--json-dir", default="docs/results/paper/",
                        help="every command's report and console output")
    parser.add_argument("--threads", type=int, default=None,
                        help="passed to `brachia experiment --threads` and to the "
                        "figures' `brachia eval --threads`")
    parser.add_argument("--no-hil", action="store_true", help="leave out the HIL hw4 row")
    parser.add_argument("--no-figures", action="store_true",
                        help="leave out the flat400 figures (trace, snapshots, video)")
    parser.add_argument("--reuse", action="store_true",
                        help="keep reports already in --json-dir (resume after a failure)")
    parser.add_argument("--quick", action="store_true",
                        help=f"tiny trials, for testing the script only ({BANNER})")
    args = parser.parse_args(argv)
    engines = tuple(dict.fromkeys(args.engine or ENGINES))
    json_dir = Path(args.json_dir)
    json_dir.mkdir(parents=True, exist_ok=True)
    out = Path(args.out)
    start = time.monotonic()
    meta = {"command": "python scripts/paper_table.py " + " ".join(sys.argv[1:] if argv is None
                                                                   else argv),
            "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "commit": _commit(), "machine": _machine(), "json_dir": str(json_dir),
            "out_dir": str(out.parent)}
    try:
        reports = run_experiments(args.policy, engines, json_dir, args.quick, args.threads,
                                  args.reuse)
        hil = None if args.no_hil else run_hil(args.policy, json_dir, args.quick,
                                                args.reuse)
        figures = None if args.no_figures else run_figures(args.policy, json_dir,
                                                            args.quick, args.threads,
                                                            args.reuse)
    except CommandFailed as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted; rerun with --reuse to keep the reports so far",
              file=sys.stderr)
        return 130
    meta["wall_min"] = (time.monotonic() - start) / 60
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(build_table(reports, hil, args.quick, meta, figures))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
