"""Evaluation of a policy on a course: the metrics ``brachia eval`` and ``sim2sim`` report.

Episodes run in parallel, one per env, all on the same course, from the paper's start
(both hooks on bar 0, the right hand reaches first), with the phase command generated
automatically as in the paper's simulation (the task flips it when a reach counts).
No observation noise; by default the physical randomisation of training (friction,
masses, centres of mass, a little joint noise) makes the trials differ.

Definitions (per episode):
- *bars reached*: reaches that counted (the reaching hook held the target bar 0.2 s).
- *reach attempt*: the reaching hook comes within 8 cm of the target bar's axis (in the
  sagittal plane). It ends as a *success* if the reach counts before the hook is 12 cm
  away again, else as a *miss*. *Re-grasps* are successes in a phase that had a miss.
- *fall*: the episode ended in failure (task termination), not by time or course end.
- *distance*: along-course distance from the start bar to the last support bar.
- *time per bar*: episode time / bars reached.
- *left / right*: the attempts and successes above split by the reaching hand (the
  paper's left/right asymmetry); each hand's counts sum to the totals.
- *overspeed*: the first time (s) a joint was faster than its motor's speed limit, and
  which joint, at the policy's 50 Hz (deploy's velocity rule, which checks every 5 ms
  reply, would have stopped the robot there); None if never. The sim does not limit
  joint speed.
- *overspeed peak*: the same at every physics step (200 Hz), as deploy's rule reads the
  motors: the end (s) of the first policy period in which a joint passed its limit, and
  which joint. A kick between two policy steps shows here and not in *overspeed*.
- *tilt*: the torso's largest tilt from upright over the trial (degrees, at the policy
  steps), and the first time (s) it passed 75 degrees (``UPRIGHT_TILT_DEG``), an
  upright-torso limit deploy no longer stops on (a swinging torso passes it in almost every
  trial); None if never. Reported for comparison only.
- *energy error*: the torso's mechanical energy e less the reference e_ref (the paper's
  stage-2 energy term, J) at the policy steps: its mean and RMS over the trial; the report's
  totals give its 5th, 50th and 95th percentiles over every step of every trial.
- *envelope*: the robot's safety envelope (:mod:`brachia_cli.envelope`) computed from what
  the robot itself has: the torso's angular rate and orientation, its specific force (the
  accelerometer's reading, here from the torso's velocity change over a policy step), the
  joints' q and 200 Hz peak q-dot, and the hooks' heights (the simulator's). Per rule
  the first time (s) it fired (``envelope_<rule>_s``); ``envelope_stop_s`` and
  ``envelope_stop_rule``, the first of them, where deploy would have stopped the robot;
  ``envelope_stop_depth_m``, the torso's depth below its support bar then. None if never.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
import torch

from brachia_cli.course.io import dump_course_text
from brachia_cli.course.model import Course
from brachia_cli.envelope import (
    GRAVITY,
    RULES,
    EnvelopeMonitor,
    SupportLostWindow,
    envelope_path,
    load_envelope,
)
from brachia_cli.errors import BrachiaError
from brachia_cli.robot.kinematics import solve_hanging
from brachia_cli.robot.rotations import quat_to_rot
from brachia_cli.task.config import TaskConfig
from brachia_cli.task.rewards import load_reward_config
from brachia_cli.threads import plan_evaluation

ATTEMPT_RADIUS = 0.08  # m
ATTEMPT_EXIT = 0.12  # m
START = (0, 0, 1)  # left bar, right bar, phase (1: the right hand reaches first)
HANDS = ("left", "right")  # hand index = the phase in which that hand reaches
#: the upright-torso tilt limit deploy used to stop on, degrees: reported, not a rule
UPRIGHT_TILT_DEG = 75.0


@dataclass
class EpisodeMetrics:
    episode: int
    bars_reached: int
    reach_attempts: int
    reach_successes: int
    reach_success_rate: float | None
    misses: int
    regrasps: int
    fell: bool
    distance_m: float
    duration_s: float
    time_per_bar_s: float | None
    left_reach_attempts: int = 0
    left_reach_successes: int = 0
    left_reach_success_rate: float | None = None
    right_reach_attempts: int = 0
    right_reach_successes: int = 0
    right_reach_success_rate: float | None = None
    overspeed_s: float | None = None
    overspeed_joint: str | None = None
    overspeed_peak_s: float | None = None
    overspeed_peak_joint: str | None = None
    tilt_max_deg: float | None = None
    tilt_s: float | None = None
    #: the trial's fastest joint: its largest |q-dot| at any physics step (rad/s)
    joint_speed_max: float | None = None
    joint_speed_max_joint: str | None = None
    #: e - e_ref over the trial's policy steps (J): mean and root mean square
    energy_error_mean_j: float | None = None
    energy_error_rms_j: float | None = None
    envelope_stop_s: float | None = None
    envelope_stop_rule: str | None = None
    envelope_stop_depth_m: float | None = None
    #: the bars reached when the envelope stopped the trial (deploy would have stopped the
    #: robot there); the trial's ``bars_reached`` where it never fired
    bars_before_stop: int | None = None
    envelope_support_lost_s: float | None = None
    envelope_free_fall_s: float | None = None
    envelope_angular_rate_s: float | None = None
    envelope_joint_speed_s: float | None = None
    envelope_joint_position_s: float | None = None
    #: support_lost on the simulator's true hook heights, where the envelope (as deploy)
    #: reads the robot's estimate: what the estimate gains or misses
    support_lost_truth_s: float | None = None


def _rate(successes: int, attempts: int) -> float | None:
    return successes / attempts if attempts else None


def check_start(robot, course: Course) -> None:
    """The trials start with both hooks on bar 0: that must be possible on this course."""
    if len(course.bars) < 2:
        raise BrachiaError(f"course {course.name!r}: needs at least 2 bars to reach for one")
    bar = course.bars[0]
    pose = solve_hanging(robot, bar.center, bar.center, bar_radius=bar.radius, heading=bar.yaw)
    torso = robot.link(robot.torso_link)
    half_height = 0.5 * max(c.size[2] for c in torso.collisions if c.kind == "box")
    clearance = pose.base_pos[2] - half_height
    if clearance < 0.05:
        raise BrachiaError(
            f"course {course.name!r}: the robot cannot start on bar 0 (height "
            f"{bar.center[2]:.2f} m): hanging from it, its torso would be {clearance:+.2f} m "
            "above the floor"
        )


def _course_distances(course: Course) -> np.ndarray:
    c = np.array([b.center for b in course.bars])[:, :2]
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])


def eval_engine_config(engine: str, episodes: int, threads: int = 0):
    """The engine config ``brachia eval`` steps with: the physics gets the cores, torch one
    thread (set now). A trial's outcome depends on the plan (lab/gap.md, section
    5), so everything that must match eval's figures builds its engine with this."""
    from brachia_cli.engines.base import EngineConfig

    plan = plan_evaluation(engine, episodes, threads)
    return EngineConfig(threads=plan.physics_threads, workers=plan.workers)


