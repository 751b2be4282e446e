"""The brachiation task as an rsl-rl ``VecEnv`` over any batched engine.

One step = one policy period (50 Hz): targets = default pose + scale * action, PD at
200 Hz in the engine. The task owns phases (which hand reaches), waypoints, rewards,
terminations and resets; the engine owns physics. Everything on the step path is
batched torch over envs; only resets touch envs one by one (through the engine).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import torch
from tensordict import TensorDict

from brachia_cli import plugins
from brachia_cli.course.model import Course
from brachia_cli.engines.base import EngineConfig, torso_energy
from brachia_cli.engines.registry import make_engine
from brachia_cli.robot.kinematics import arm_ik, hook_points
from brachia_cli.robot.model import RobotModel
from brachia_cli.robot.rotations import quat_to_rot as np_quat_to_rot
from brachia_cli.task.config import TaskConfig, check_joint_speed, check_motors
from brachia_cli.task.course_curriculum import CourseCurriculum, check_course_curriculum
from brachia_cli.task.observations import (
    IMU_HISTORY,
    NEAREST_BARS,
    Q_HISTORY,
    actor_observation,
    imu_signals,
    quat_to_rot,
)
from brachia_cli.task.rewards import RewardConfig, RewardManager
from brachia_cli.task.targets import bound_target_step, max_target_step
from brachia_cli.task.terminations import (
    RULE_SETTLE_S,
    TerminationManager,
    termination_terms,
)
from brachia_cli.task.waypoints import (
    NUM_WAYPOINTS,
    WaypointTracker,
    phase_waypoints,
    reference_point,
)
from brachia_cli.timing import OFF

try:  # rsl-rl's abstract base; the task works without it for evaluation
    from rsl_rl.env import VecEnv
except ImportError:  # pragma: no cover
    VecEnv = object  # type: ignore[misc,assignment]

LEFT, RIGHT = 0, 1

#: what a reach's snapshot keeps (TaskConfig.restart_prob): the physical state the
#: engine resets to, and the phase that the reach began
SNAPSHOT_STATE = ("base_pos", "base_quat", "base_lin_vel", "base_ang_vel", "q", "qd")
SNAPSHOT_PHASE = ("phase", "support_bar", "target_bar", "reach_bar")


def training_courses(cfg: TaskConfig, num_envs: int) -> list[Course]:
    """One randomised course per env (SPEC: interval, height and yaw perturbations)."""
    perturbed = plugins.load("courses", "perturbed")
    r = cfg.randomization
    return [
        perturbed(num_bars=cfg.num_bars, spacing=cfg.bar_spacing, seed=cfg.seed * 100003 + e,
                  interval_noise=r.course_interval, height_noise=r.course_height,
                  yaw_noise=r.course_yaw, name=f"train{e}")
        for e in range(num_envs)
    ]


class BrachiationEnv(VecEnv):
    """WGRL brachiation (paper Sec. III) for ``num_envs`` robots in one engine."""

    def __init__(
        self,
        robot: RobotModel,
        rewards: RewardConfig,
        cfg: TaskConfig | None = None,
        num_envs: int = 64,
        engine: str = "pybullet",
        courses: list[Course] | Course | None = None,
        engine_config: EngineConfig | None = None,
        device: str = "cpu",
    ):
        self.task_cfg = cfg = cfg or TaskConfig()
        check_joint_speed(cfg.joint_speed, "task config: joint_speed")
        self.robot = robot
        self.num_envs = num_envs
        self.num_actions = len(robot.joints)
        self.device = device
        self.training = True
        self.auto_reset = True  # evaluation turns it off to read finished episodes
        self.rng = np.random.default_rng(cfg.seed)
        #: training courses redrawn at every hanging reset, at each env's level (only for
        #: the env's own training courses: courses passed in are kept)
        self.course_curriculum: CourseCurriculum | None = None
        if courses is None and cfg.course_curriculum.levels > 0:
            check_course_curriculum(cfg.course_curriculum, "task config: field")
            self.course_curriculum = CourseCurriculum(
                cfg.course_curriculum, num_envs, cfg.num_bars, cfg.bar_spacing, cfg.seed)
            courses = self.course_curriculum.draw(range(num_envs))
        #: envs whose course was drawn and not yet trained on: their first reset keeps it
        self._course_unused = np.full(num_envs, self.course_curriculum is not None)
        if courses is None:
            courses = training_courses(cfg, num_envs)
        elif isinstance(courses, Course):
            courses = [courses] * num_envs
        check_motors(cfg)
        engine_config = replace(engine_config or EngineConfig(),
                                motor_model=cfg.motors.torque_speed)
        self.engine = make_engine(engine, robot, courses, num_envs, engine_config)
        self.timer = OFF  # brachia bench swaps in a Stopwatch (and the engine's)
        self.dt = self.engine.config.policy_dt
        self.max_episode_length = int(round(cfg.episode_s / self.dt))
        self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long)
        self.cfg = {"task": cfg.to_dict(), "rewards": rewards.to_dict(), "engine": engine}
        self.energy_reference = robot.energy_reference
        self.reward_manager = RewardManager(rewards, self.dt, num_envs, device)
        # RULE_SETTLE_S read here, so a probe may set this module's to 0 (no grace)
        self.termination_manager = TerminationManager(
            termination_terms(cfg, settle_s=RULE_SETTLE_S), num_envs, device)
        self.waypoints = WaypointTracker(num_envs, cfg.waypoints, device)

        f32 = torch.float32
        t = lambda a: torch.as_tensor(np.asarray(a), dtype=f32)  # noqa: E731
        self.default_pose = t(robot.default_pose)
        # (2, 3) hand frame: the waypoint reference point of each hand from its arc
        # centre (the tip, the hand origin, or the arc centre itself)
        self.reference_offset = t(np.stack([reference_point(h, cfg.waypoints.reference)
                                            - h.arc_centre for h in robot.hooks]))
        self.q_lower, self.q_upper = t(robot.lower), t(robot.upper)
        self.qd_limit, self.tau_limit = t(robot.velocity_limit), t(robot.torque_limit)
        step = max_target_step(cfg.target_speed_ratio, robot.velocity_limit, self.dt)
        self.max_target_step = None if step is None else t(step)  # (J,) rad, or off
        self._course_tables()

        n = num_envs
        self.actions = torch.zeros(n, 10)
        self.last_actions = torch.zeros(n, 10)
        self.q_target = self.default_pose.repeat(n, 1)
        self.phase = torch.zeros(n, dtype=torch.long)
        self.start_bar = torch.zeros(n, dtype=torch.long)  # the support bar at the reset
        self.support_bar = torch.zeros(n, dtype=torch.long)
        self.target_bar = torch.ones(n, dtype=torch.long)
        self.reach_bar = torch.zeros(n, dtype=torch.long)
        self.hold_steps = torch.zeros(n, dtype=torch.long)
        self.no_contact_steps = torch.zeros(n, dtype=torch.long)
        self.support_off_steps = torch.zeros(n, dtype=torch.long)  # the support hook off
        self.phase_steps = torch.zeros(n, dtype=torch.long)  # steps since the phase began
        self.bars_reached = torch.zeros(n)
        self.terminated = torch.zeros(n, dtype=torch.bool)
        self.time_out = torch.zeros(n, dtype=torch.bool)
        self.friction = torch.full((n,), self.engine.config.contact.friction)
        #: the episode's contact softness (NaN: the engine's own contact) and scales of
        #: the PD gains kp, kd (N, 2), as drawn under ``randomization``
        self.contact_softness = torch.full((n,), math.nan)
        self.gain_scale = torch.ones(n, 2)
        self.q_history = torch.zeros(n, Q_HISTORY, 10)
        self.qd_history = torch.zeros(n, Q_HISTORY, 10)
        self.err_history = torch.zeros(n, Q_HISTORY, 10)
        self.imu_history = torch.zeros(n, IMU_HISTORY, 6)
        self.last_qd = torch.zeros(n, 10)
        self.qdd = torch.zeros(n, 10)
        self.common_step_counter = 0
        self.reached = torch.zeros(n, dtype=torch.bool)
        # restarts from reaches (TaskConfig.restart_prob): each env's last reach, and
        # whether its episode began from one
        self.restarted = torch.zeros(n, dtype=torch.bool)
        self.snapshot_valid = torch.zeros(n, dtype=torch.bool)
        width = {"base_pos": 3, "base_quat": 4, "base_lin_vel": 3, "base_ang_vel": 3,
                 "q": 10, "qd": 10}
        self.snapshot = {k: torch.zeros(n, width[k]) for k in SNAPSHOT_STATE}
        self.snapshot.update({k: torch.zeros(n, dtype=torch.long) for k in SNAPSHOT_PHASE})
        if cfg.domain_randomization:
            self._randomize_bodies()
        self.reset_idx(torch.arange(n))

    # ---------------------------------------------------------------- VecEnv API
    @property
    def reaching_hand(self) -> torch.Tensor:
        return self.phase

    @property
    def support_hand(self) -> torch.Tensor:
        return 1 - self.phase

    def set_stage(self, stage: int) -> None:
        """Reward weight stage: 1 (WGRL-dominated) or 2 (success and energy)."""
        self.reward_manager.stage = stage

    def get_observations(self) -> TensorDict:
        noise = self.task_cfg.observation_noise and self.training
        nc = self.task_cfg.noise

        def jitter(x, scale):
            if not noise:
                return x
            return x + (2 * torch.rand_like(x) - 1) * scale

        policy = actor_observation(
            jitter(self.ang_vel_b, nc.ang_vel), jitter(self.gravity_b, nc.gravity),
            jitter(self.q, nc.q), jitter(self.qd, nc.qd), self.phase.float(),
        )
        return TensorDict(
            {"policy": policy, "critic": self._critic_observation()},
            batch_size=[self.num_envs],
        )

    def step(self, actions: torch.Tensor):
        cfg = self.task_cfg
        actions = actions.detach().to(torch.float32).clamp(-cfg.action_clip, cfg.action_clip)
        self.last_actions = self.actions
        self.actions = actions
        target = self.default_pose + cfg.action_scale * actions
        target = torch.max(torch.min(target, self.q_upper), self.q_lower)
        if self.max_target_step is not None:  # TaskConfig.target_speed_ratio
            target = bound_target_step(target, self.q_target, self.max_target_step)
        self.q_target = target
        state = self.engine.step(self.q_target.numpy().astype(np.float64))
        timer = self.timer
        with timer.section("observations"):
            self._ingest(state)
            self._push_histories()
        self.episode_length_buf += 1
        self.phase_steps += 1
        self.common_step_counter += 1
        with timer.section("waypoints"):
            self._update_phase()
        with timer.section("terminations"):
            self._check_termination()
        self._take_snapshots()
        with timer.section("rewards"):
            rewards = self.reward_manager.compute(self)
        dones = self.terminated | self.time_out
        extras = {"time_outs": self.time_out.clone(), "log": self._step_log()}
        done_ids = dones.nonzero(as_tuple=True)[0]
        if len(done_ids) and self.auto_reset:
            with timer.section("resets"):
                if self.course_curriculum is not None and self.training:
                    self._move_course_levels(done_ids)
                extras["log"].update(self._episode_log(done_ids))
                # a fall or time-out ends the phase with what it passed; an env that
                # reached this step already recorded that phase (and its new one is 0
                # steps old: no record)
                ended = done_ids[~self.reached[done_ids]]
                self.waypoints.end_phase(ended, torch.zeros(len(ended), dtype=torch.bool))
                self.reset_idx(done_ids)
        with timer.section("observations"):
            obs = self.get_observations()
        return obs, rewards, dones, extras

    # ------------------------------------------------------------------ courses
    def _course_tables(self) -> None:
        """The padded per-env course tables (N, B, ...) from the engine's; padded bars
        are marked invalid."""
        t = lambda a: torch.as_tensor(np.asarray(a), dtype=torch.float32)  # noqa: E731
        e = self.engine
        self.bar_centre = t(e.bar_centre)
        self.bar_axis = t(e.bar_axis)
        self.bar_forward = torch.stack([self.bar_axis[..., 1], -self.bar_axis[..., 0],
                                        torch.zeros_like(self.bar_axis[..., 0])], -1)
        self.bar_yaw = torch.atan2(self.bar_forward[..., 1], self.bar_forward[..., 0])
        self.bar_length = t(2 * e.bar_half_length)
        self.bar_diameter = t(2 * e.bar_radius)
        self.num_bars = torch.tensor([len(c.bars) for c in e.courses])
        nb = self.bar_centre.shape[1]
        self.bar_valid = torch.arange(nb)[None, :] < self.num_bars[:, None]

    def _redraw_courses(self, env_ids: torch.Tensor) -> None:
        """New courses for ``env_ids`` at their curriculum levels, in the engine and the
        task's tables; their reach snapshots were taken on the old bars and are dropped.
        An env's first reset keeps the course it was built with (drawn at its level)."""
        ids = [e for e in env_ids.tolist() if not self._course_unused[e]]
        self._course_unused[env_ids.numpy()] = False
        if not ids:  # the courses the engine was built with, not trained on yet
            return
        self.engine.set_courses(ids, self.course_curriculum.draw(ids))
        self._course_tables()
        self.snapshot_valid[env_ids] = False

    def _move_course_levels(self, done_ids: torch.Tensor) -> None:
        """The curriculum's verdict on the episodes that just ended (before their reset):
        the bars reached against the bars ahead of the start, and whether it failed."""
        ahead = self.num_bars[done_ids] - 1 - self.start_bar[done_ids]
        failed = self.terminated[done_ids] & ~self.time_out[done_ids]
        self.course_curriculum.update(done_ids.numpy(), self.bars_reached[done_ids].numpy(),
                                      ahead.numpy(), failed.numpy())

    # ------------------------------------------------------------------ resets
    def reset_idx(self, env_ids: torch.Tensor) -> None:
        """Random hanging posture (both hooks on one bar, or on adjacent bars) and a
        random phase, friction resampled; or, for ``TaskConfig.restart_prob`` of them in
        training, the state of the env's last reach (:meth:`_restart`)."""
        cfg = self.task_cfg
        env_ids = torch.as_tensor(env_ids, dtype=torch.long).reshape(-1)
        k = len(env_ids)
        if not k:
            return
        restart = torch.zeros(k, dtype=torch.bool)
        if cfg.restart_prob > 0 and self.training:
            draw = torch.as_tensor(self.rng.random(k) < cfg.restart_prob)
            restart = draw & self.snapshot_valid[env_ids]
        q = torch.zeros(k, 10)
        start_index = torch.zeros(k, dtype=torch.long)
        if self.course_curriculum is not None and self.training and (~restart).any():
            self._redraw_courses(env_ids[~restart])
        if (~restart).any():
            q[~restart], start_index[~restart] = self._reset_hanging(env_ids[~restart])
        if restart.any():
            q[restart] = self._restart(env_ids[restart])
        self.restarted[env_ids] = restart
        self.start_bar[env_ids] = self.support_bar[env_ids]
        self.episode_length_buf[env_ids] = 0
        self.bars_reached[env_ids] = 0.0
        self.hold_steps[env_ids] = 0
        self.no_contact_steps[env_ids] = 0
        self.support_off_steps[env_ids] = 0
        self.phase_steps[env_ids] = 0
        self.actions[env_ids] = 0.0
        self.last_actions[env_ids] = 0.0
        self.q_target[env_ids] = q
        self._ingest(self.engine.state)
        self.last_qd[env_ids] = self.qd[env_ids]
        self.qdd[env_ids] = 0.0
        for hist, now in ((self.q_history, self.q), (self.qd_history, self.qd),
                          (self.err_history, self.q_target - self.q),
                          (self.imu_history, torch.cat([self.ang_vel_b, self.gravity_b], -1))):
            hist[env_ids] = now[env_ids, None, :].expand(-1, hist.shape[1], -1)
        self._start_phase(env_ids, start_index if start_index.any() else None)

    def _take_snapshots(self) -> None:
        """Keep the state of each env that reached a bar this step and goes on (a target
        bar left on its course) as the env's restart (``TaskConfig.restart_prob``, in
        training)."""
        if not (self.task_cfg.restart_prob > 0 and self.training):
            return
        going_on = ~self.terminated & ~self.time_out & (self.target_bar < self.num_bars)
        ids = (self.reached & going_on).nonzero(as_tuple=True)[0]
        if not len(ids):
            return
        for name in SNAPSHOT_STATE + SNAPSHOT_PHASE:
            self.snapshot[name][ids] = getattr(self, name)[ids]
        self.snapshot_valid[ids] = True

    def _restart(self, env_ids: torch.Tensor) -> torch.Tensor:
        """Reset ``env_ids`` to their last reach's snapshot: the torso's pose and
        velocities, the joints' positions and velocities, and the phase that reach began
        (the new reaching hand, its support and target bars). Each snapshot is used once.
        The env keeps its friction and bodies. Returns the joint positions (k, 10)."""
        snap = {name: value[env_ids] for name, value in self.snapshot.items()}
        np64 = lambda x: x.double().numpy()  # noqa: E731
        self.engine.reset(env_ids.tolist(), np64(snap["base_pos"]), np64(snap["base_quat"]),
                          np64(snap["q"]), qd=np64(snap["qd"]),
                          base_lin_vel=np64(snap["base_lin_vel"]),
                          base_ang_vel=np64(snap["base_ang_vel"]))
        for name in SNAPSHOT_PHASE:
            getattr(self, name)[env_ids] = snap[name]
        self.snapshot_valid[env_ids] = False
        return snap["q"]

    def _reset_hanging(self, env_ids: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The hanging (or mid-reach) starts of :meth:`reset_idx`; returns the joint
        positions (k, 10) and each env's first waypoint (k,)."""
        cfg = self.task_cfg
        ids = env_ids.tolist()
        k = len(ids)
        max_start = np.minimum(cfg.max_start_bar, self.num_bars[ids].numpy() - 3).clip(0)
        start = np.floor(self.rng.random(k) * (max_start + 1)).astype(int)
        same = self.rng.random(k) < cfg.same_bar_start_prob
        left_rear = self.rng.random(k) < 0.5
        left_bar = np.where(same | left_rear, start, start + 1)
        right_bar = np.where(same | ~left_rear, start, start + 1)
        if cfg.fixed_start is not None:
            left_bar = np.full(k, cfg.fixed_start[0])
            right_bar = np.full(k, cfg.fixed_start[1])
            same = left_bar == right_bar
        # phase: on one bar either hand may reach; on two bars the rear one reaches
        random_phase = self.rng.random(k) < 0.5
        phase_np = np.where(same, random_phase, np.where(left_bar < right_bar, LEFT, RIGHT))
        if cfg.fixed_start is not None:
            phase_np = np.full(k, int(cfg.fixed_start[2]))
        if cfg.mid_reach_prob > 0 and cfg.fixed_start is None:
            # a mid-reach start hangs from the support bar (both hooks seated there first)
            pre = self.rng.random(k) < cfg.mid_reach_prob
            support = np.where(phase_np == LEFT, right_bar, left_bar)
            left_bar = np.where(pre, support, left_bar)
            right_bar = np.where(pre, support, right_bar)
        poses = [self.engine.hanging_pose(e, int(a), int(b))
                 for e, a, b in zip(ids, left_bar, right_bar, strict=True)]
        q = np.stack([p.q for p in poses])
        if cfg.domain_randomization:
            q = q + self.rng.uniform(-1, 1, q.shape) * cfg.randomization.joint_noise
            q = np.clip(q, self.robot.lower, self.robot.upper)
        mid = np.zeros(k, bool)
        velocity = np.zeros((k, 3))
        if cfg.mid_reach_prob > 0 and cfg.fixed_start is None and pre.any():
            mid = pre
            mid_index, q, velocity = self._mid_reach(ids, left_bar, right_bar, phase_np,
                                                     poses, q, mid)
        self.engine.reset(ids, np.stack([p.base_pos for p in poses]),
                          np.stack([p.base_quat for p in poses]), q,
                          base_lin_vel=velocity if mid.any() else None)
        if cfg.domain_randomization:
            mu = self.rng.uniform(*cfg.randomization.friction, k)
            self.engine.set_friction(ids, mu)
            self.friction[env_ids] = torch.as_tensor(mu, dtype=torch.float32)
        if cfg.domain_randomization and cfg.randomization.contact_softness is not None:
            softness = self.rng.uniform(*cfg.randomization.contact_softness, k)
            self.engine.set_contact_softness(ids, softness)
            self.contact_softness[env_ids] = torch.as_tensor(softness, dtype=torch.float32)
        self._reset_motors(ids)
        phase = torch.as_tensor(phase_np).long()
        self.phase[env_ids] = phase
        bars = torch.as_tensor(np.stack([left_bar, right_bar], 1)).long()  # (k, 2)
        rows = torch.arange(k)
        self.support_bar[env_ids] = bars[rows, 1 - phase]
        self.reach_bar[env_ids] = bars[rows, phase]
        self.target_bar[env_ids] = self.support_bar[env_ids] + 1
        start_index = torch.zeros(k, dtype=torch.long)
        if mid.any():
            start_index[torch.as_tensor(mid)] = torch.as_tensor(mid_index[mid]).long()
            # the phase came from the bar behind: the hand left it (w1 passed)
            mids = env_ids[torch.as_tensor(mid)]
            self.reach_bar[mids] = (self.support_bar[mids] - 1).clamp(min=0)
        return torch.as_tensor(q, dtype=torch.float32), start_index

    def _reset_motors(self, ids: np.ndarray) -> None:
        """The episode's supply voltage, command delay and PD gains: nominal, or drawn per
        episode under domain randomisation (``randomization.supply_voltage`` /
        ``command_delay`` / ``kp_scale`` and ``kd_scale``; the gains only where their
        range is not (1, 1), so that configs without them draw what they always drew)."""
        cfg, k = self.task_cfg, len(ids)
        scale = np.ones(k)
        delay = np.full(k, cfg.motors.command_delay)
        if cfg.domain_randomization:
            if cfg.motors.torque_speed:
                scale = self.rng.uniform(*cfg.randomization.supply_voltage, k)
            if cfg.randomization.command_delay is not None:
                low, high = cfg.randomization.command_delay
                delay = self.rng.integers(low, high + 1, k)
        if cfg.motors.torque_speed:
            self.engine.set_supply_voltage(ids, scale)
        if delay.any() or self.engine.command_delay[ids].any():
            self.engine.set_command_delay(ids, delay)
        r = cfg.randomization
        if cfg.domain_randomization and (tuple(r.kp_scale) != (1, 1)
                                         or tuple(r.kd_scale) != (1, 1)):
            gains = np.stack([self.rng.uniform(*r.kp_scale, k),
                              self.rng.uniform(*r.kd_scale, k)], 1)  # (k, 2): kp, kd
            self.engine.set_gains(ids, self.robot.kp * gains[:, :1],
                                  self.robot.kd * gains[:, 1:])
            self.gain_scale[ids] = torch.as_tensor(gains, dtype=torch.float32)

    def _mid_reach(self, ids, left_bar, right_bar, phase, poses, q, mid):
        """Mid-reach starts for a fraction of resets (``TaskConfig.mid_reach_prob``): the
        reaching arm of the envs in ``mid`` (k,) is moved by IK so its waypoint point sits
        at w2, w3 or w4 (the hand upright in the torso frame), and the torso gets a
        forward speed; returns (waypoint index (k,), q, torso linear velocities (k, 3)).
        Both hooks start on one bar (the support bar)."""
        cfg = self.task_cfg
        k = len(ids)
        index = self.rng.integers(2, 5, k)  # hand at w2..w4: the target is w3..w5
        velocity = np.zeros((k, 3))
        wp = cfg.waypoints
        offsets = np.array([wp.w1, wp.w2, wp.w3, wp.w4, wp.w5])
        for r in np.nonzero(mid)[0]:
            e, arm = ids[r], int(phase[r])
            support = int(right_bar[r] if arm == LEFT else left_bar[r])
            target = min(support + 1, int(self.num_bars[e]) - 1)
            # the bar each waypoint is relative to (w2's "reach" bar: the one behind)
            anchor = {2: max(support - 1, 0) if wp.w2_anchor == "reach" else support,
                      3: support, 4: target}[int(index[r])]
            c = self.bar_centre[e, anchor].double().numpy()
            fwd = self.bar_forward[e, support].double().numpy()
            axis = self.bar_axis[e, support].double().numpy()
            pose = poses[r]
            base = np.eye(4)
            base[:3, :3] = R = np_quat_to_rot(pose.base_quat)
            base[:3, 3] = pose.base_pos
            seat = hook_points(self.robot, pose.q, base)[arm]  # (3,) the hanging arc centre
            lateral = np.dot(seat - c, axis)
            s_off, z_off = offsets[index[r] - 1]
            point = c + lateral * axis + s_off * fwd + np.array([0.0, 0.0, z_off])
            arc = point - R @ self.reference_offset[arm].double().numpy()
            sol = arm_ik(self.robot, arm, pose.base_pos, pose.base_quat, arc, clamp=True)
            q[r, 5 * arm:5 * arm + 5] = sol[5 * arm:5 * arm + 5]
            velocity[r] = fwd * self.rng.uniform(*cfg.mid_reach_speed)
        return index, q, velocity

    # ------------------------------------------------------------- state intake
    def _ingest(self, s) -> None:
        f = lambda a: torch.as_tensor(a, dtype=torch.float32)  # noqa: E731
        self.base_pos, self.base_quat = f(s.base_pos), f(s.base_quat)
        self.base_lin_vel, self.base_ang_vel = f(s.base_lin_vel), f(s.base_ang_vel)
        self.q, self.qd, self.tau = f(s.q), f(s.qd), f(s.tau)
        self.qd_peak = f(s.qd_peak)
        self.hook_pos, self.hook_vel = f(s.hook_pos), f(s.hook_vel)
        self.hook_quat, self.hook_force = f(s.hook_quat), f(s.hook_force)
        self.hook_touch = torch.as_tensor(s.hook_touch)
        self.hook_engaged = torch.as_tensor(s.hook_engaged)
        self.hook_bar = torch.as_tensor(s.hook_bar).long()
        self.forearm_touch = torch.as_tensor(s.forearm_touch)
        # rotations once per step; observations, waypoints and rewards read them
        self.base_rot = quat_to_rot(self.base_quat)  # (N, 3, 3)
        self.hook_rot = quat_to_rot(self.hook_quat)  # (N, 2, 3, 3) hand orientations
        self.ang_vel_b, self.gravity_b = imu_signals(self.base_quat, self.base_ang_vel,
                                                     self.base_rot)
        self.qdd = (self.qd - self.last_qd) / self.dt
        self.last_qd = self.qd
        n = torch.arange(self.num_envs)
        centre = self.bar_centre[n, self.support_bar]
        axis, fwd = self.bar_axis[n, self.support_bar], self.bar_forward[n, self.support_bar]
        self.torso_energy = torch.as_tensor(
            torso_energy(self.robot, s, centre[:, 2].numpy()), dtype=torch.float32)
        # orientations relative to the support bar's frame (x forward, y along the bar)
        frame = torch.stack([fwd, axis, torch.tensor([0.0, 0.0, 1.0]).expand_as(fwd)], -1)
        base_local = frame.transpose(1, 2) @ self.base_rot
        hand_local = frame.transpose(1, 2)[:, None] @ self.hook_rot
        self.base_tilt = torch.hypot(*_roll_yaw(base_local))
        self.hook_roll_yaw = torch.stack(_roll_yaw(hand_local), -1)  # (N, 2, 2)
        self.base_lateral = ((self.base_pos - centre) * axis).sum(-1)

    def _sagittal(self, points: torch.Tensor) -> torch.Tensor:
        """(N, 2) coordinates (s, z) of world points (N, 3) in the support bar's plane."""
        n = torch.arange(self.num_envs)
        c, fwd = self.bar_centre[n, self.support_bar], self.bar_forward[n, self.support_bar]
        return torch.stack([((points - c) * fwd).sum(-1), points[:, 2]], -1)

    def _reaching_hook(self) -> torch.Tensor:
        return self.hook_pos[torch.arange(self.num_envs), self.phase]

    def _reaching_point(self) -> torch.Tensor:
        """(N, 3) world position of the reaching hand's point that follows the waypoints:
        the hook tip (``reference="tip"``), the hand link's origin (``"hand"``) or the
        hook's arc centre (``"hook"``)."""
        n = torch.arange(self.num_envs)
        rot = self.hook_rot[n, self.phase]  # (N, 3, 3) the hand's orientation
        offset = self.reference_offset[self.phase]  # (N, 3) hand frame
        return self.hook_pos[n, self.phase] + (rot @ offset[..., None])[..., 0]

    def _start_phase(self, env_ids, index=None) -> None:
        n = torch.arange(self.num_envs)
        last = (self.num_bars - 1).clamp(min=0)
        tgt = torch.minimum(self.target_bar, last)
        plane = lambda bars: self._sagittal(self.bar_centre[n, bars])  # noqa: E731
        points = phase_waypoints(self.task_cfg.waypoints, plane(self.reach_bar),
                                 plane(self.support_bar), plane(tgt))
        hand = self._sagittal(self._reaching_point())
        self.waypoints.start_phase(env_ids, points[env_ids], hand[env_ids], index)

    # ------------------------------------------------------------ phase logic
    def _update_phase(self) -> None:
        """Waypoint progress; a reach counts when the reaching hook holds the target bar
        for ``reach_hold_steps``; then the phase flips."""
        self.waypoints.update(self._sagittal(self._reaching_point()))
        n = torch.arange(self.num_envs)
        if self.task_cfg.release_passes_w1:  # let go before w1 was passed: on to w2
            released = ~self.hook_engaged[n, self.phase] & (self.waypoints.index == 0)
            if released.any():
                self.waypoints.skip_to(released.nonzero(as_tuple=True)[0], 1)
        on_target = self.hook_engaged[n, self.phase] & (self.hook_bar[n, self.phase]
                                                        == self.target_bar)
        self.hold_steps = torch.where(on_target, self.hold_steps + 1,
                                      torch.zeros_like(self.hold_steps))
        reached = self.hold_steps >= self.task_cfg.reach_hold_steps
        self.reached = reached
        if reached.any():
            ids = reached.nonzero(as_tuple=True)[0]
            self.bars_reached[ids] += 1
            self.reach_bar[ids] = self.support_bar[ids]
            self.support_bar[ids] = self.target_bar[ids]
            self.target_bar[ids] = self.support_bar[ids] + 1
            self.phase[ids] = 1 - self.phase[ids]
            self.hold_steps[ids] = 0
            self.phase_steps[ids] = 0
            # the curriculum's record: a reach passed all five waypoints
            self.waypoints.end_phase(ids, torch.ones(len(ids), dtype=torch.bool))
            self._start_phase(ids)
        self._swap_on_lost_support()

    def _swap_on_lost_support(self) -> None:
        """``TaskConfig.lost_support_s``: the support hook off its bar that long while
        the reaching hook holds a bar behind the support's swaps the hands' roles. Behind
        the support's, not the target: from a hang with both hooks on one bar the phase
        names the hand that reaches, and letting go of the other must not become a reach
        of its own."""
        limit = int(round(self.task_cfg.lost_support_s / self.dt))
        if limit <= 0:
            return
        n = torch.arange(self.num_envs)
        off = ~self.hook_engaged[n, 1 - self.phase]
        self.support_off_steps = torch.where(off, self.support_off_steps + 1,
                                             torch.zeros_like(self.support_off_steps))
        holding = self.hook_bar[n, self.phase]
        behind = self.hook_engaged[n, self.phase] & (holding >= 0) & (holding < self.support_bar)
        swap = (self.support_off_steps >= limit) & behind & ~self.reached
        if not swap.any():
            return
        ids = swap.nonzero(as_tuple=True)[0]
        new_support = holding[ids]
        # a reach whose grip was lost is taken back: the count is net progress
        lost = (self.support_bar[ids] - new_support).clamp(min=0).float()
        self.bars_reached[ids] = (self.bars_reached[ids] - lost).clamp(min=0)
        self.waypoints.end_phase(ids, torch.zeros(len(ids), dtype=torch.bool))
        self.phase[ids] = 1 - self.phase[ids]
        self.support_bar[ids] = new_support
        self.target_bar[ids] = new_support + 1
        # the free hand left the bar behind (w1 passed), as in a mid-reach start
        self.reach_bar[ids] = (new_support - 1).clamp(min=0)
        self.hold_steps[ids] = 0
        self.phase_steps[ids] = 0
        self.support_off_steps[ids] = 0
        self._start_phase(ids, torch.ones(len(ids), dtype=torch.long))

    def _check_termination(self) -> None:
        """The termination manager's terms (:mod:`brachia_cli.task.terminations`) on this
        step's state: ``terminated`` (failures) and ``time_out`` (truncations)."""
        touching = self.hook_touch.any(dim=1)
        self.no_contact_steps = torch.where(touching, torch.zeros_like(self.no_contact_steps),
                                            self.no_contact_steps + 1)
        self.terminated, self.time_out = self.termination_manager.compute(self)

    @property
    def stalled(self) -> torch.Tensor:
        """(N,) the episodes the reach's deadline ended at the last step."""
        return self.termination_manager.ended("phase_timeout")

    @property
    def overspeed(self) -> torch.Tensor:
        """(N,) the episodes deploy's velocity rule ended at the last step."""
        return self.termination_manager.ended("overspeed")

    @property
    def tilted(self) -> torch.Tensor:
        """(N,) the episodes deploy's tilt rule ended at the last step."""
        return self.termination_manager.ended("tilt")

    def rule_speed(self) -> torch.Tensor:
        """(N, J) |q-dot| as the velocity rules read it (``TaskConfig.joint_speed``): at
        the policy step, or the peak over the period's physics steps (deploy's view)."""
        return self.qd_peak if self.task_cfg.joint_speed == "peak" else self.qd.abs()

    def torso_tilt_deg(self) -> torch.Tensor:
        """(N,) the torso's tilt from upright in degrees: the angle of its z axis from the
        world's (eval reports it; deploy no longer stops on it: docs/deploy.md)."""
        return torch.rad2deg(torch.acos(self.base_rot[:, 2, 2].clamp(-1.0, 1.0)))

    # ---------------------------------------------------------------- critic
    def _push_histories(self) -> None:
        """Shift the critic's histories by one policy step (newest last)."""
        self.q_history = torch.cat([self.q_history[:, 1:], self.q[:, None]], 1)
        self.qd_history = torch.cat([self.qd_history[:, 1:], self.qd[:, None]], 1)
        self.err_history = torch.cat([self.err_history[:, 1:],
                                      (self.q_target - self.q)[:, None]], 1)
        imu = torch.cat([self.ang_vel_b, self.gravity_b], -1)
        self.imu_history = torch.cat([self.imu_history[:, 1:], imu[:, None]], 1)

    def _critic_observation(self) -> torch.Tensor:
        R = self.base_rot  # (N, 3, 3)
        to_torso = lambda v: torch.einsum("nji,n...j->n...i", R, v)  # noqa: E731
        hook_pos = to_torso(self.hook_pos - self.base_pos[:, None])
        hook_force = to_torso(self.hook_force)
        # the five bars nearest the torso, in the torso frame
        dist = (self.bar_centre - self.base_pos[:, None]).norm(dim=-1)
        dist = torch.where(self.bar_valid, dist, torch.full_like(dist, math.inf))
        k = min(NEAREST_BARS, dist.shape[1])
        nearest = dist.topk(k, largest=False).indices  # (N, k)
        rows = torch.arange(self.num_envs)[:, None]
        centre = to_torso(self.bar_centre[rows, nearest] - self.base_pos[:, None])
        base_yaw = torch.atan2(R[:, 1, 0], R[:, 0, 0])
        yaw = _wrap(self.bar_yaw[rows, nearest] - base_yaw[:, None])
        bars = torch.cat([centre, yaw[..., None], self.bar_length[rows, nearest][..., None],
                          self.bar_diameter[rows, nearest][..., None]], -1)
        if k < NEAREST_BARS:
            bars = torch.cat([bars, torch.zeros(self.num_envs, NEAREST_BARS - k, 6)], 1)
        parts = [
            self.q_history.flatten(1), self.qd_history.flatten(1), self.err_history.flatten(1),
            self.imu_history.flatten(1), self.hook_engaged.float(), hook_force.flatten(1),
            self.friction[:, None], hook_pos.flatten(1), bars.flatten(1),
        ]
        if self.task_cfg.critic_waypoints:  # simulation only: r_pos and r_succ read them
            wp = self.waypoints
            parts += [wp.index[:, None].float() / NUM_WAYPOINTS, wp.p_ref - wp.hand,
                      wp.target_dist_norm[:, None]]
        return torch.cat(parts, -1)

    # -------------------------------------------------------------- logging
    def _step_log(self) -> dict:
        # pass_rate: over the phases of the last decided curriculum interval; now: the
        # fraction of envs whose current phase has passed it, at this instant
        rate, now = self.waypoints.pass_rate(), self.waypoints.instant_pass_rate()
        log = {f"Curriculum/waypoint{i + 1}_pass_rate": rate[i] for i in range(5)}
        log.update({f"Curriculum/waypoint{i + 1}_now": now[i] for i in range(5)})
        log.update({f"Curriculum/waypoint{i + 1}_threshold": self.waypoints.threshold[i]
                    for i in range(5)})
        return log

    def _episode_log(self, ids) -> dict:
        log = self.reward_manager.reset(ids)
        log["Episode/bars_reached"] = float(self.bars_reached[ids].mean())
        log.update(self.termination_manager.reset(ids))
        if self.task_cfg.restart_prob > 0:  # the ended episodes that began at a reach
            log["Episode/restarts"] = float(self.restarted[ids].float().mean())
        log["Episode/length_s"] = float(self.episode_length_buf[ids].float().mean() * self.dt)
        if self.course_curriculum is not None:  # the ended episodes' mean course level
            log["Episode/course_level"] = float(self.course_curriculum.levels[ids.numpy()].mean())
        return log

    # ------------------------------------------------------------ randomisation
    def _randomize_bodies(self) -> None:
        """Link masses and centres of mass per env, once at start (as Legged Gym)."""
        r = self.task_cfg.randomization
        links = self.robot.links
        n = self.num_envs
        masses = np.array([link.mass for link in links])[None] * self.rng.uniform(
            *r.mass_scale, (n, len(links)))
        coms = np.stack([link.com for link in links])[None].repeat(n, 0)
        scale = np.full(len(links), 0.25 * r.com_offset)
        scale[0] = r.com_offset
        coms = coms + self.rng.uniform(-1, 1, coms.shape) * scale[None, :, None]
        ids = list(range(n))
        self.engine.set_link_inertials(ids, masses=masses, coms=coms)

    # ------------------------------------------------------------ persistence
    def state_dict(self) -> dict:
        state = {"waypoints": self.waypoints.state_dict(), "stage": self.reward_manager.stage,
                 "common_step_counter": self.common_step_counter,
                 "rng": self.rng.bit_generator.state}
        if self.course_curriculum is not None:
            state["course_curriculum"] = self.course_curriculum.state_dict()
        return state

    def load_state_dict(self, state: dict) -> None:
        self.waypoints.load_state_dict(state["waypoints"])
        self.set_stage(int(state["stage"]))
        self.common_step_counter = int(state["common_step_counter"])
        self.rng.bit_generator.state = state["rng"]
        if self.course_curriculum is not None and "course_curriculum" in state:
            # the levels resume; the courses in play are redrawn at the next resets
            self.course_curriculum.load_state_dict(state["course_curriculum"])

    def close(self) -> None:
        self.engine.close()


def _roll_yaw(R: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Roll (tilt of the body z axis toward the local y) and yaw (of its x axis about
    the local z) of rotations ``R`` (..., 3, 3) already in the local frame."""
    z, x = R[..., :, 2], R[..., :, 0]
    return torch.atan2(-z[..., 1], z[..., 2]), torch.atan2(x[..., 1], x[..., 0])


def _wrap(a: torch.Tensor) -> torch.Tensor:
    return torch.remainder(a + math.pi, 2 * math.pi) - math.pi
