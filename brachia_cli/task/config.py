"""Every number of the task in one place (Playground-style ``default_config``)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from brachia_cli import plugins
from brachia_cli.errors import BrachiaError, read_yaml
from brachia_cli.task.course_curriculum import CourseCurriculumConfig, check_course_curriculum

#: the r_pos variants of the paper's Table II (a to d), as --reward names (their field
#: functions, for the figures: builtin.rewards.R_POS_FIELDS)
R_POS_VARIANTS = ("wgrl-a", "wgrl-b", "wgrl-c", "wgrl-d")
#: TaskConfig.joint_speed: which joint speed the velocity rules read
JOINT_SPEEDS = ("sampled", "peak")


def check_joint_speed(value, where: str) -> None:
    """A one-line error naming ``where`` unless ``value`` is one of JOINT_SPEEDS."""
    if value not in JOINT_SPEEDS:
        from brachia_cli.errors import BrachiaError

        raise BrachiaError(f"{where} {value!r} must be one of {', '.join(JOINT_SPEEDS)}")


@dataclass(frozen=True)
class WaypointConfig:
    """Waypoints of one reaching phase, in the sagittal plane (along-travel, up) in m,
    relative to a bar axis (docs/wgrl.md has the picture and the measurements).

    ``reference`` is the point of the reaching hand that follows them: ``"tip"`` (the
    default: the centre of the hook arc's free end), ``"hand"`` (the hand link's origin,
    the wrist joint) or ``"hook"`` (the arc centre, which sits on the bar axis while
    hooked). The offsets below are for ``"tip"``; saved configs keep the reference and
    offsets they were trained with. The geometry, measured on the model:

    - w1: the tip turned up over the reaching bar. While hooked the tip can only move on
      a circle about the bar; it rises over the top when the hand rotates backward (the
      paper's detach motion, which turns the hook's opening forward and lets the bar
      out), and it drops under the bar when the wrist pivots back and up (the motion
      that locks the hook). So releasing makes progress toward w1 and locking loses it.
    - w2: behind and below the bar the hand leaves: the hook backs away from it, so the
      bar slips out through the turned hook's opening (moving forward would re-hook it).
    - w3: beneath the support bar, in front of it (the free hand passes under the
      support bar without touching it).
    - w4: the tip above and behind the target bar, clear of its top.
    - w5: the tip on the target bar's far side at seat height: the arc has wrapped the
      bar from above, as in a seated hook.
    """

    reference: str = "tip"  # "tip", "hand" (wrist) or "hook" (arc centre)
    #: how a pass is checked: "swept" (the point's path over the last policy step came
    #: within the threshold; 50 Hz sampling cannot step over a waypoint) or "point"
    #: (the position at the step, the paper's Eq. 6 read literally)
    pass_check: str = "swept"
    w1: tuple[float, float] = (0.012, 0.022)  # relative to the reaching hand's bar
    w2: tuple[float, float] = (-0.10, -0.25)  # relative to the bar named by w2_anchor
    #: w2's bar: "reach" (the bar the hand leaves: the w1 -> w2 leg goes back and down,
    #: so the bar leaves the turned hook through its opening from one-bar and two-bar
    #: starts alike) or "support" (the first designs)
    w2_anchor: str = "reach"
    w3: tuple[float, float] = (0.12, -0.30)  # relative to the support bar
    w4: tuple[float, float] = (-0.08, 0.07)  # relative to the target bar
    w5: tuple[float, float] = (0.035, -0.005)  # relative to the target bar
    threshold_start: float = 0.03  # initial normalised threshold (paper: 0.03)
    threshold_step: float = 0.01  # growth per curriculum update
    #: the cap of each waypoint's threshold, or one cap for all. w5's stays at 0.3: at
    #: 0.6 its ball (8 cm) took in tips still behind the target bar, and a run learned to
    #: pass w5 there and never go over the bar (lab/training.md)
    threshold_max: float | tuple[float, ...] = (0.6, 0.6, 0.6, 0.6, 0.3)
    min_segment: float = 0.05  # m: floor for a segment length when normalising
    #: after w5 is passed (the target stays w5 until the reach counts), l~ and cos theta
    #: stay on the w4 -> w5 leg. Without it the leg is w5 -> w5, of length min_segment:
    #: a hand 30 cm from w5 had l~ = 6 and r_pos = -9 per second, so passing w5 without
    #: seating at once cost more than not passing it (docs/wgrl.md)
    keep_last_leg: bool = True
    curriculum_interval: int = 24  # policy steps between curriculum updates (one rollout)
    #: a waypoint is decided only once at least this many ended phases voted on it;
    #: until then its votes carry over to the next update (a few phases are noise)
    curriculum_min_phases: int = 8
    #: which ended phases vote on waypoint k: "leg" (those that got to the leg to k,
    #: i.e. passed w_{k-1} or started there: a phase that fell on the way to w2 says
    #: nothing about w4) or "all" (every phase that started before k)
    curriculum_votes: str = "leg"


@dataclass(frozen=True)
class RandomizationConfig:
    friction: tuple[float, float] = (0.5, 1.2)
    mass_scale: tuple[float, float] = (0.9, 1.1)  # per link
    com_offset: float = 0.02  # m, uniform per axis, torso; a quarter of it on arm links
    course_interval: float = 0.02  # m (SPEC)
    course_height: float = 0.04  # m (SPEC)
    course_yaw: float = 0.2  # rad (SPEC)
    joint_noise: float = 0.01  # rad: more can move a hook off its bar (~2 cm slack)
    #: the motors' supply voltage over nominal, uniform per episode (with the motor model
    #: on it scales the no-load speed and stall torque; docs/motors.md)
    supply_voltage: tuple[float, float] = (0.9, 1.1)
    #: command delay in physics steps, a whole number uniform in [low, high] per episode
    #: (the HIL's measured range, docs/motors.md); None: the nominal
    #: ``motors.command_delay`` in every episode
    command_delay: tuple[int, int] | None = (0, 2)
    #: the hook-bar contact's softness, uniform per episode (``Engine.
    #: set_contact_softness``: 1 sinks a hook under load as MuJoCo's nominal contact, s
    #: about s times as deep, in both engines; docs/physics.md); None (the default): each
    #: engine's own contact, nothing drawn
    contact_softness: tuple[float, float] | None = None
    #: every joint's PD gains kp and kd (robot.yaml) times a scale uniform per episode
    #: and env, one for kp and one for kd; (1, 1) (the default): the robot's gains,
    #: nothing drawn
    kp_scale: tuple[float, float] = (1.0, 1.0)
    kd_scale: tuple[float, float] = (1.0, 1.0)


@dataclass(frozen=True)
class MotorConfig:
    """The motors and the control loop as the task simulates them (docs/motors.md)."""

    #: the torque-speed line of each motor (the robot file's motor constants) clips the
    #: PD torque every physics step; False: the constant peak-torque clip
    torque_speed: bool = True
    #: physics steps between the policy issuing a target and the motors having it, beyond
    #: the observation's built-in one step (the state at the start of the last physics
    #: step); the real loop's figure, measured with ``brachia delays`` on a HIL deploy
    #: log with the CAN wire timed (docs/motors.md)
    command_delay: int = 1


@dataclass(frozen=True)
class NoiseConfig:
    """Uniform noise added to the actor's observation in training."""

    ang_vel: float = 0.2
    gravity: float = 0.05
    q: float = 0.01
    qd: float = 1.5