def with_motors(task: TaskConfig, motor_model: bool | None = None,
                command_delay: int | None = None) -> TaskConfig:
    """``task`` with its motor model and command delay replaced where given (a given
    delay holds in every trial: its randomisation range is dropped)."""
    motors = task.motors
    if motor_model is not None:
        motors = replace(motors, torque_speed=bool(motor_model))
    randomization = task.randomization
    if command_delay is not None:
        motors = replace(motors, command_delay=int(command_delay))
        randomization = replace(randomization, command_delay=None)
    return replace(task, motors=motors, randomization=randomization)


def make_eval_env(policy, robot, course: Course, engine: str, episodes: int, seconds: float,
                  seed: int, randomize: bool, engine_config=None,
                  lost_support_s: float | None = None, motor_model: bool | None = None,
                  command_delay: int | None = None):
    """The evaluation env: the policy's task (its training's, with a shipped policy's
    rules), noise off, the hardware start; ``lost_support_s`` (s), if given, replaces
    the task's swap on a lost support; ``motor_model`` and ``command_delay`` (physics
    steps, every trial), if given, replace the task's ``motors`` settings."""
    from brachia_cli.task.env import BrachiationEnv

    check_start(robot, course)
    task = policy.task_config() if policy else TaskConfig()
    task = replace(task, episode_s=seconds, seed=seed, observation_noise=False,
                   domain_randomization=randomize, fixed_start=START,
                   num_bars=len(course.bars))
    if lost_support_s is not None:
        task = replace(task, lost_support_s=lost_support_s)
    task = with_motors(task, motor_model, command_delay)
    rewards = load_reward_config(reward=(policy.train_config.get("reward", "wgrl-d")
                                         if policy else "wgrl-d"))
    env = BrachiationEnv(robot, rewards, task, num_envs=episodes, engine=engine,
                         courses=course, engine_config=engine_config)
    env.training = False
    env.auto_reset = False
    return env


