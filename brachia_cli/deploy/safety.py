"""The deploy path's safety rules, each in one place, and its exit codes.

A rule that fires raises :class:`SafetyFault` naming it; the deploy loop then damps,
zeroes and disables the motors (docs/deploy.md). The rules read the loop's config
(``DeployConfig``), the robot files' limits and the bus's replies and counters:

* :class:`ReplyCheck` — every reply of every round: the motor's error byte, position
  inside the limits plus a margin, no jump faster than the joint can move, temperature,
  velocity and torque (on a threshold the reply's 12-bit field can report), and an
  encoder that follows its commands (the stale-encoder rule);
* :class:`FrameWatch` — wrong-id, duplicate, malformed and foreign frames, counted over a
  window of cycles: one stray frame is logged, frames that persist are a fault; missing
  or late replies; bus errors;
* :func:`check_imu` — a stale or missing IMU sample; a reading that is not finite or out of
  the sensor's range; the envelope's torso angular rate (:mod:`brachia_cli.envelope`);
* :class:`FreeFallCheck` — the envelope's ``free_fall`` rule on the IMU's accelerometer,
  through the envelope's own filter;
* :class:`SupportCheck` — the envelope's ``support_lost`` rule on the hooks' heights as
  the IMU and the encoders estimate them (the envelope's own estimate and window).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from brachia_cli.deploy.mit import T_BITS, step
from brachia_cli.envelope import (
    GRAVITY,
    HookHeightEstimate,
    SupportLostWindow,
    check_imu_values,
    is_free_fall,
    load_envelope,
    low_pass_specific_force,
)

# Exit codes of `brachia deploy` (docs/deploy.md). 2 is the CLI's setup error
# (BrachiaError): raised before any motor is enabled.
EXIT_OK = 0  # stopped normally (duration reached), every motor confirmed disabled
EXIT_SAFETY_STOP = 1  # a safety rule fired
EXIT_SETUP_ERROR = 2  # bad arguments, robot files, ports, IMU, policy: nothing enabled
EXIT_OPERATOR_STOP = 3  # Ctrl-C, SIGTERM, the e-stop key, or the confirmation declined
EXIT_INTERNAL_ERROR = 4  # an exception (policy, IMU, bus, code) stopped the run
EXIT_NOT_DISABLED = 5  # the stop ran, but a motor never confirmed its disable: cut power

OUTCOME_EXIT = {"finished": EXIT_OK, "safety stop": EXIT_SAFETY_STOP,
                "operator stop": EXIT_OPERATOR_STOP, "internal error": EXIT_INTERNAL_ERROR}

#: the default robot's safety envelope (robots/mevita_dual_arm/envelope.yaml): the
#: defaults of ``DeployConfig``'s angular-rate, velocity and position rules
ENVELOPE = load_envelope()
MAX_ANGULAR_RATE = ENVELOPE["angular_rate"].threshold  # rad/s

FRAME_RULES = {"wrong_id": "wrong-id reply", "duplicate": "duplicate replies",
               "malformed": "malformed frames", "foreign": "foreign frames"}


class SafetyFault(Exception):
    """A safety rule fired; ``rule`` names it (for the log and the exit message)."""

    outcome = "safety stop"

    def __init__(self, rule: str, detail: str = ""):
        super().__init__(f"{rule}: {detail}" if detail else rule)
        self.rule = rule
        self.detail = detail


class OperatorStop(SafetyFault):
    """Ctrl-C, SIGTERM or the e-stop key: stopped the same way, reported as an abort."""

    outcome = "operator stop"


class ReplyCheck:
    """Checks every decoded reply against the robot's limits and the previous reply.

    The stale-encoder rule: a motor's position reads bit-identical while its commanded
    target (gains on) travels more than ``STALE_ENCODER_TRAVEL_RAD`` in total, over at
    least ``STALE_ENCODER_CYCLES`` cycles: a frozen encoder, or a joint that is blocked.
    Source: the largest target travel during a bit-identical position run in a clean
    HIL run of the shipped default (``brachia deploy --hil --course hw4 --policy default
    --phase auto --duration 7.5``, 2026-12-24) is 0.26 rad (the elbows, 24-26 cycles;
    the shoulder roll and yaw joints, which the HIL's hanging robot barely moves, read
    one code for 570 cycles while their targets travel 0.24 rad); 0.261 rad in 48.8 s of
    policy control of the same run made longer (stopped then by the velocity rule). The
    bound is that with a 35 % margin. A tracking-error bound (|target - q|) is not used:
    in the 7.5 s run the error passes 1.0 rad for 59 cycles in a row in a good swing
    (1.23 rad at most).
    """

    STALE_ENCODER_TRAVEL_RAD = 0.35
    STALE_ENCODER_CYCLES = 10  # 50 ms at 200 Hz: a single policy step never trips it

    def __init__(self, robot, motors, firmware, cfg):
        self.robot, self.motors, self.firmware, self.cfg = robot, motors, firmware, cfg
        n = len(motors)
        full = np.array([m.ranges.t_max for m in motors])
        code = np.array([step(-m.ranges.t_max, m.ranges.t_max, T_BITS) for m in motors])
        top = full - code
        limit = cfg.torque_ratio * robot.torque_limit
        # Beyond the limit is only reportable where the reply's 12-bit field reaches past
        # it (AK10-9: +-65 N m field, 48 N m limit). The AK70-10's field saturates at
        # exactly its 25 N m limit: there a saturated reading (within one code of full
        # scale) is the fault, unless the command asked for that much torque (then it is
        # the motor's own clip, as in training). "The command" is this round's or the
        # round's before: a motor answers a command at once, with the torque its current
        # loop is still making for the command before (measured in HIL: a policy step
        # that turns the target round gets a saturated reading of the last target's
        # torque; docs/deploy.md).
        # A motor clipped at its limit reads the limit's nearest code, up to one code above
        # it (AK10-9: 48 N m reads 48.02): beyond that is the fault.
        self.torque_reportable = limit < top
        self.torque_limit = np.minimum(limit, top)
        self.torque_threshold = np.where(self.torque_reportable, limit + code, top)
        self.velocity_threshold = cfg.velocity_ratio * robot.velocity_limit
        self.last_q = np.full(n, np.nan)
        self.last_t = np.full(n, np.nan)
        self.last_command = None  # the previous round's (q target, kp, kd)
        # the stale-encoder rule: cycles each position has read the same, and how far
        # its target has travelled meanwhile
        self.same_q_cycles = np.zeros(n, dtype=int)
        self.target_travel = np.zeros(n)

    def _name(self, i: int) -> str:
        return f"{self.robot.joint_names[i]} (CAN id {self.motors[i].can_id})"

    def _torque_fault(self, i: int, rep, asked) -> bool:
        if self.torque_reportable[i]:
            return abs(rep.tau) > self.torque_threshold[i]
        explained = self.torque_threshold[i] - self.cfg.torque_clip_margin
        return (abs(rep.tau) >= self.torque_threshold[i]
                and abs(asked(i, rep)) < explained
                and abs(asked(i, rep, self.last_command)) < explained)

    def check(self, replies, period: float, command=None) -> None:
        """Raise SafetyFault for the first reply that breaks a rule; then remember the
        accepted replies as the reference for the next jump check.

        ``command``: the round's (q target, kp, kd) arrays, for the torque the motor's PD
        was asked for at the reply's state (None: zero gains)."""
        c, r = self.cfg, self.robot

        def asked(i, rep, cmd=command):
            if cmd is None:
                return 0.0
            target, kp, kd = cmd
            return kp[i] * (target[i] - rep.q) - kd[i] * rep.qd

        for rep in replies:
            i = rep.index
            if rep.error:
                raise SafetyFault("motor error", f"{self._name(i)} reports error {rep.error} "
                                  f"({self.firmware.error_name(rep.error)})")
            lo, hi = r.lower[i] - c.position_margin, r.upper[i] + c.position_margin
            if not lo <= rep.q <= hi:
                raise SafetyFault("position outside limits",
                                  f"{self._name(i)} at {rep.q:+.2f} rad (limits "
                                  f"{r.lower[i]:+.2f}..{r.upper[i]:+.2f} by "
                                  f"{c.position_margin} rad)")
            if rep.kind != "late" and not math.isnan(self.last_q[i]):
                dt = max(rep.stamp - self.last_t[i], period)
                allowed = c.jump_ratio * r.velocity_limit[i] * dt + c.jump_slack
                jump = abs(rep.q - self.last_q[i])
                if jump > allowed:
                    raise SafetyFault("position jump",
                                      f"{self._name(i)} moved {jump:.2f} rad in "
                                      f"{dt * 1000:.1f} ms (at most {allowed:.2f} rad)")
            if not c.temperature_min_c <= rep.temperature <= c.temperature_max_c:
                raise SafetyFault("motor temperature",
                                  f"{self._name(i)} at {rep.temperature:.0f} degC (allowed "
                                  f"{c.temperature_min_c:.0f}-{c.temperature_max_c:.0f})")
            if abs(rep.qd) > self.velocity_threshold[i]:
                raise SafetyFault("velocity limit", f"{self._name(i)} at {rep.qd:.1f} rad/s "
                                  f"(limit {self.velocity_threshold[i]:.0f})")
            if self._torque_fault(i, rep, asked):
                raise SafetyFault("torque limit", f"{self._name(i)} at {rep.tau:.2f} N m "
                                  f"(limit {self.torque_limit[i]:.2f}"
                                  + ("" if self.torque_reportable[i] else
                                     ", the reply's full scale; the command asked for "
                                     f"{asked(i, rep):.1f}, the one before "
                                     f"{asked(i, rep, self.last_command):.1f}") + ")")
        self._check_stale_encoders(replies, command)
        for rep in replies:
            if rep.kind == "reply":
                self.last_q[rep.index], self.last_t[rep.index] = rep.q, rep.stamp
        self.last_command = command

    def _check_stale_encoders(self, replies, command) -> None:
        """The stale-encoder rule (class docstring); reads the replies before
        ``last_q`` is updated."""
        if command is None:
            self.same_q_cycles[:] = 0
            self.target_travel[:] = 0.0
            return
        target, kp, _ = command
        moved = (np.zeros_like(self.target_travel) if self.last_command is None
                 else np.abs(np.asarray(target) - np.asarray(self.last_command[0])))
        for rep in replies:
            if rep.kind != "reply":
                continue
            i = rep.index
            if rep.q != self.last_q[i] or kp[i] <= 0:
                self.same_q_cycles[i] = 0
                self.target_travel[i] = 0.0
                continue
            self.same_q_cycles[i] += 1
            self.target_travel[i] += moved[i]
            if (self.same_q_cycles[i] >= self.STALE_ENCODER_CYCLES
                    and self.target_travel[i] > self.STALE_ENCODER_TRAVEL_RAD):
                raise SafetyFault("stale encoder",
                                  f"{self._name(i)} reads {rep.q:+.4f} rad for "
                                  f"{self.same_q_cycles[i]} cycles while its target "
                                  f"travelled {self.target_travel[i]:.2f} rad (at most "
                                  f"{self.STALE_ENCODER_TRAVEL_RAD} rad)")