@dataclass(frozen=True)
class TerminationTerm:
    """One termination term: the ``brachia.terminations`` plugin ``name``, called each
    step as ``name(env, **params)`` (:mod:`brachia_cli.task.terminations`).
    ``time_out``: its ends are truncations (PPO bootstraps their value, no termination
    penalty), else failures (the penalty). ``training_only``: it does not run while the
    env is not training (evaluation, measurement)."""

    name: str
    params: dict = field(default_factory=dict)
    time_out: bool = False
    training_only: bool = False


#: what a termination entry of a task config may set
TERMINATION_FIELDS = ("name", "params", "time_out", "training_only")


def parse_terminations(entries) -> tuple[TerminationTerm, ...]:
    """``TaskConfig.terminations`` from a config's list: each entry a plugin name, a
    mapping of :data:`TERMINATION_FIELDS`, or a :class:`TerminationTerm`. A malformed
    entry is a ValueError naming it."""
    if isinstance(entries, str | dict) or not isinstance(entries, list | tuple):
        raise ValueError(f"field 'terminations': must be a list of termination terms, "
                         f"got {entries!r}")
    terms = []
    for i, entry in enumerate(entries):
        where = f"field 'terminations' entry {i + 1}"
        if isinstance(entry, str):
            entry = {"name": entry}
        if isinstance(entry, TerminationTerm):
            terms.append(entry)
            continue
        if not isinstance(entry, dict):
            raise ValueError(f"{where}: must be a term name or a mapping, got {entry!r}")
        unknown = sorted(set(entry) - set(TERMINATION_FIELDS))
        if unknown:
            raise ValueError(f"{where}: unknown field(s) {', '.join(unknown)}; choices: "
                             f"{', '.join(TERMINATION_FIELDS)}")
        name, params = entry.get("name"), entry.get("params") or {}
        if not isinstance(name, str) or not name:
            raise ValueError(f"{where}: field 'name' must be a termination term's name")
        if not isinstance(params, dict):
            raise ValueError(f"{where} ({name}): field 'params' must be a mapping")
        flags = {key: entry.get(key, False) for key in ("time_out", "training_only")}
        for key, value in flags.items():
            if not isinstance(value, bool):
                raise ValueError(f"{where} ({name}): field '{key}' must be true or false, "
                                 f"got {value!r}")
        terms.append(TerminationTerm(name, dict(params), **flags))
    return tuple(terms)