def watch_trials(policy, robot, course: Course, episodes: int, seconds: float, record,
                 seed: int = 0) -> None:
    """``brachia eval``'s MuJoCo trials (the hardware start, noise off, eval's threads),
    calling ``record(env, obs, actions, live)`` at every step with the actor's
    observations (episodes, 27), the mean actions sent (episodes, J) and ``live``
    (episodes,), False for the trials that have ended (a fall or the time limit)."""
    env = make_eval_env(policy, robot, course, "mujoco", episodes, seconds, seed, True,
                        eval_engine_config("mujoco", episodes))
    ended = torch.zeros(episodes, dtype=torch.bool)

    def actions_fn(env):
        ended.copy_(ended | env.terminated | env.time_out)  # by the last step
        obs = env.get_observations()["policy"]
        actions = policy.act(obs)
        record(env, obs, actions, ~ended)
        return actions
    try:
        run_episodes(env, policy, course, actions_fn=actions_fn)
    finally:
        env.close()


def run_episodes(env, policy, course: Course, max_steps: int | None = None,
                 traces: bool = False, actions_fn=None, on_step=None,
                 max_tilt_deg: float = UPRIGHT_TILT_DEG, envelope=None) -> dict:
    """Step every env until its episode ends; returns per-episode metrics (and traces).

    ``on_step(step, max_steps, episodes_done, bars_so_far)``, if given, is called after
    every step (for progress). ``max_tilt_deg``: the torso tilt from upright past which a
    trial's ``tilt_s`` is recorded. ``envelope``: the safety envelope to judge the trials
    by (default: the robot's, :func:`brachia_cli.envelope.load_envelope`)."""
    n = env.num_envs
    max_steps = max_steps or env.max_episode_length
    distances = torch.as_tensor(_course_distances(course), dtype=torch.float32)
    start_bar = env.support_bar.clone()
    finished = torch.zeros(n, dtype=torch.bool)
    fell = torch.zeros(n, dtype=torch.bool)
    steps = torch.zeros(n, dtype=torch.long)
    attempts = torch.zeros(n, dtype=torch.long)
    successes = torch.zeros(n, dtype=torch.long)
    misses = torch.zeros(n, dtype=torch.long)
    regrasps = torch.zeros(n, dtype=torch.long)
    misses_in_phase = torch.zeros(n, dtype=torch.long)
    hand_attempts = torch.zeros(n, 2, dtype=torch.long)  # (num_envs, left/right)
    hand_successes = torch.zeros(n, 2, dtype=torch.long)
    in_attempt = torch.zeros(n, dtype=torch.bool)
    final_bar = env.support_bar.clone()
    rows = torch.arange(n)
    overspeed_step = torch.full((n,), -1, dtype=torch.long)
    overspeed_joint = torch.full((n,), -1, dtype=torch.long)
    peak_step = torch.full((n,), -1, dtype=torch.long)
    peak_joint = torch.full((n,), -1, dtype=torch.long)
    tilt_max = torch.zeros(n)
    speed_max = torch.zeros(n, len(env.robot.joints))  # (n, J) rad/s
    tilt_step = torch.full((n,), -1, dtype=torch.long)
    energy_errors: list[np.ndarray] = []  # per step: (n,) e - e_ref, NaN once finished
    robot = env.robot
    envelope = envelope or load_envelope(envelope_path(robot))
    monitor = EnvelopeMonitor(envelope, n, robot.velocity_limit, robot.lower, robot.upper)
    truth = SupportLostWindow(envelope["support_lost"])  # on the true hook heights
    truth_step = np.full(n, -1)
    rule_step = np.full((n, len(RULES)), -1)  # (N, rules) the step each rule first fired
    stop_depth = np.full(n, np.nan)
    stop_bars = np.full(n, -1)
    last_vel = None
    record: list[dict] = []
    obs = env.get_observations()
    for step in range(max_steps):
        target = env.target_bar.clone()
        if actions_fn is not None:
            actions = actions_fn(env)
        else:
            actions = policy.act(obs["policy"])
        actions = torch.where(finished[:, None], torch.zeros_like(actions), actions)
        obs, _, dones, extras = env.step(actions)
        live = ~finished
        # reach attempts against the bar that was the target during this step
        reaching = torch.where(env.reached, 1 - env.phase, env.phase)  # the hand during the step
        hook = env._sagittal(env.hook_pos[rows, reaching])
        bar = env._sagittal(env.bar_centre[rows, target.clamp(max=env.bar_centre.shape[1] - 1)])
        d = (hook - bar).norm(dim=-1)
        start_attempt = live & ~in_attempt & (d < ATTEMPT_RADIUS)
        attempts += start_attempt.long()
        hand_attempts[rows, reaching] += start_attempt.long()
        in_attempt |= start_attempt
        success = live & env.reached
        successes += success.long()
        hand_successes[rows, reaching] += success.long()
        regrasps += (success & (misses_in_phase > 0)).long()
        misses_in_phase = torch.where(success, torch.zeros_like(misses_in_phase),
                                      misses_in_phase)
        miss = live & in_attempt & ~success & (d > ATTEMPT_EXIT)
        misses += miss.long()
        misses_in_phase += miss.long()
        in_attempt &= ~(success | miss)
        speed = env.qd.abs() / env.qd_limit
        first = live & (overspeed_step < 0) & (speed > 1.0).any(dim=1)
        overspeed_step = torch.where(first, steps, overspeed_step)
        overspeed_joint = torch.where(first, speed.argmax(dim=1), overspeed_joint)
        peak = env.qd_peak / env.qd_limit
        first = live & (peak_step < 0) & (peak > 1.0).any(dim=1)
        peak_step = torch.where(first, steps, peak_step)
        peak_joint = torch.where(first, peak.argmax(dim=1), peak_joint)
        speed_max = torch.where(live[:, None], torch.maximum(speed_max, env.qd_peak), speed_max)
        tilt = env.torso_tilt_deg()
        tilt_max = torch.where(live, torch.maximum(tilt_max, tilt), tilt_max)
        first = live & (tilt_step < 0) & (tilt > max_tilt_deg)
        tilt_step = torch.where(first, steps, tilt_step)
        error = (env.torso_energy - env.energy_reference).numpy().astype(float)
        energy_errors.append(np.where(live.numpy(), error, np.nan))
        # the envelope, on what the robot would measure: the IMU's specific force (the
        # torso's acceleration less gravity, in the torso frame; none at the first step: no
        # velocity before) and the hooks' points in the torso frame (forward kinematics)
        quat = env.base_quat.numpy().astype(float)
        R_t = np.swapaxes(quat_to_rot(quat), -1, -2)  # world -> torso
        vel = env.base_lin_vel.numpy().astype(float)
        accel = None if last_vel is None else np.einsum(
            "nij,nj->ni", R_t, (vel - last_vel) / env.dt + [0.0, 0.0, GRAVITY])
        last_vel = vel
        hook_world = env.hook_pos.numpy().astype(float)
        hooks_torso = np.einsum("nij,nhj->nhi", R_t,
                                hook_world - env.base_pos.numpy().astype(float)[:, None])
        fired = monitor.update(env.dt, quat, env.ang_vel_b.numpy(), env.q.numpy(),
                               env.qd_peak.numpy(), accel,
                               hooks_torso if accel is not None else None)
        lost = truth.update(monitor.t, hook_world[:, :, 2])
        truth_step[live.numpy() & (truth_step < 0) & lost] = int(step)
        alive = live.numpy()
        stopped = (rule_step >= 0).any(axis=1)
        for r, name in enumerate(RULES):
            first = alive & (rule_step[:, r] < 0) & fired[name]
            rule_step[first, r] = int(step)
        now = alive & ~stopped & (rule_step >= 0).any(axis=1)
        bar_z = env.bar_centre[rows, env.support_bar, 2]
        stop_depth[now] = (bar_z - env.base_pos[:, 2]).numpy()[now]
        stop_bars[now] = env.bars_reached.numpy()[now]
        steps += live.long()
        final_bar = torch.where(live, env.support_bar, final_bar)
        if traces:
            record.append({
                "base_pos": env.base_pos.clone(), "base_quat": env.base_quat.clone(),
                "base_lin_vel": env.base_lin_vel.clone(), "q": env.q.clone(),
                "energy": env.torso_energy.clone(), "phase": env.phase.clone(),
                "bars_reached": env.bars_reached.clone(), "hook_pos": env.hook_pos.clone(),
                "hook_engaged": env.hook_engaged.clone(), "live": live.clone(),
            })
        fell |= live & env.terminated
        finished |= dones
        if on_step is not None:
            on_step(step + 1, max_steps, int(finished.sum()), int(env.bars_reached.sum()))
        if finished.all():
            break
    dt = env.dt
    errors = np.stack(energy_errors, axis=1) if energy_errors else np.full((n, 0), np.nan)
    episodes = []
    for e in range(n):
        bars = int(env.bars_reached[e])
        duration = float(steps[e]) * dt
        att = int(attempts[e])
        per_hand = {}
        for h, hand in enumerate(HANDS):
            h_att, h_succ = int(hand_attempts[e, h]), int(hand_successes[e, h])
            per_hand.update({f"{hand}_reach_attempts": h_att,
                             f"{hand}_reach_successes": h_succ,
                             f"{hand}_reach_success_rate": _rate(h_succ, h_att)})
        episodes.append(EpisodeMetrics(
            episode=e, bars_reached=bars, reach_attempts=att,
            reach_successes=int(successes[e]),
            reach_success_rate=_rate(int(successes[e]), att),
            misses=int(misses[e]), regrasps=int(regrasps[e]), fell=bool(fell[e]),
            distance_m=float(distances[final_bar[e]] - distances[start_bar[e]]),
            duration_s=duration,
            time_per_bar_s=(duration / bars) if bars else None,
            **per_hand,
            **_overspeed(int(overspeed_step[e]), int(overspeed_joint[e]), dt,
                         env.robot.joint_names),
            **_overspeed(int(peak_step[e]), int(peak_joint[e]), dt, env.robot.joint_names,
                         "overspeed_peak"),
            tilt_max_deg=round(float(tilt_max[e]), 2),
            joint_speed_max=round(float(speed_max[e].max()), 3),
            joint_speed_max_joint=env.robot.joint_names[int(speed_max[e].argmax())],
            tilt_s=round((int(tilt_step[e]) + 1) * dt, 6) if tilt_step[e] >= 0 else None,
            **_energy_error(errors[e]),
            **_envelope_metrics(rule_step[e], float(stop_depth[e]), dt),
            bars_before_stop=int(stop_bars[e]) if stop_bars[e] >= 0 else bars,
            support_lost_truth_s=(round((int(truth_step[e]) + 1) * dt, 6)
                                  if truth_step[e] >= 0 else None),
        ))
    out = {"episodes": episodes, "energy_errors": errors[np.isfinite(errors)]}
    if traces:
        out["traces"] = record
    return out