class FrameWatch:
    """Frames that are not what a round expects, counted over the last cycles."""

    def __init__(self, robot, cfg):
        self.robot, self.cfg = robot, cfg
        self.window = {k: deque(maxlen=cfg.bad_frame_window) for k in FRAME_RULES}
        #: per round, which motors gave no reply in their window (lost or late)
        self.missed = deque(maxlen=cfg.bad_frame_window)

    def check(self, stats) -> None:
        c = self.cfg
        if stats.bus_errors >= c.max_bus_errors:
            raise SafetyFault("bus errors",
                              f"{stats.bus_errors} in one cycle ({stats.last_error})")
        for kind, rule in FRAME_RULES.items():
            counts = self.window[kind]
            counts.append(getattr(stats, kind))
            if sum(counts) >= c.max_bad_frames:
                raise SafetyFault(rule, f"{sum(counts)} in the last {len(counts)} cycles, "
                                  f"newest: {stats.last_frame.get(kind, '?')}")
        worst = int(stats.missing.argmax())
        if stats.missing[worst] >= c.max_missing_replies:
            late = stats.late_streak[worst] if stats.late_streak is not None else 0
            if late:  # it answers, but after its window: stale data, never used
                raise SafetyFault("late replies", f"{self.robot.joint_names[worst]}: no reply "
                                  f"within its window for {stats.missing[worst]} cycles, "
                                  f"{late} of them late")
            raise SafetyFault("missing replies", f"{self.robot.joint_names[worst]} silent for "
                              f"{stats.missing[worst]} cycles")
        # the same motor missing rounds on and off: a reply more than two windows late
        # cannot be told from a fresh one (no sequence number), so a motor that misses
        # one round in two or three is stopped here, not trusted
        self.missed.append(np.asarray(stats.missing) > 0)
        counts = np.sum(self.missed, axis=0)
        worst = int(counts.argmax())
        if counts[worst] >= c.max_intermittent_replies:
            raise SafetyFault("intermittent replies", f"{self.robot.joint_names[worst]}: no "
                              f"reply within its window in {counts[worst]} of the last "
                              f"{len(self.missed)} cycles (at most "
                              f"{c.max_intermittent_replies - 1})")