@dataclass(frozen=True)
class TaskConfig:
    episode_s: float = 20.0
    action_scale: float = 0.5  # rad per unit action around the default pose
    action_clip: float = 5.0
    num_bars: int = 12  # bars of each env's training course
    bar_spacing: float = 0.4
    max_start_bar: int = 2
    same_bar_start_prob: float = 0.5
    #: fraction of training resets that start mid-reach (the paper: "posture and motion
    #: phase are randomly selected"): the reaching hand free at waypoint w2, w3 or w4
    #: (chosen uniformly), that waypoint counted as passed, the torso hanging from the
    #: support hand with a forward speed from ``mid_reach_speed`` (m/s). Without them a
    #: policy meets w4-w5 only after learning w1-w3. Not used with ``fixed_start``.
    mid_reach_prob: float = 0.25
    mid_reach_speed: tuple[float, float] = (-0.3, 0.6)
    reach_hold_steps: int = 10  # the reaching hook must hold the target bar 0.2 s
    #: training only: a reaching phase that has not reached its bar this many seconds
    #: after it began (a reset or the last reach) ends the episode as a failure, with
    #: the termination penalty (logged as ``Episode/stalls``). 0 = off. Without it a
    #: policy may hang, or park its hand short of the bar, collecting r_pos for the
    #: whole episode (docs/wgrl.md, "A deadline for the reach").
    phase_timeout_s: float = 0.0
    #: A joint faster than this times its motor's speed limit ends the episode as a
    #: failure with the termination penalty (training only; logged as
    #: ``Episode/overspeeds``), as deploy's velocity rule stops the robot. 0 = off. The
    #: sim does not limit joint speed, and a policy trained without it whips its wrists
    #: past the AK70-10's 24 rad/s (measured in HIL: docs/deploy.md).
    overspeed_ratio: float = 0.0
    #: The torso tilted from upright more than this many degrees ends the episode as a
    #: failure with the termination penalty (training only; logged as ``Episode/tilts``),
    #: as deploy's IMU rule once stopped the robot at 75 (deploy no longer does: the
    #: envelope, robots/<robot>/envelope.yaml, replaced it; docs/deploy.md).
    #: Not while a reset settles, as ``overspeed_ratio``. 0 = off.
    tilt_limit_deg: float = 0.0
    #: The joint speed the task's velocity rules read (``overspeed_ratio`` and the
    #: ``joint_vel_limit`` penalty): "sampled", q-dot at the policy step (50 Hz: the
    #: paper's |q-dot|), or "peak", the largest |q-dot| at the period's physics steps
    #: (200 Hz), which is what deploy's velocity rule reads from every motor reply. A
    #: policy trained on "sampled" kicks between its steps: in the first second of 120
    #: flat400 trials, a joint of the default shipped 2026-12-21 passes its limit in 107
    #: at 200 Hz and in 3 at 50 Hz (lab/gap.md, section 11).
    joint_speed: str = "sampled"
    #: Each joint's target moves at most this fraction of its motor's speed limit per
    #: second (per policy step: ratio x limit x dt) from the target before it; 0 = off.
    #: The env and deploy apply the same bound (:func:`brachia_cli.task.targets.
    #: bound_target_step`), so a policy trained with it deploys with it. A policy's
    #: target jump from a still hang whips a light joint past its motor's limit within
    #: 10 ms (lab/hil_hw4_default.md); a bounded step asks the PD for less.
    target_speed_ratio: float = 0.0
    #: When the support hook has been off its bar this long (s) while the reaching hook
    #: holds a bar behind the support's (so not from a hang with both hooks on one bar,
    #: where the phase names the hand that reaches), the hands swap roles: the holding hand is the
    #: support on its bar, the free one reaches for the bar ahead of it (from w2), and a
    #: reach lost so is taken off ``bars_reached``. In training and evaluation. Without
    #: it a reach whose new grip slips off leaves the phase asking the only hand on a bar
    #: to let go: 7 of 10 of wgrl9-finetune2-s0's 60 s flat400 trials hung so for the rest
    #: of the trial (lab/stalls_flat400.md). 0 = off (configs saved before it).
    lost_support_s: float = 0.5
    #: The reaching hook off every bar while its target is still w1 (the release: the tip
    #: turned up over the bar it holds) moves the target on to w2: the hook has let go,
    #: by another way than w1's. Without it the guidance then pays the free hand for going
    #: back up over the bar it left, and the fine-tunes' trials that reach no bar end so,
    #: hanging from the other hand with the target still w1 (lab/gap.md). Off by
    #: default: its one fine-tune (wgrl12-release-s3) lost the start from the still hang
    #: sooner than the same run without it (lab/training.md).
    release_passes_w1: bool = False
    #: training only: the share of resets that restart an env from the state it had at
    #: its last reach in an earlier episode (the whole physical state and the phase,
    #: the reach's snapshot used once), instead of a hanging start. A run's own reaches
    #: carry the drift of long traversals (hands closer or crossed on the bars, the body
    #: yawed: lab/stalls_flat400.md) that hanging starts never show, and a
    #: chain of restarts is a traversal longer than ``episode_s``. 0 = off.
    restart_prob: float = 0.0
    fall_drop: float = 1.3  # m below the support bar: fallen
    no_contact_steps: int = 25  # 0.5 s with neither hook on a bar: fallen
    #: termination terms beyond those the fields above select (fall_drop,
    #: no_contact_steps, phase_timeout_s, overspeed_ratio, tilt_limit_deg, episode_s:
    #: :func:`brachia_cli.task.terminations.termination_terms`), each a
    #: ``brachia.terminations`` plugin by name or a mapping (``name``, ``params``,
    #: ``time_out``, ``training_only``); an episode's end counts under the first term
    #: that ended it, these after the selected ones
    terminations: tuple[TerminationTerm, ...] = ()
    #: (left bar, right bar, phase) for every reset, e.g. (0, 0, 1) for evaluation:
    #: both hooks on bar 0, the right hand reaches first (the paper's hardware start)
    fixed_start: tuple[int, int, int] | None = None
    observation_noise: bool = True
    domain_randomization: bool = True
    #: the critic also sees the waypoint target (index / 5, p_ref - p, l~): r_pos and
    #: r_succ depend on them, and without them the critic cannot tell w1 from w4
    critic_waypoints: bool = True
    seed: int = 0
    waypoints: WaypointConfig = field(default_factory=WaypointConfig)
    randomization: RandomizationConfig = field(default_factory=RandomizationConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    motors: MotorConfig = field(default_factory=MotorConfig)
    #: training courses drawn per env and per reset at a curriculum level
    #: (:mod:`brachia_cli.task.course_curriculum`); off (``levels: 0``) by default
    course_curriculum: CourseCurriculumConfig = field(default_factory=CourseCurriculumConfig)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> TaskConfig:
        data = dict(data)
        if data and "critic_waypoints" not in data:
            data["critic_waypoints"] = False  # saved before the field: the 183-dim critic
        wp_data = dict(data.pop("waypoints", {}))
        if wp_data and "reference" not in wp_data:
            wp_data["reference"] = "hook"  # configs saved before the field existed
        if wp_data and "curriculum_votes" not in wp_data:
            wp_data["curriculum_votes"] = "all"  # likewise
        if wp_data and "w2_anchor" not in wp_data:
            wp_data["w2_anchor"] = "support"  # likewise
        if wp_data and "pass_check" not in wp_data:
            wp_data["pass_check"] = "point"  # likewise
        if wp_data and "keep_last_leg" not in wp_data:
            wp_data["keep_last_leg"] = False  # likewise
        wp = WaypointConfig(**{k: tuple(v) if isinstance(v, list) else v
                               for k, v in wp_data.items()})
        rnd_data = {k: tuple(v) if isinstance(v, list) else v
                    for k, v in data.pop("randomization", {}).items()}
        if data and "motors" not in data:
            # saved before the motor model: as it trained, constant torque, no delay
            data["motors"] = {"torque_speed": False, "command_delay": 0}
            rnd_data.setdefault("command_delay", None)
        rnd = RandomizationConfig(**rnd_data)
        noise = NoiseConfig(**data.pop("noise", {}))
        motors = MotorConfig(**data.pop("motors", {}))
        courses = CourseCurriculumConfig.from_dict(data.pop("course_curriculum", {}))
        if data.get("fixed_start") is not None:
            data["fixed_start"] = tuple(data["fixed_start"])
        if data and "mid_reach_prob" not in data:
            data["mid_reach_prob"] = 0.0  # saved before mid-reach starts existed
        if data and "lost_support_s" not in data:
            data["lost_support_s"] = 0.0  # saved before the swap existed
        if data and "release_passes_w1" not in data:
            data["release_passes_w1"] = False  # saved before the field existed
        if "mid_reach_speed" in data:
            data["mid_reach_speed"] = tuple(data["mid_reach_speed"])
        if "terminations" in data:
            data["terminations"] = parse_terminations(data["terminations"])
        return cls(waypoints=wp, randomization=rnd, noise=noise, motors=motors,
                   course_curriculum=courses, **data)


#: the most command delay a task may ask for (EngineConfig.max_command_delay's default)
MAX_COMMAND_DELAY = 8


def check_motors(cfg: TaskConfig, where: str = "task config: field") -> None:
    """The motor and delay fields are in range, and the ranges :func:`check_randomization`
    checks: a one-line error naming the field."""
    delay = cfg.motors.command_delay
    if not isinstance(delay, int) or isinstance(delay, bool) or delay < 0:
        raise BrachiaError(f"{where} 'motors.command_delay': {delay!r} must be a whole "
                           "number of physics steps >= 0")
    if not isinstance(cfg.motors.torque_speed, bool):
        raise BrachiaError(f"{where} 'motors.torque_speed': {cfg.motors.torque_speed!r} "
                           "must be true or false")
    if delay > MAX_COMMAND_DELAY:
        raise BrachiaError(f"{where} 'motors.command_delay': {delay} is more than the "
                           f"engines' {MAX_COMMAND_DELAY} physics steps")

    def pair(value, number) -> bool:
        return (isinstance(value, (list, tuple)) and len(value) == 2
                and all(isinstance(v, number) and not isinstance(v, bool) for v in value))

    volts = cfg.randomization.supply_voltage
    if not pair(volts, (int, float)) or not 0 < volts[0] <= volts[1]:
        raise BrachiaError(f"{where} 'randomization.supply_voltage': {volts!r} must be "
                           "[low, high] with 0 < low <= high")
    span = cfg.randomization.command_delay
    if span is not None and (not pair(span, int) or not 0 <= span[0] <= span[1]
                             or span[1] > MAX_COMMAND_DELAY):
        raise BrachiaError(f"{where} 'randomization.command_delay': {span!r} must be "
                           f"[low, high] whole physics steps, 0 <= low <= high <= "
                           f"{MAX_COMMAND_DELAY}")
    check_randomization(cfg, where)


def check_randomization(cfg: TaskConfig, where: str = "task config: field") -> None:
    """The ranges of the per-episode contact softness and PD gain scales are valid: a
    one-line error naming the field."""
    from brachia_cli.engines.base import CONTACT_SOFTNESS_RANGE  # heavy: not at start-up

    r = cfg.randomization

    def span(value) -> bool:
        return (isinstance(value, (list, tuple)) and len(value) == 2
                and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                        and math.isfinite(v) for v in value) and value[0] <= value[1])

    for name in ("kp_scale", "kd_scale"):
        value = getattr(r, name)
        if not span(value) or value[0] <= 0:
            raise BrachiaError(f"{where} 'randomization.{name}': {value!r} must be "
                               "[low, high] with 0 < low <= high")
    low, high = CONTACT_SOFTNESS_RANGE
    soft = r.contact_softness
    if soft is not None and (not span(soft) or soft[0] < low or soft[1] > high):
        raise BrachiaError(f"{where} 'randomization.contact_softness': {soft!r} must be "
                           f"null (each engine's own contact) or [low, high] within "
                           f"{low:g}-{high:g}")