def _envelope_metrics(rule_step: np.ndarray, depth: float, dt: float) -> dict:
    """The envelope's fields of one trial: each rule's first time, and the stop."""
    out = {f"envelope_{name}_s": round((int(s) + 1) * dt, 6) if s >= 0 else None
           for name, s in zip(RULES, rule_step, strict=True)}
    fired = [(int(s), r) for r, s in enumerate(rule_step) if s >= 0]
    if fired:
        s, r = min(fired)  # the first to fire; on a tie, the first in RULES
        out.update(envelope_stop_s=round((s + 1) * dt, 6), envelope_stop_rule=RULES[r],
                   envelope_stop_depth_m=round(depth, 4))
    return out


def envelope_totals(episodes: list[EpisodeMetrics]) -> dict:
    """The envelope judged on the trials: how many it stops, how many fell, the falls it
    stops while the trial still runs (the torso then less than ``fall_drop``, 1.3 m, below
    the support bar: 0.3 m deeper than any good trial's torso goes), the non-falling trials
    it stops, and the trials each rule stops first."""
    stopped = [e for e in episodes if e.envelope_stop_s is not None]
    falls = [e for e in episodes if e.fell]
    caught = [e for e in falls if e.envelope_stop_s is not None
              and e.envelope_stop_s < e.duration_s]
    good = [e for e in episodes if not e.fell]
    good_stopped = [e for e in good if e.envelope_stop_s is not None]
    before = [e.bars_reached if e.bars_before_stop is None else e.bars_before_stop
              for e in episodes]
    return {
        "envelope_stopped": len(stopped),
        # bars per trial as deploy would run it: each trial's bars until the envelope's stop
        "bars_before_stop_mean": float(np.mean(before)) if before else None,
        "envelope_falls": len(falls),
        "envelope_falls_stopped_before_drop": len(caught),
        "envelope_non_falling": len(good),
        "envelope_non_falling_stopped": len(good_stopped),
        **{f"envelope_stopped_by_{name}": sum(e.envelope_stop_rule == name for e in stopped)
           for name in RULES},
    }