def check_imu(imu, now: float, cfg, envelope=None) -> None:
    """A stale or missing sample; a reading the IMU cannot have made (``envelope``'s
    ``imu_range``, the default robot's if None); a torso angular rate beyond the envelope's
    (``cfg.max_angular_rate``)."""
    if imu is None or now - imu.stamp > cfg.imu_timeout_s:
        age = "no sample" if imu is None else f"{now - imu.stamp:.3f} s old"
        raise SafetyFault("IMU stale or missing", f"{age} (limit {cfg.imu_timeout_s} s)")
    bad = check_imu_values(envelope or ENVELOPE, imu.quat, imu.ang_vel,
                           getattr(imu, "accel", None))
    if bad:
        raise SafetyFault("IMU reading invalid", f"IMU {bad}")
    rate = float(np.linalg.norm(imu.ang_vel))
    if rate > cfg.max_angular_rate:
        raise SafetyFault("torso angular rate", f"{rate:.1f} rad/s (limit "
                          f"{cfg.max_angular_rate:.1f}, the envelope's)")



class FreeFallCheck:
    """The envelope's ``free_fall`` rule on the IMU's accelerometer, as eval applies it:
    each new sample (a stamp not seen before) feeds the rule's first-order low-pass of
    |specific force| (:func:`brachia_cli.envelope.low_pass_specific_force`) over the time
    since the last one; below the rule's threshold is a fault. The filter starts at g, the
    reading of a robot at rest, so neither the first samples nor the soft start can trip
    it: from rest, a free fall crosses 2.5 m/s^2 after 0.21 s (the rule's ``source``).

    An IMU without an accelerometer (``accel`` None) leaves the rule off; ``applies`` says
    whether it has one. One that sent accelerations and then sends none is an invalid
    reading: the rule must not go off unseen mid-run."""

    def __init__(self, envelope):
        self.rule = envelope["free_fall"]
        self.force = GRAVITY  # the low-passed |specific force|, m/s^2
        self.lowest = GRAVITY  # the smallest filtered value so far: the run's margin
        self.stamp: float | None = None  # of the last sample fed to the filter
        self.samples = 0

    @property
    def applies(self) -> bool:
        """Whether an acceleration has been read (the rule is live)."""
        return self.stamp is not None

    def check(self, imu, t: float) -> None:
        """Feed ``imu``'s sample (once per stamp); ``t`` is the log's time, for the
        message."""
        if imu is None or imu.stamp == self.stamp:
            return
        if imu.accel is None:
            if self.applies:
                raise SafetyFault("IMU reading invalid", "IMU acceleration missing after "
                                  f"{self.samples} samples with one")
            return
        dt = 0.0 if self.stamp is None else imu.stamp - self.stamp
        self.stamp = imu.stamp
        self.samples += 1
        self.force = float(low_pass_specific_force(self.force, imu.accel, dt, self.rule))
        self.lowest = min(self.lowest, self.force)
        if is_free_fall(self.force, self.rule):
            raise SafetyFault("free fall", f"low-passed |specific force| {self.force:.2f} "
                              f"m/s^2 below {self.rule.threshold:g} (tau "
                              f"{self.rule.window_s:g} s, the envelope's) at t = {t:.3f} s")