def load_task_config(path) -> TaskConfig:
    """A task file (``format: brachia-task``, ``version: 1``, ``task:`` a mapping of
    :class:`TaskConfig` fields, nested ``waypoints`` / ``randomization`` / ``noise``
    allowed) over the defaults: a field the file does not name keeps its default. An
    unknown field or a value of the wrong kind is a one-line error naming the file."""
    from pathlib import Path


    path = Path(path)
    data = read_yaml(path, "task config")
    if not isinstance(data, dict) or data.get("format") != "brachia-task":
        raise BrachiaError(f"{path}: not a brachia task config (expected 'format: brachia-task')")
    if data.get("version") != 1:
        raise BrachiaError(f"{path}: field 'version': {data.get('version')!r} is not "
                           "supported (supported: 1)")
    fields = data.get("task") or {}
    if not isinstance(fields, dict):
        raise BrachiaError(f"{path}: field 'task': must be a mapping of task fields")
    merged = TaskConfig().to_dict()

    def merge(into: dict, new: dict, where: str) -> None:
        for key, value in new.items():
            if key not in into:
                raise BrachiaError(f"{path}: unknown task field '{where}{key}'; choices: "
                                   f"{', '.join(sorted(into))}")
            if isinstance(into[key], dict):
                if not isinstance(value, dict):
                    raise BrachiaError(f"{path}: field '{where}{key}' must be a mapping")
                merge(into[key], value, f"{where}{key}.")
            else:
                into[key] = value

    merge(merged, fields, "")
    try:
        cfg = TaskConfig.from_dict(merged)
    except (TypeError, ValueError) as exc:
        raise BrachiaError(f"{path}: {exc}") from exc
    for name in ("episode_s", "phase_timeout_s", "overspeed_ratio", "tilt_limit_deg",
                 "mid_reach_prob", "same_bar_start_prob", "target_speed_ratio"):
        value = getattr(cfg, name)
        if not isinstance(value, int | float) or isinstance(value, bool) or value < 0:
            raise BrachiaError(f"{path}: field '{name}': {value!r} must be a number >= 0")
    check_joint_speed(cfg.joint_speed, f"{path}: field 'joint_speed':")
    check_motors(cfg, f"{path}: field")
    check_course_curriculum(cfg.course_curriculum, f"{path}: field")
    known = plugins.available("terminations")
    for term in cfg.terminations:
        if term.name not in known:
            raise BrachiaError(f"{path}: field 'terminations': unknown termination term "
                               f"{term.name!r}; available: {', '.join(known)}")
    for name in ("mid_reach_prob", "same_bar_start_prob"):
        if getattr(cfg, name) > 1:
            raise BrachiaError(f"{path}: field '{name}': {getattr(cfg, name)!r} must be "
                               "at most 1")
    return cfg