def _overspeed(step: int, joint: int, dt: float, names, key: str = "overspeed") -> dict:
    if step < 0:
        return {}
    return {f"{key}_s": round((step + 1) * dt, 6), f"{key}_joint": names[joint]}


def summarize(episodes: list[EpisodeMetrics]) -> dict:
    att = sum(e.reach_attempts for e in episodes)
    succ = sum(e.reach_successes for e in episodes)
    bars = [e.bars_reached for e in episodes]
    tpb = [e.time_per_bar_s for e in episodes if e.time_per_bar_s is not None]
    per_hand = {}
    for hand in HANDS:
        h_att = sum(getattr(e, f"{hand}_reach_attempts") for e in episodes)
        h_succ = sum(getattr(e, f"{hand}_reach_successes") for e in episodes)
        per_hand.update({f"{hand}_reach_attempts": h_att, f"{hand}_reach_successes": h_succ,
                         f"{hand}_reach_success_rate": _rate(h_succ, h_att)})
    return {
        "episodes": len(episodes),
        "bars_reached_mean": float(np.mean(bars)),
        "bars_reached_min": int(min(bars)),
        "bars_reached_max": int(max(bars)),
        "bars_reached_total": int(sum(bars)),
        "reach_attempts": att,
        "reach_successes": succ,
        "reach_success_rate": (succ / att) if att else None,
        "misses": sum(e.misses for e in episodes),
        "regrasps": sum(e.regrasps for e in episodes),
        "falls": sum(e.fell for e in episodes),
        "distance_m_mean": float(np.mean([e.distance_m for e in episodes])),
        "time_per_bar_s_mean": float(np.mean(tpb)) if tpb else None,
        **per_hand,
        "overspeeds": sum(e.overspeed_s is not None for e in episodes),
        "overspeeds_peak": sum(e.overspeed_peak_s is not None for e in episodes),
        "tilts": sum(e.tilt_s is not None for e in episodes),
        "tilt_max_deg_median": _median([e.tilt_max_deg for e in episodes]),
        **_speed_totals(episodes),
        **envelope_totals(episodes),
    }