class SupportCheck:
    """The envelope's ``support_lost`` rule, as eval applies it, on what the robot
    measures: each new IMU sample (a stamp not seen before), with the motors' newest
    positions, feeds :class:`~brachia_cli.envelope.HookHeightEstimate` (the IMU's
    orientation and specific force, the hooks' points from forward kinematics on the
    encoders) and the rule's window (:class:`~brachia_cli.envelope.SupportLostWindow`).
    Both hooks lower than the window ago by more than the threshold is a fault.

    The estimate starts at rest, as deploy does (the robot hangs still when it starts).
    Without an accelerometer the rule cannot run (``applies`` stays False; deploy says so
    with the free-fall rule, which needs the same sensor)."""

    def __init__(self, robot, envelope):
        from brachia_cli.robot.kinematics import hook_points  # the robot package is heavy

        self._hook_points = hook_points
        self.robot = robot
        self.rule = envelope["support_lost"]
        self.estimate = HookHeightEstimate(1, self.rule.estimator_tau_s)
        self.window = SupportLostWindow(self.rule)
        self.stamp: float | None = None  # of the last sample fed
        self.samples = 0
        self.largest_drop = 0.0  # the largest drop of the higher hook so far: the margin

    @property
    def applies(self) -> bool:
        return self.stamp is not None

    @property
    def drop(self) -> float | None:
        """The last sample's drop of the higher hook over the window (m)."""
        return None if self.window.drop is None else float(self.window.drop[0])

    def check(self, imu, q, t: float) -> None:
        """Feed ``imu``'s sample (once per stamp) with joint positions ``q`` (J,);
        ``t`` is the log's time, for the message."""
        if imu is None or imu.accel is None or imu.stamp == self.stamp or q is None:
            return
        dt = 0.0 if self.stamp is None else imu.stamp - self.stamp
        self.stamp = imu.stamp
        self.samples += 1
        hooks = self._hook_points(self.robot, np.asarray(q, dtype=float))[None]  # (1, 2, 3)
        z = self.estimate.update(dt, np.asarray(imu.quat, dtype=float)[None],
                                 np.asarray(imu.accel, dtype=float)[None], hooks)
        fired = bool(self.window.update(imu.stamp, z)[0])
        self.largest_drop = max(self.largest_drop, self.drop)
        if fired:
            raise SafetyFault("support lost", f"both hooks at least {self.drop:.3f} m lower "
                              f"than {self.rule.window_s:g} s before (more than "
                              f"{self.rule.threshold:g} m, the envelope's), estimated from "
                              f"the IMU and the encoders, at t = {t:.3f} s")
