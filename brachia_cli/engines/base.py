"""The batched engine interface every physics engine adapter implements.

An engine holds ``num_envs`` independent robots, each hanging in its own world on its
own copy of a course. It knows physics and nothing about rewards, waypoints or phases.
Arrays are batched ``(num_envs, ...)``; quaternions are (w, x, y, z); vectors are in
the world frame unless a name says otherwise.

What is shared by every engine lives here, so that the engines cannot drift apart:
the PD law (``pd_torque``), how a hook counts as engaged on a bar (``_classify``), and
the stepping loop (4 x 5 ms at 200 Hz under one target).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from brachia_cli.course.model import Course
from brachia_cli.errors import BrachiaError
from brachia_cli.robot.kinematics import HangingPose, link_frames, solve_hanging
from brachia_cli.robot.model import RobotModel
from brachia_cli.robot.rotations import quat_from_rot_batch
from brachia_cli.timing import OFF


@dataclass(frozen=True)
class ContactConfig:
    """Hook-on-bar contact. Tuned so that both engines agree (docs/physics.md)."""

    friction: float = 0.8  # Coulomb coefficient hook-bar (randomised in training)
    mujoco_solref: tuple[float, float] = (0.01, 1.0)  # stiffer than default: ~0.5 mm sink
    mujoco_solimp: tuple[float, ...] = (0.95, 0.99, 0.001, 0.5, 2.0)
    pybullet_erp: float = 0.2
    pybullet_solver_iterations: int = 50
    #: N/m: PyBullet's hook contact stiffness at softness 1 (``set_contact_softness``),
    #: measured so that the static two-hook hang sinks as deep as with MuJoCo's nominal
    #: contact above (0.18 mm; docs/physics.md). Without a softness PyBullet's contact is
    #: its ERP-only one, about 13 times stiffer.
    pybullet_stiffness: float = 5.4e5


#: the contact softness scales an engine accepts (``Engine.set_contact_softness``): where
#: the engines' static sinks agree within 16 % (docs/physics.md, "Contact softness")
CONTACT_SOFTNESS_RANGE = (0.25, 4.0)


@dataclass(frozen=True)
class EngineConfig:
    sim_dt: float = 0.005  # s, physics and PD rate (200 Hz)
    decimation: int = 4  # physics steps per policy step (50 Hz policy)
    contact: ContactConfig = field(default_factory=ContactConfig)
    #: normal force (N) from a bar on a hook above which the hook may count as engaged
    engaged_force: float = 1.0
    #: slack (m) beyond the exact seat when testing that the bar sits inside the arc
    engaged_slack: float = 0.008
    floor: bool = True
    #: where the 200 Hz PD runs: "engine" (inside the physics engine where the adapter
    #: supports it: MuJoCo actuators, one batched call per policy step) or "python" (the
    #: shared :func:`pd_torque` applied as torques each physics step; the HIL, which runs
    #: motor-side PD from CAN commands, and the reference the engine path is tested on)
    pd: str = "engine"
    #: physics threads (MuJoCo's rollout pool); 0 = chosen from the free cores
    threads: int = 0
    #: worker processes, each stepping a slice of the envs in its own engine (PyBullet
    #: has no threads of its own); 1 = in this process
    workers: int = 1
    #: PyBullet: envs sharing one physics client (each in its own far-apart patch of the
    #: world). A client costs ~28 MiB before anything is loaded into it.
    pybullet_envs_per_client: int = 1
    #: where an engine that can run on an accelerator keeps its worlds ("cpu" or "cuda";
    #: "cuda:K" for one GPU of several). The CPU engines (mujoco, pybullet) ignore it;
    #: train and bench give them "cpu".
    device: str = "cpu"
    #: MJX's broadphase (engine mjx): per pair type, only this many geom pairs whose
    #: bounding spheres are nearest are tested, and only this many deepest contacts go to
    #: the solver (MuJoCo's C engine finds every contact; the agreement tests compare)
    mjx_max_geom_pairs: int = 48
    mjx_max_contact_points: int = 64
    #: the motors' torque-speed line (:mod:`brachia_cli.robot.motor`, the robot file's
    #: motor constants): the PD torque is clipped each physics step to what the motor can
    #: give at that joint speed and supply voltage. False: a constant peak-torque clip.
    motor_model: bool = False
    #: the most command delay (physics steps) an env may be given (``set_command_delay``)
    max_command_delay: int = 8

    @property
    def policy_dt(self) -> float:
        return self.sim_dt * self.decimation


@dataclass
class EngineState:
    """A snapshot of all envs after the last step. Shapes in comments; N = num_envs."""

    time: np.ndarray  # (N,) s since reset
    base_pos: np.ndarray  # (N, 3) torso link origin
    base_quat: np.ndarray  # (N, 4) w x y z
    base_lin_vel: np.ndarray  # (N, 3) world
    base_ang_vel: np.ndarray  # (N, 3) world
    q: np.ndarray  # (N, 10) SPEC joint order
    qd: np.ndarray  # (N, 10)
    tau: np.ndarray  # (N, 10) torque applied in the last physics step (after clipping)
    #: (N, 10) the largest |q-dot| of each joint at the physics steps of the last policy
    #: period, its start and end included; after a reset, |q-dot| of the reset state.
    #: ``qd`` is one instant a period (50 Hz); deploy's velocity rule reads every motor
    #: reply (200 Hz), and a kick between two policy steps shows only here.
    qd_peak: np.ndarray
    hook_pos: np.ndarray  # (N, 2, 3) arc centres, left then right
    hook_quat: np.ndarray  # (N, 2, 4) hand link orientation
    hook_vel: np.ndarray  # (N, 2, 3) linear velocity of the arc centres
    hook_touch: np.ndarray  # (N, 2) bool: the hand touches any bar
    hook_engaged: np.ndarray  # (N, 2) bool: the hook holds a bar inside its arc
    hook_bar: np.ndarray  # (N, 2) int: bar the hook holds (or touches), -1 if none
    hook_force: np.ndarray  # (N, 2, 3) total contact force of the bars on each hand
    forearm_touch: np.ndarray  # (N, 2) bool: a forearm touches a bar


@dataclass
class Contact:
    """One robot-bar contact reported by an adapter (already in world frame)."""

    env: int
    link: str  # robot link name
    geom: str  # robot collision name
    bar: int  # bar index in that env's course
    force: np.ndarray  # (3,) force of the bar on the robot
    normal_force: float


def pd_torque(robot: RobotModel, q_target, q, qd, kp=None, kd=None,
              supply_scale=None) -> np.ndarray:
    """The PD law both engines run at 200 Hz, clipped to what the motors can give: with
    ``supply_scale`` (the supply voltage over nominal, scalar or (N,)) the torque-speed
    line at ``qd`` (the motor model), without it the constant torque limits."""
    kp = robot.kp if kp is None else kp
    kd = robot.kd if kd is None else kd
    tau = kp * (q_target - q) - kd * qd
    if supply_scale is None:
        return np.clip(tau, -robot.torque_limit, robot.torque_limit)
    low, high = robot.torque_bounds(qd, supply_scale)
    return np.clip(tau, low, high)


class Engine(ABC):
    """Base of the engine adapters. Subclasses implement the ``_``-prefixed hooks."""

    name: str = "abstract"
    #: the motor model's line slope is integrated implicitly (:meth:`_write_motor`)
    implicit_motor_slope: bool = False
    #: the motor model's line is capped at the no-load speed instead (PyBullet)
    caps_at_no_load_speed: bool = False

    def __init__(
        self,
        robot: RobotModel,
        courses: Course | list[Course],
        num_envs: int = 1,
        config: EngineConfig | None = None,
    ):
        if isinstance(courses, Course):
            courses = [courses] * num_envs
        if len(courses) != num_envs:
            raise BrachiaError(f"{len(courses)} courses given for {num_envs} environments")
        self.robot = robot
        self.courses = list(courses)
        self.num_envs = num_envs
        self.config = config or EngineConfig()
        n = num_envs
        self.q_target = np.tile(robot.default_pose, (n, 1))
        self.kp = np.tile(robot.kp, (n, 1))
        self.kd = np.tile(robot.kd, (n, 1))
        #: (N,) the motors' supply voltage over nominal (the motor model reads it)
        self.supply_scale = np.ones(n)
        #: (N,) physics steps between a target's issue and its reaching the motors
        self.command_delay = np.zeros(n)
        #: (N,) the hook-bar contact's softness (``set_contact_softness``); NaN: the
        #: engine's own contact, never set
        self.contact_softness = np.full(n, np.nan)
        if self.config.motor_model:
            robot.check_motor_model()
        # targets of the last periods, newest first: a delayed command reads an older one
        periods = -(-int(self.config.max_command_delay) // int(self.config.decimation)) + 1
        self._target_history = np.tile(self.q_target, (max(1, periods), 1, 1))  # (H, N, 10)
        self._tau = np.zeros((n, 10))
        self._qd_peak = np.zeros((n, 10))
        self._time = np.zeros(n)

        zero = link_frames(robot, np.zeros(len(robot.joints)))
        self._hook_lateral = {h.side: float(zero[h.link][1, 3]) for h in robot.hooks}
        self.timer = OFF  # brachia bench swaps in a Stopwatch
        self._bar_tables()
        self._build()
        self._state: EngineState | None = None

    # ---------------------------------------------------------------- adapter hooks
    @abstractmethod
    def _build(self) -> None: ...

    @abstractmethod
    def _read_joints(self) -> tuple[np.ndarray, np.ndarray]:
        """q, qd as (N, 10) each."""

    @abstractmethod
    def _write_torques(self, tau: np.ndarray) -> None: ...

    def _write_motor(self, torque: np.ndarray, damping: np.ndarray,
                     qd: np.ndarray) -> np.ndarray:
        """The motor model's command (:meth:`RobotModel.motor_command`): here the line's
        slope is applied explicitly, ``torque - damping * qd`` at the step's start; an
        adapter that can integrate a joint damping implicitly overrides this. Returns the
        torque reported for the step."""
        tau = torque - damping * qd
        self._write_torques(tau)
        return tau

    @abstractmethod
    def _step_physics(self) -> None:
        """Advance every env by one ``sim_dt``."""

    @abstractmethod
    def _read_bodies(self) -> dict[str, np.ndarray]:
        """base_pos, base_quat, base_lin_vel, base_ang_vel (N, ...), and
        hand_pos (N, 2, 3) hand link origins, hand_rot (N, 2, 3, 3),
        hand_lin_vel (N, 2, 3) at the hand origin, hand_ang_vel (N, 2, 3)."""

    @abstractmethod
    def _read_contacts(self) -> list[Contact]: ...

    @abstractmethod
    def _write_state(self, env_ids, base_pos, base_quat, base_lin_vel, base_ang_vel, q, qd):
        ...

    @abstractmethod
    def set_friction(self, env_ids, friction) -> None:
        """Hook-bar friction coefficient per env: ``friction`` (len(env_ids),)."""

    @abstractmethod
    def set_link_masses(self, env_ids, masses) -> None:
        """``masses`` (len(env_ids), num_links) kg, links in ``robot.links`` order."""

    @abstractmethod
    def set_link_coms(self, env_ids, coms) -> None:
        """``coms`` (len(env_ids), num_links, 3) m, centre of mass in each link frame."""

    @abstractmethod
    def set_fixture(self, env_ids, enabled: bool) -> None:
        """Hold (or let go of) the torso where it is now, like a test-bench stand.

        For bench checks and for the robot's pre-flight on a stand; training never
        uses it.
        """

    def _write_courses(self, env_ids: np.ndarray, courses: list[Course]) -> None:
        """Put the bars of ``courses`` (already checked by :meth:`set_courses`) into the
        physics of ``env_ids``, one course per env; the base class updates its tables
        afterwards. An adapter that cannot move bars after its build leaves this."""
        raise BrachiaError(f"engine {self.name!r} cannot change an env's course after it is "
                           "built (set_courses)")

    def _write_contact_softness(self, env_ids: np.ndarray, scale: np.ndarray) -> None:
        """Make the hook-bar contact of ``env_ids`` ``scale`` (k,) times as compliant as
        the nominal one (already checked by :meth:`set_contact_softness`). An adapter
        that cannot leaves this."""
        raise BrachiaError(f"engine {self.name!r} cannot change the contact softness "
                           "(set_contact_softness)")

    def set_link_inertials(self, env_ids, masses=None, coms=None) -> None:
        """Masses and centres of mass together (one rebuild where an engine needs one)."""
        if masses is not None:
            self.set_link_masses(env_ids, masses)
        if coms is not None:
            self.set_link_coms(env_ids, coms)

    def close(self) -> None:  # noqa: B027 - optional hook, most adapters need nothing
        """Release engine resources."""

    # ------------------------------------------------------------------ interface
    def reset(self, env_ids, base_pos, base_quat, q, qd=None, base_lin_vel=None,
              base_ang_vel=None) -> None:
        """Put the given envs in the given state; targets default to ``q``."""
        env_ids = np.asarray(env_ids, dtype=int)
        k = len(env_ids)
        zeros3 = np.zeros((k, 3))
        q = np.asarray(q, dtype=np.float64).reshape(k, 10)
        qd = np.zeros((k, 10)) if qd is None else np.asarray(qd).reshape(k, 10)
        self._write_state(
            env_ids,
            np.asarray(base_pos, dtype=np.float64).reshape(k, 3),
            np.asarray(base_quat, dtype=np.float64).reshape(k, 4),
            zeros3 if base_lin_vel is None else np.asarray(base_lin_vel).reshape(k, 3),
            zeros3 if base_ang_vel is None else np.asarray(base_ang_vel).reshape(k, 3),
            q,
            qd,
        )
        self.q_target[env_ids] = q
        self._target_history[:, env_ids] = q
        self._tau[env_ids] = 0.0
        self._qd_peak[env_ids] = np.abs(qd)
        self._time[env_ids] = 0.0
        self._state = None

    def hanging_pose(self, env: int, left_bar: int, right_bar: int) -> HangingPose:
        """The solved pose with the left/right hooks seated on the given bars of ``env``."""
        course = self.courses[env]
        for bar in (left_bar, right_bar):
            if not 0 <= bar < len(course.bars):
                raise BrachiaError(
                    f"course {course.name!r} has {len(course.bars)} bars; no bar {bar}"
                )
        lb, rb = course.bars[left_bar], course.bars[right_bar]
        # Heading between the two bars' normals; each hook sits where its bar crosses
        # that hand's line (the hands are +-y_hook beside the robot's centre line).
        heading = 0.5 * (lb.yaw + rb.yaw)
        centre = 0.5 * (_bar_point(lb) + _bar_point(rb))
        left_dir = np.array([-np.sin(heading), np.cos(heading), 0.0])
        points = []
        for bar, hook in zip((lb, rb), self.robot.hooks, strict=True):
            offset = self._hook_lateral[hook.side]
            c, a = _bar_point(bar), np.asarray(bar.axis)
            t = (offset - np.dot(c - centre, left_dir)) / np.dot(a, left_dir)
            points.append(c + t * a)
        return solve_hanging(self.robot, points[0], points[1], bar_radius=lb.radius,
                             heading=heading)

    def reset_hanging(self, env_ids, left_bars, right_bars) -> None:
        """Reset envs to the solved hanging pose on the given bars (ints or arrays)."""
        env_ids = np.atleast_1d(np.asarray(env_ids, dtype=int))
        lb = np.broadcast_to(left_bars, env_ids.shape)
        rb = np.broadcast_to(right_bars, env_ids.shape)
        poses = [self.hanging_pose(int(e), int(a), int(b))
                 for e, a, b in zip(env_ids, lb, rb, strict=True)]
        self.reset(
            env_ids,
            np.stack([p.base_pos for p in poses]),
            np.stack([p.base_quat for p in poses]),
            np.stack([p.q for p in poses]),
        )

    def step(self, q_target: np.ndarray | None = None) -> EngineState:
        """One policy period: ``decimation`` physics steps of PD toward ``q_target``."""
        if q_target is not None:
            self.q_target[:] = q_target
        targets = self._period_targets()
        peak = None
        for k in range(self.config.decimation):
            with self.timer.section("pd"):
                q, qd = self._read_joints()
                peak = np.abs(qd) if peak is None else np.maximum(peak, np.abs(qd))
                if self.config.motor_model:
                    demand = self.kp * (targets[k] - q) - self.kd * qd
                    torque, damping = self.robot.motor_command(demand, qd, self.supply_scale)
                    tau = self._write_motor(torque, damping, qd)
                else:
                    tau = pd_torque(self.robot, targets[k], q, qd, self.kp, self.kd)
                    self._write_torques(tau)
            with self.timer.section("physics"):
                self._step_physics()
            self._tau = tau
        self._qd_peak = np.maximum(peak, np.abs(self._read_joints()[1]))
        self._time += self.config.policy_dt
        self._state = None
        return self.state

    def _period_targets(self) -> np.ndarray:
        """(decimation, N, 10): the target each env's motors hold at each physics step of
        the coming period. A command delayed by d steps reaches the motors d steps after
        the policy issued it; until then they hold the one before."""
        history = self._target_history
        history[1:] = history[:-1].copy()
        history[0] = self.q_target
        steps = np.arange(self.config.decimation)
        if not self.command_delay.any():
            return np.broadcast_to(self.q_target, (len(steps), *self.q_target.shape))
        delay = np.rint(self.command_delay).astype(int)[None, :]  # (1, N)
        # periods back to the newest target that has arrived by step k
        lag = np.clip(-((steps[:, None] - delay) // self.config.decimation), 0,
                      len(history) - 1)  # (D, N)
        return history[lag, np.arange(self.num_envs)[None, :]]

    def set_supply_voltage(self, env_ids, scale) -> None:
        """Per-env supply voltage over nominal (the motor model's no-load speed and
        stall torque scale with it; without the motor model it changes nothing)."""
        scale = np.asarray(scale, dtype=np.float64)
        if not np.all(np.isfinite(scale)) or np.any(scale <= 0):
            raise BrachiaError(f"supply voltage scale must be positive, got {scale}")
        self.supply_scale[env_ids] = scale

    def set_command_delay(self, env_ids, steps) -> None:
        """Per-env command delay in whole physics steps (0 .. ``max_command_delay``)."""
        steps = np.asarray(steps)
        limit = int(self.config.max_command_delay)
        if np.any(steps < 0) or np.any(steps > limit) or np.any(steps != np.rint(steps)):
            raise BrachiaError(f"command delay must be whole physics steps in 0..{limit} "
                               f"(EngineConfig.max_command_delay), got {steps}")
        self.command_delay[env_ids] = steps

    def set_gains(self, env_ids, kp, kd) -> None:
        """Per-env PD gains (e.g. deploy's soft start, or randomisation)."""
        self.kp[env_ids] = kp
        self.kd[env_ids] = kd

    def set_contact_softness(self, env_ids, scale) -> None:
        """Per-env softness of the hook-bar contact: the static sink of a hook under load
        is about ``scale`` times that of MuJoCo's nominal contact (ContactConfig), in
        every engine (measured: docs/physics.md, "Contact softness"). 1 is MuJoCo's own
        contact; PyBullet's own, never set, sinks about 13 times less. ``scale`` is one
        number for all ``env_ids`` or one each, within :data:`CONTACT_SOFTNESS_RANGE`."""
        env_ids = np.atleast_1d(np.asarray(env_ids, dtype=int))
        scale = np.broadcast_to(np.asarray(scale, dtype=np.float64), env_ids.shape).copy()
        low, high = CONTACT_SOFTNESS_RANGE
        if not np.all(np.isfinite(scale)) or np.any((scale < low) | (scale > high)):
            raise BrachiaError(f"contact softness must be within {low:g}-{high:g}, got "
                               f"{scale.tolist()}")
        if np.any((env_ids < 0) | (env_ids >= self.num_envs)):
            raise BrachiaError(f"set_contact_softness: env ids {env_ids.tolist()} outside "
                               f"0-{self.num_envs - 1}")
        self._write_contact_softness(env_ids, scale)
        self.contact_softness[env_ids] = scale
        self._state = None

    def set_courses(self, env_ids, courses) -> None:
        """Give the envs ``env_ids`` new courses (one :class:`Course` for all of them, or
        one per env), between episodes: the engine moves (and where it can, resizes) each
        env's bars and end caps, and the bar tables that classify contacts follow.

        A course may have at most as many bars as the engine was built for (its longest
        course at build); the bars it leaves over stay inert padding, as at build. Reset
        these envs (``reset`` or ``reset_hanging``) before stepping them: their robots are
        still where the old course held them.
        """
        env_ids = np.atleast_1d(np.asarray(env_ids, dtype=int))
        if isinstance(courses, Course):
            courses = [courses] * len(env_ids)
        courses = list(courses)
        if len(courses) != len(env_ids):
            raise BrachiaError(f"set_courses: {len(courses)} courses given for "
                               f"{len(env_ids)} environments")
        if np.any((env_ids < 0) | (env_ids >= self.num_envs)):
            raise BrachiaError(f"set_courses: env ids {env_ids.tolist()} outside "
                               f"0-{self.num_envs - 1}")
        most = self.bar_centre.shape[1]
        for e, course in zip(env_ids, courses, strict=True):
            if not isinstance(course, Course):
                raise BrachiaError(f"set_courses: env {e}: {type(course).__name__} is not "
                                   "a Course")
            if not 1 <= len(course.bars) <= most:
                raise BrachiaError(f"set_courses: env {e}: course {course.name!r} has "
                                   f"{len(course.bars)} bars; this engine was built for "
                                   f"1 to {most}")
        self._write_courses(env_ids, courses)
        for e, course in zip(env_ids, courses, strict=True):
            self.courses[e] = course
        self._fill_bar_rows(env_ids)
        self._state = None

    @property
    def state(self) -> EngineState:
        if self._state is None:
            with self.timer.section("read_back"):
                self._state = self._compute_state()
        return self._state

    # ------------------------------------------------------------------ shared logic
    def _bar_tables(self) -> None:
        """Padded per-env bar arrays used by the engagement test."""
        nb = max(len(c.bars) for c in self.courses)
        self.bar_centre = np.zeros((self.num_envs, nb, 3))
        self.bar_axis = np.zeros((self.num_envs, nb, 3))
        self.bar_radius = np.zeros((self.num_envs, nb))
        self.bar_half_length = np.zeros((self.num_envs, nb))
        self._fill_bar_rows(range(self.num_envs))

    def _fill_bar_rows(self, env_ids) -> None:
        """The bar tables' rows of ``env_ids`` from ``self.courses``; padding rows zero."""
        for e in env_ids:
            bars = self.courses[e].bars
            rows = np.array([(*bar.center, *bar.axis, bar.radius, 0.5 * bar.length)
                             for bar in bars], dtype=np.float64)  # (bars, 8)
            for table in (self.bar_centre, self.bar_axis, self.bar_radius,
                          self.bar_half_length):
                table[e] = 0.0
            self.bar_centre[e, :len(bars)] = rows[:, 0:3]
            self.bar_axis[e, :len(bars)] = rows[:, 3:6]
            self.bar_radius[e, :len(bars)] = rows[:, 6]
            self.bar_half_length[e, :len(bars)] = rows[:, 7]

    def _compute_state(self) -> EngineState:
        n = self.num_envs
        q, qd = self._read_joints()
        bodies = self._read_bodies()
        hand_rot = bodies["hand_rot"]  # (N, 2, 3, 3)
        arc = np.stack([h.arc_centre for h in self.robot.hooks])  # (2, 3)
        offset = np.einsum("nkij,kj->nki", hand_rot, arc)
        hook_pos = bodies["hand_pos"] + offset
        hook_vel = bodies["hand_lin_vel"] + np.cross(bodies["hand_ang_vel"], offset)
        hook_quat = quat_from_rot_batch(hand_rot.reshape(-1, 3, 3)).reshape(n, 2, 4)

        touch, force, normal, forearm = self._contact_tables()
        engaged, bar = self._classify(hook_pos, hand_rot, normal)
        return EngineState(
            time=self._time.copy(),
            base_pos=bodies["base_pos"],
            base_quat=bodies["base_quat"],
            base_lin_vel=bodies["base_lin_vel"],
            base_ang_vel=bodies["base_ang_vel"],
            q=q,
            qd=qd,
            tau=self._tau.copy(),
            qd_peak=self._qd_peak.copy(),
            hook_pos=hook_pos,
            hook_quat=hook_quat,
            hook_vel=hook_vel,
            hook_touch=touch,
            hook_engaged=engaged,
            hook_bar=bar,
            hook_force=force,
            forearm_touch=forearm,
        )

    def _contact_tables(self):
        """From the adapter's contact list: hand touches (N, 2), total bar force on each
        hand (N, 2, 3), normal force per (hand, bar) (N, 2, B), forearm touches (N, 2).
        Adapters that read contacts as arrays override this."""
        n = self.num_envs
        touch = np.zeros((n, 2), dtype=bool)
        force = np.zeros((n, 2, 3))
        normal = np.zeros((n, 2, self.bar_centre.shape[1]))
        forearm = np.zeros((n, 2), dtype=bool)
        hand_of = {h.link: k for k, h in enumerate(self.robot.hooks)}
        forearm_of = {name: k for k, name in enumerate(self.robot.forearm_links)}
        for c in self._read_contacts():
            if c.link in hand_of:
                k = hand_of[c.link]
                touch[c.env, k] = True
                force[c.env, k] += c.force
                normal[c.env, k, c.bar] += c.normal_force
            elif c.link in forearm_of:
                forearm[c.env, forearm_of[c.link]] = True
        return touch, force, normal, forearm

    def _classify(self, hook_pos, hand_rot, normal):
        """Engaged = a bar pushes on the hand *and* its axis lies inside the arc.

        In the hook's plane (the hand's xz plane) the bar axis must be within the seat
        distance (inner radius - bar radius, plus slack) of the arc centre, and not below
        the arc's open lower half. Contact alone is not engagement: the back of a hook
        resting on a bar touches it without holding it. Only (hand, bar) pairs in contact
        are looked at.
        """
        env, hand, bar = np.nonzero(normal > 0)  # (M,) each: the pairs in contact
        held = np.zeros(normal.shape, dtype=bool)
        if len(env):
            axis, centre = self.bar_axis[env, bar], self.bar_centre[env, bar]  # (M, 3)
            half = self.bar_half_length[env, bar]
            point = hook_pos[env, hand]  # (M, 3) arc centres
            along = np.clip(np.einsum("mi,mi->m", point - centre, axis), -half, half)
            d_world = centre + along[:, None] * axis - point  # arc centre -> bar axis
            d_hand = np.einsum("mji,mj->mi", hand_rot[env, hand], d_world)  # R^T d
            radius = self.bar_radius[env, bar]
            seat = self.robot.hooks[0].inner_radius - radius
            inside = (np.hypot(d_hand[:, 0], d_hand[:, 2]) <= seat + self.config.engaged_slack) \
                & (d_hand[:, 2] >= -radius)
            held[env, hand, bar] = inside & (normal[env, hand, bar] >= self.config.engaged_force)
        engaged = held.any(axis=2)
        score = np.where(held, normal, np.where(normal > 0, normal * 1e-6, -1.0))
        best = score.argmax(axis=2)
        bar_held = np.where(np.take_along_axis(score, best[..., None], 2)[..., 0] >= 0, best, -1)
        return engaged, bar_held


def _bar_point(bar) -> np.ndarray:
    return np.asarray(bar.center, dtype=np.float64)


def torso_energy(robot: RobotModel, state: EngineState, bar_height) -> np.ndarray:
    """(N,) torso mechanical energy: kinetic (linear) plus potential relative to the bar.

    The paper's definition (Sec. III-D): the base link's kinetic energy from its linear
    velocity and its potential energy from its height relative to the bar.
    """
    m = robot.torso_mass
    ke = 0.5 * m * np.sum(state.base_lin_vel**2, axis=1)
    pe = m * 9.81 * (state.base_pos[:, 2] - np.asarray(bar_height))
    return ke + pe


__all__ = ["CONTACT_SOFTNESS_RANGE", "Engine", "EngineConfig", "EngineState", "ContactConfig",
           "Contact", "pd_torque", "torso_energy"]