def _median(values) -> float | None:
    values = [v for v in values if v is not None]
    return round(float(np.median(values)), 2) if values else None


def _energy_error(errors: np.ndarray) -> dict:
    """One trial's e - e_ref (J, NaN after it ended): mean and RMS over its steps."""
    errors = errors[np.isfinite(errors)]
    if errors.size == 0:
        return {"energy_error_mean_j": None, "energy_error_rms_j": None}
    return {"energy_error_mean_j": round(float(errors.mean()), 3),
            "energy_error_rms_j": round(float(np.sqrt(np.mean(errors ** 2))), 3)}


def energy_error_totals(errors: np.ndarray) -> dict:
    """The distribution of e - e_ref (J) over every step of every trial: percentiles."""
    if errors.size == 0:
        return {f"energy_error_p{q}_j": None for q in (5, 50, 95)}
    return {f"energy_error_p{q}_j": round(float(np.percentile(errors, q)), 3)
            for q in (5, 50, 95)}


def _speed_totals(episodes) -> dict:
    """The trials' fastest joints: the median and the largest of their peak speeds."""
    peaks = [e.joint_speed_max for e in episodes if e.joint_speed_max is not None]
    if not peaks:
        return {"joint_speed_max_median": None, "joint_speed_max": None}
    return {"joint_speed_max_median": round(float(np.median(peaks)), 3),
            "joint_speed_max": round(float(max(peaks)), 3)}


def evaluate(policy, robot, course: Course, engine: str = "mujoco", episodes: int = 10,
             seconds: float = 60.0, seed: int = 0, randomize: bool = True,
             trace_dir: Path | None = None, engine_config=None, on_step=None,
             lost_support_s: float | None = None, motor_model: bool | None = None,
             command_delay: int | None = None) -> dict:
    """Run ``episodes`` trials of ``policy`` on ``course``; metrics and optional traces
    (``on_step``: see :func:`run_episodes`)."""
    env = make_eval_env(policy, robot, course, engine, episodes, seconds, seed, randomize,
                        engine_config, lost_support_s, motor_model, command_delay)
    swap_s = env.task_cfg.lost_support_s  # as given, or as the policy was trained
    motors = env.task_cfg.motors
    try:
        result = run_episodes(env, policy, course, traces=trace_dir is not None,
                              on_step=on_step)
    finally:
        env.close()
    report = {"course": course.name, "engine": engine, "seconds": seconds, "seed": seed,
              "randomize": randomize, "lost_support_s": swap_s,
              "motor_model": motors.torque_speed, "command_delay": motors.command_delay,
              "command_delay_range": env.task_cfg.randomization.command_delay,
              "supply_voltage_range": (env.task_cfg.randomization.supply_voltage
                                       if motors.torque_speed and randomize else None),
              "per_episode": [asdict(e) for e in result["episodes"]],
              "total": {**summarize(result["episodes"]),
                        **energy_error_totals(result["energy_errors"])}}
    if trace_dir is not None:
        report["traces"] = write_traces(result["traces"], course, engine, env.dt, trace_dir,
                                        robot.energy_reference)
    return report


def write_traces(record, course: Course, engine: str, dt: float, out: Path,
                 energy_reference: float) -> list[str]:
    """One ``.npz`` per episode (the format of brachia_cli/analysis/trace_io.py)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    keys = [k for k in record[0] if k != "live"]
    stacked = {k: torch.stack([r[k] for r in record]).numpy() for k in keys}
    live = torch.stack([r["live"] for r in record]).numpy()
    paths = []
    for e in range(live.shape[1]):
        t_len = int(live[:, e].sum())
        arrays = {k: v[:t_len, e] for k, v in stacked.items()}
        arrays["t"] = (np.arange(t_len) + 1) * dt
        arrays["energy_reference"] = np.array(energy_reference)
        arrays["course_yaml"] = np.array(dump_course_text(course))
        arrays["engine"] = np.array(engine)
        arrays["label"] = np.array(f"{course.name} {engine} episode {e}")
        path = out / f"episode_{e:03d}.npz"
        np.savez_compressed(path, **arrays)
        paths.append(str(path))
    return paths


__all__ = ["evaluate", "summarize", "run_episodes", "make_eval_env", "EpisodeMetrics",
           "eval_engine_config", "envelope_totals", "UPRIGHT_TILT_DEG"]
