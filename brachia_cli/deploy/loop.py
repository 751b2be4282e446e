"""The deploy loop: the policy at 50 Hz, MIT commands at 200 Hz, every safety rule.

Order of events (docs/deploy.md): confirmation -> listen (any frame on the bus from
another node refuses the start, nothing sent) -> clear command -> enable (zero gains)
-> pre-flight (every motor answers in the firmware's layout, temperatures plausible,
positions inside the limits, pose near the hanging pose, a fresh IMU) -> soft start
(gains ramp over >= 3 s toward the default pose) -> policy control. Any rule that fires,
the operator's stop (Ctrl-C, SIGTERM, the e-stop key) and any exception (policy, IMU,
bus) -> damping mode for a moment -> zero command -> disable, retried until every motor's
reply confirms it. Every cycle, the damping phase and the final state of each motor are
logged, line by line.

Time is the clock's (:mod:`brachia_cli.deploy.clock`): real time on the robot, the HIL's
lock-step simulated time in tests, so the timing rules see the same cycle lengths
however loaded the machine is.

Every IMU sample, from pre-flight on, also feeds the envelope's ``free_fall`` rule
(:class:`~brachia_cli.deploy.safety.FreeFallCheck`: the envelope's low-pass of the
accelerometer's |specific force|, started at g). An IMU that gives no acceleration leaves
that rule off, and the loop says so once, at the first sample, in the log (event ``free
fall not applied``) and on the console.

Each cycle's record carries what the loop's delays are measured from
(:mod:`brachia_cli.deploy.delays`), in seconds since the run's start like ``t``:
``sent_t`` (the command round sent), ``reply_t`` (each motor's reply to it, null if it
missed the round), ``imu_t`` (the IMU sample's stamp); a cycle in which the policy ran
adds the stamps of the observation it used (``obs_reply_t``, ``obs_imu_t``) and
``infer_ms``, the observation-to-target time on the wall clock (lock-step time stands
still while the policy computes).
"""

from __future__ import annotations

import json
import os
import queue
import signal
import time
import traceback
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from rich.console import Console
from rich.markup import escape

from brachia_cli.deploy.clock import RealClock
from brachia_cli.deploy.safety import (
    ENVELOPE,
    EXIT_NOT_DISABLED,
    MAX_ANGULAR_RATE,
    OUTCOME_EXIT,
    FrameWatch,
    FreeFallCheck,
    OperatorStop,
    ReplyCheck,
    SafetyFault,
    SupportCheck,
    check_imu,
)
from brachia_cli.envelope import envelope_path, load_envelope
from brachia_cli.errors import BrachiaError
from brachia_cli.task.config import TaskConfig
from brachia_cli.task.observations import ACTOR_DIM, actor_observation
from brachia_cli.task.targets import bound_target_step, max_target_step

__all__ = ["DeployConfig", "DeployLoop", "KeySource", "SafetyFault", "OperatorStop"]


@dataclass(frozen=True)
class DeployConfig:
    motor_hz: float = 200.0
    decimation: int = 4  # motor cycles per policy step (50 Hz policy)
    soft_start_s: float = 3.0
    # Before its first frame the loop listens this long and refuses to start if anything
    # speaks: the motors answer only when spoken to, so a frame is another node's. 0.1 s
    # is 20 cycles of a 200 Hz controller.
    listen_s: float = 0.1
    damping_kd: float = 1.0
    damping_s: float = 0.5
    temperature_min_c: float = 0.0
    temperature_max_c: float = 70.0
    # Pre-flight: a motor at rest reads near ambient. A reading above this at start is
    # more likely a wrong temperature offset for the firmware than a hot motor.
    start_temperature_max_c: float = 50.0
    pose_tolerance: float = 0.6  # rad, pre-flight: |q - default pose|
    limit_margin: float = 0.02  # rad, pre-flight: inside the joint limits by this
    # rad, every reply: inside the limits widened by this (the envelope's joint_position)
    position_margin: float = ENVELOPE["joint_position"].threshold
    jump_ratio: float = 2.0  # every reply: |dq| <= ratio * speed limit * dt + slack
    jump_slack: float = 0.05  # rad
    # fault above ratio * motor speed limit (the envelope's joint_speed)
    velocity_ratio: float = ENVELOPE["joint_speed"].threshold
    torque_ratio: float = 1.0  # fault above ratio * motor torque limit (measured)
    torque_clip_margin: float = 5.0  # N m: a saturated reading the command asked for
    imu_timeout_s: float = 0.1
    max_angular_rate: float = MAX_ANGULAR_RATE  # rad/s, the envelope's (envelope.yaml)
    max_missing_replies: int = 3  # consecutive cycles without a reply from one motor
    #: cycles without a reply from one motor within the last bad_frame_window, not in a
    #: row: replies more than two windows late look like fresh ones after a miss
    max_intermittent_replies: int = 3
    max_bus_errors: int = 3  # in one cycle
    max_bad_frames: int = 3  # wrong-id, duplicate, malformed or foreign frames (each kind)
    bad_frame_window: int = 20  # ... within this many cycles
    overrun_s: float = 0.025  # a motor cycle (5 ms) that takes longer than this
    action_limit: float = 10.0  # |action| beyond this is out of range (twice the task's clip)
    disable_tries: int = 3  # DISABLE rounds until every motor confirmed it
    log_fsync_cycles: int = 200  # the log is line-buffered and fsync'd this often
    phase_mode: str = "key"  # "key": the operator; "auto": alternate every auto_period_s
    auto_period_s: float = 2.5
    duration_s: float | None = None  # stop (normally) after this long under the policy


class KeySource:
    """Operator keys from a queue: 'l'/'r' set the reaching hand, space toggles, 'e' or
    'q' is the e-stop. The CLI feeds it from the terminal; tests feed it directly."""

    def __init__(self):
        self.queue: queue.Queue[str] = queue.Queue()

    def press(self, key: str) -> None:
        self.queue.put(key)

    def poll(self) -> list[str]:
        keys = []
        while True:
            try:
                keys.append(self.queue.get_nowait())
            except queue.Empty:
                return keys


class DeployLoop:
    def __init__(self, robot, policy, bus, imu, cfg: DeployConfig | None = None,
                 log_path: str | Path | None = None, keys: KeySource | None = None,
                 dry_run: bool = False, hooks=None, clock=None, console=None):
        self.robot, self.policy, self.bus, self.imu = robot, policy, bus, imu
        #: this robot's safety envelope (its envelope.yaml): the IMU's ranges
        self.envelope = load_envelope(envelope_path(robot))
        #: the envelope's free-fall rule on the IMU's accelerometer
        self.free_fall = FreeFallCheck(self.envelope)
        #: the envelope's support rule on the hooks' heights as the IMU and encoders
        #: estimate them
        self.support = SupportCheck(robot, self.envelope)
        self._free_fall_said = False  # whether the first sample was checked for it
        self.console = console or Console()
        self.cfg = cfg or DeployConfig()
        self.clock = clock or getattr(bus, "clock", None) or RealClock()
        self.keys = keys or KeySource()
        self.dry_run = dry_run
        self.hooks = hooks or {}  # test hooks: "before_cycle"(loop), "policy"(obs)->act
        self.log_path = Path(log_path) if log_path else None
        self._log = None
        self.phase = 1  # the paper's hardware run starts with the right hand
        self.cycle = 0
        self.fault: SafetyFault | None = None  # the rule that stopped the run, if one did
        self.exception: BaseException | None = None  # the exception, if one did
        self.outcome = "finished"
        self.stop_reason = "finished"
        self.disable_confirmed: np.ndarray | None = None  # (10,) bool after run()
        self.exit_code = 0
        self._signal: str | None = None
        self._doing = "setup"  # what the loop is doing, for an exception's message
        self._stage = "setup"
        self._logged_cycle = -1
        self._t0 = 0.0
        self.q_target = robot.default_pose.copy()
        self.action_scale = policy.action_scale if policy is not None else 0.5
        self.action_clip = policy.action_clip if policy is not None else TaskConfig.action_clip
        # the task's bound on each target's step, as the policy trained with it
        self.max_target_step = max_target_step(getattr(policy, "target_speed_ratio", 0.0),
                                               robot.velocity_limit,
                                               self.cfg.decimation / self.cfg.motor_hz)
        self.period = 1.0 / self.cfg.motor_hz
        self.gain_scale = 0.0
        self.kp_cmd = np.zeros(len(robot.joints))
        self.kd_cmd = np.zeros(len(robot.joints))
        self._imu_reading = None
        self._timer = time.perf_counter  # the wall clock, for infer_ms (in any clock)
        if bus is not None:
            # the bus waits for a motor's owed reply only while the motor may recover
            bus.missing_limit = self.cfg.max_missing_replies
            self.replies = ReplyCheck(robot, bus.motors, bus.firmware, self.cfg)
            self.frames = FrameWatch(robot, self.cfg)

    # ------------------------------------------------------------------ logging
    def _write(self, record: dict, sync: bool = False) -> None:
        if self._log is None:
            return
        self._log.write(json.dumps(record) + "\n")  # line-buffered: one write per line
        if sync:
            os.fsync(self._log.fileno())

    def _t(self) -> float:
        return self.clock.now() - self._t0

    def _since_t0(self, stamp) -> float | None:
        """A clock stamp as the log's time (None for none, or a never-seen nan)."""
        return None if stamp is None or np.isnan(stamp) else float(stamp - self._t0)

    def _observation_stamps(self, states, imu) -> dict:
        """When what the policy is about to see was measured: each motor's reply, the
        IMU sample (log times)."""
        return {"obs_reply_t": [self._since_t0(x) for x in states.stamp],
                "obs_imu_t": self._since_t0(imu.stamp)}

    def _log_cycle(self, stage: str, states, imu, **extra) -> None:
        self._logged_cycle = extra.get("cycle", self.cycle)
        if self._log is None:
            return
        st = self.bus.stats if self.bus is not None else None
        rec = {
            "t": self._t(), "cycle": self.cycle, "stage": stage, "phase": self.phase,
            "q": states.q.tolist(), "qd": states.qd.tolist(), "tau": states.tau.tolist(),
            "temperature": states.temperature.tolist(), "error": states.error.tolist(),
            "q_target": self.q_target.tolist(), "gain_scale": self.gain_scale,
            "kp": self.kp_cmd.tolist(), "kd": self.kd_cmd.tolist(),
            "imu_quat": None if imu is None else imu.quat.tolist(),
            "imu_ang_vel": None if imu is None else imu.ang_vel.tolist(),
            "imu_t": None if imu is None else self._since_t0(imu.stamp),
            "imu_accel": None if imu is None or imu.accel is None else imu.accel.tolist(),
            # the free-fall rule's low-passed |specific force| (None: no accelerometer)
            "free_fall_force": self.free_fall.force if self.free_fall.applies else None,
            # the support rule's estimated drop of the higher hook over its window (m)
            "support_drop": self.support.drop,
        }
        if st is not None:
            # this round's replies: a stamp only for a motor that answered it
            rec["reply_t"] = [self._since_t0(x) if a else None
                              for x, a in zip(states.stamp, self.bus.answered, strict=True)]
            rec["missing"] = st.missing.tolist()
            rec["answered"] = self.bus.answered.tolist()
            rec["frames"] = {k: v for k, v in st.round_counts().items() if v}
        rec.update(extra)
        self._write(rec, sync=self.cycle % self.cfg.log_fsync_cycles == 0)

    # -------------------------------------------------------------------- rules
    def _check_round(self, command=None) -> None:
        """The frame counters and every reply of the round just done."""
        self.frames.check(self.bus.stats)
        self.replies.check(self.bus.replies, self.period, command)

    def _check_imu(self, imu, states) -> None:
        """The IMU's rules (:func:`check_imu`), then its sample into the free-fall rule
        and, with the motors' newest ``states``, into the support rule; at the first
        sample, an IMU without an accelerometer is said once (log, console): neither rule
        can fire."""
        check_imu(imu, self.clock.now(), self.cfg, self.envelope)
        self.free_fall.check(imu, self._t())
        self.support.check(imu, None if states is None else states.q, self._t())
        if self._free_fall_said:
            return
        self._free_fall_said = True
        if not self.free_fall.applies:
            name = self.imu.describe() if hasattr(self.imu, "describe") else "the IMU"
            reason = (f"IMU {name} gives no acceleration: the envelope's free_fall and "
                      "support_lost rules cannot stop a drop in this run")
            self._write({"event": "free fall not applied", "t": self._t(), "reason": reason},
                        sync=True)
            self.console.print(f"[bold yellow]free fall not applied:[/] {escape(reason)}",
                               soft_wrap=True)

    def _check_keys_and_signals(self) -> None:
        if self._signal:
            raise OperatorStop(self._signal, "operator stop")
        for key in self.keys.poll():
            if key in ("e", "q", "\x1b"):
                raise OperatorStop("e-stop key", repr(key))
            if key == "l":
                self.phase = 0
            elif key == "r":
                self.phase = 1
            elif key == " ":
                self.phase = 1 - self.phase

    def preflight(self, states, imu) -> None:
        """Every motor answers in the firmware's layout, temperatures plausible,
        positions inside limits, hanging pose, a fresh IMU."""
        r, c = self.robot, self.cfg
        st = self.bus.stats
        if st.totals["malformed"]:
            raise SafetyFault("pre-flight: replies not in the firmware's layout",
                              f"{st.last_frame['malformed']} (firmware "
                              f"{self.bus.firmware.version} replies with "
                              f"{self.bus.firmware.reply_length} bytes)")
        if not states.seen.all():
            silent = [r.joint_names[i] for i in np.nonzero(~states.seen)[0]]
            raise SafetyFault("pre-flight: motors not answering", ", ".join(silent))
        self._check_round()
        warm = np.nonzero(states.temperature > c.start_temperature_max_c)[0]
        if len(warm):
            i = int(warm[0])
            raise SafetyFault("pre-flight: temperature implausible at start",
                              f"{r.joint_names[i]} reads {states.temperature[i]:.0f} degC "
                              f"at rest (above {c.start_temperature_max_c:.0f}); is the "
                              f"firmware's temperature offset "
                              f"({self.bus.firmware.temperature_offset_c}) right?")
        outside = np.nonzero((states.q < r.lower + c.limit_margin)
                             | (states.q > r.upper - c.limit_margin))[0]
        if len(outside):
            i = int(outside[0])
            raise SafetyFault("pre-flight: position outside limits",
                              f"{r.joint_names[i]} at {states.q[i]:+.2f} rad "
                              f"({r.lower[i]:+.2f}..{r.upper[i]:+.2f})")
        off = np.abs(states.q - r.default_pose)
        if off.max() > c.pose_tolerance:
            i = int(off.argmax())
            raise SafetyFault("pre-flight: not in the hanging pose",
                              f"{r.joint_names[i]} {off[i]:.2f} rad from it "
                              f"(tolerance {c.pose_tolerance})")
        self._check_imu(imu, states)

    # --------------------------------------------------------------- policy
    def _observation(self, states, imu) -> torch.Tensor:
        """The task's actor observation from hardware signals: the IMU already gives the
        body-frame rate; gravity in the torso frame is R^T (0, 0, -1)."""
        f = lambda a: torch.as_tensor(np.asarray(a), dtype=torch.float32)[None]  # noqa: E731
        gravity = _rot(imu.quat).T @ np.array([0.0, 0.0, -1.0])
        return actor_observation(f(imu.ang_vel), f(gravity), f(states.q), f(states.qd),
                                 torch.tensor([float(self.phase)]))

    def _policy_targets(self, states, imu) -> np.ndarray:
        obs = self._observation(states, imu)
        self._doing = "the policy"
        if "policy" in self.hooks:
            action = self.hooks["policy"](obs)
        elif self.policy is not None:
            action = self.policy.act(obs)
        else:
            action = torch.zeros(1, len(self.robot.joints))
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(action)):
            raise SafetyFault("policy output NaN", f"{action}")
        if np.any(np.abs(action) > self.cfg.action_limit):
            i = int(np.abs(action).argmax())
            raise SafetyFault("policy output out of range",
                              f"action[{i}] = {action[i]:.2f} (limit {self.cfg.action_limit})")
        # the task's clip, as in training: a policy's mean may ask past it (measured: 5.2)
        action = np.clip(action, -self.action_clip, self.action_clip)
        target = self.robot.default_pose + self.action_scale * action
        # per-cycle clamp to the joint limits
        target = np.clip(target, self.robot.lower, self.robot.upper)
        if self.max_target_step is not None:  # from the target before, as in training
            target = bound_target_step(target, self.q_target, self.max_target_step)
        return target

    def _read_imu(self):
        self._doing = "the IMU"
        self._imu_reading = self.imu.read()
        return self._imu_reading

    # ------------------------------------------------------------------- run
    def run(self) -> int:
        """The exit code (``brachia_cli.deploy.safety.EXIT_*``): 0 stopped normally,
        1 a safety rule fired, 3 an operator stop, 4 an exception; 5 if a motor never
        confirmed its disable. ``fault``, ``exception`` and the log say more. Raises
        :class:`~brachia_cli.errors.BrachiaError` (nothing sent, no log written) if
        another node speaks on the bus while the loop listens before enabling."""
        r = self.robot
        if not self.dry_run and self.bus is not None:
            self._listen_first()
        previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

        def on_signal(signum, frame):
            self._signal = "Ctrl-C" if signum == signal.SIGINT else "SIGTERM"

        for s in previous:
            signal.signal(s, on_signal)
        self._t0 = self.clock.now()
        if self.log_path is not None:
            self.log_path.parent.mkdir(parents=True, exist_ok=True)
            self._log = self.log_path.open("w", buffering=1)  # line-buffered
            fw = self.bus.firmware if self.bus is not None else None
            self._write({"header": True, "joint_names": list(r.joint_names),
                         "config": asdict(self.cfg), "dry_run": self.dry_run,
                         "clock": "lock-step" if self.clock.lockstep else "real time",
                         "firmware": None if fw is None else asdict(fw),
                         "can_ids": [j.can_id for j in r.joints],
                         "energy_reference": r.energy_reference,
                         "torso_mass": r.torso_mass}, sync=True)
        live = False
        try:
            if self.dry_run:
                self._dry_run()
            else:
                self._warm_up()
                live = True
                self._start_motors()
                self._control()
        except SafetyFault as fault:
            self._stopped_by(fault, None)
        except Exception as exc:  # noqa: BLE001 - anything else stops the robot too
            self._stopped_by(SafetyFault("exception", f"in {self._doing}: "
                                         f"{type(exc).__name__}: {exc}"), exc)
        try:
            if live:
                self._shutdown()
        finally:
            self.exit_code = OUTCOME_EXIT[self.outcome]
            if self.disable_confirmed is not None and not self.disable_confirmed.all():
                self.exit_code = EXIT_NOT_DISABLED
            self._write({"event": "stopped", "t": self._t(), "outcome": self.outcome,
                         "rule": None if self.fault is None else self.fault.rule,
                         "exit_code": self.exit_code,
                         "disable_confirmed": None if self.disable_confirmed is None
                         else bool(self.disable_confirmed.all()),
                         "motors": self._final_states()}, sync=True)
            for s, h in previous.items():
                signal.signal(s, h)
            if self._log is not None:
                self._log.close()
                self._log = None
        return self.exit_code

    def _stopped_by(self, fault: SafetyFault, exc: BaseException | None) -> None:
        self.fault = fault
        self.exception = exc
        self.outcome = "internal error" if exc is not None else fault.outcome
        self.stop_reason = fault.rule
        if self._logged_cycle != self.cycle and self.bus is not None and self._stage != "setup":
            # the cycle in which the rule fired had not been logged yet: log it now
            self._log_cycle(self._stage, self.bus.states, self._imu_reading, tripped=True)
        self._write({"event": "safety", "rule": fault.rule, "detail": fault.detail,
                     "outcome": self.outcome, "t": self._t(), "cycle": self.cycle,
                     "stage": self._stage,
                     "exception": None if exc is None else
                     "".join(traceback.format_exception(exc)).rstrip()}, sync=True)

    def _listen_first(self) -> None:
        """Refuse to start if the bus is not silent for ``listen_s`` before the first
        frame: every path that enables the motors comes through here."""
        seen = self.bus.listen(self.cfg.listen_s)
        if seen:
            raise BrachiaError(
                f"refusing to enable: {len(seen)} frame(s) from another node on the bus in "
                f"{self.cfg.listen_s * 1000:.0f} ms before deploy sent anything (first: "
                f"{seen[0]}); is another controller running? Nothing was sent")

    def _start_motors(self) -> None:
        """Clear command, enable, zero commands until every motor answered, pre-flight."""
        bus = self.bus
        self._stage = "pre-flight"
        self._doing = "the bus (clear command)"
        bus.clear()
        self._doing = "the bus (enable)"
        states = bus.enable()
        for _ in range(3):  # a frame lost at start-up is not yet a fault
            self._doing = "the bus (zero command)"
            states = bus.zero_command()
            if states.seen.all():
                break
        imu = self._read_imu()
        self._log_cycle("pre-flight", states, None, cycle=-1)
        self._doing = "pre-flight"
        self.preflight(states, imu)
        self._write({"event": "pre-flight passed", "t": self._t()})

    def _control(self) -> None:
        c, r, clock = self.cfg, self.robot, self.clock
        t0 = clock.now()
        states = self.bus.states
        hold = states.q.copy()
        next_cycle = t0
        policy_started = None
        last_auto = None
        zeros = np.zeros(len(r.joints))
        policy_ran: dict = {}  # this cycle's observation stamps and infer_ms, if it ran
        # the observation pairs the motors' replies with the IMU sample read as they came
        # in, so every field of it is from one instant, as in training (the HIL parity test)
        imu = self._read_imu()
        self._check_imu(imu, states)
        while True:
            cycle_start = clock.now()
            self._doing = "a test hook"
            if "before_cycle" in self.hooks:
                self.hooks["before_cycle"](self)
            self._doing = "the operator keys"
            self._check_keys_and_signals()
            t = cycle_start - t0
            ramp = min(1.0, t / c.soft_start_s) if c.soft_start_s > 0 else 1.0
            if ramp < 1.0:  # soft start: gains ramp up, the pose blends to the default
                self._stage = "soft start"
                self.q_target = hold + ramp * (r.default_pose - hold)
            else:
                self._stage = "policy"
                if policy_started is None:
                    policy_started = cycle_start
                    last_auto = cycle_start
                if c.phase_mode == "auto" and cycle_start - last_auto >= c.auto_period_s:
                    self.phase = 1 - self.phase
                    last_auto = cycle_start
                if c.duration_s is not None and cycle_start - policy_started >= c.duration_s:
                    self._write({"event": "duration reached", "t": self._t()})
                    return
                if self.cycle % c.decimation == 0:
                    policy_ran = self._observation_stamps(states, imu)
                    started = self._timer()
                    self.q_target = self._policy_targets(states, imu)
                    policy_ran["infer_ms"] = (self._timer() - started) * 1000
            self.gain_scale = ramp
            self.kp_cmd, self.kd_cmd = ramp * r.kp, ramp * r.kd
            target = np.clip(self.q_target, r.lower, r.upper)
            self._doing = "the bus (command)"
            sent_t = self._t()
            states = self.bus.command(target, zeros, self.kp_cmd, self.kd_cmd, zeros)
            imu = self._read_imu()
            self._check_imu(imu, states)
            elapsed = clock.now() - cycle_start
            self._log_cycle(self._stage, states, imu, cycle_ms=elapsed * 1000, sent_t=sent_t,
                            **policy_ran)
            policy_ran = {}
            self._doing = "the safety checks"
            self._check_round((target, self.kp_cmd, self.kd_cmd))
            if elapsed > c.overrun_s:
                raise SafetyFault("control-loop overrun",
                                  f"cycle {self.cycle} took {elapsed * 1000:.1f} ms "
                                  f"(limit {c.overrun_s * 1000:.0f} ms)")
            self.cycle += 1
            next_cycle += self.period
            if next_cycle < clock.now():
                next_cycle = clock.now()
            clock.sleep_until(next_cycle)

    def _warm_up(self) -> None:
        """Run the policy a few times before the motors are live: a TorchScript model's
        first calls are compiled and can take tens of ms (a loop overrun mid-flight)."""
        if self.policy is None:
            return

        self._doing = "the policy (warm-up)"
        for _ in range(5):
            self.policy.act(torch.zeros(1, ACTOR_DIM))

    # -------------------------------------------------------------- stopping
    def _shutdown(self) -> None:
        """Damping (after a stop), zero command, disable until confirmed; all logged."""
        r, bus = self.robot, self.bus
        n = len(r.joints)
        zeros = np.zeros(n)
        if self.fault is not None and self._stage != "setup":
            self._damp()
        self.cycle += 1
        self._stage = "zero"
        self.kp_cmd, self.kd_cmd, self.gain_scale = zeros, zeros, 0.0
        try:
            states = bus.zero_command()
            self._log_cycle("zero", states, None)
        except Exception as exc:  # noqa: BLE001 - the disable must still be sent
            self._write({"event": "zero command failed", "t": self._t(),
                         "error": f"{type(exc).__name__}: {exc}"})
        confirmed = np.zeros(n, dtype=bool)
        for attempt in range(1, self.cfg.disable_tries + 1):
            try:
                bus.disable(only=[int(i) for i in np.nonzero(~confirmed)[0]])
                confirmed |= bus.answered
                error = None
            except Exception as exc:  # noqa: BLE001 - retry, then report
                error = f"{type(exc).__name__}: {exc}"
            self._write({"event": "disable", "t": self._t(), "try": attempt,
                         "confirmed": [r.joint_names[i] for i in np.nonzero(confirmed)[0]],
                         "unconfirmed": [r.joint_names[i] for i in np.nonzero(~confirmed)[0]],
                         "error": error}, sync=True)
            if confirmed.all():
                break
        self.disable_confirmed = confirmed

    def _damp(self) -> None:
        """Damping mode: no stiffness, some damping, targets = measured pose, for
        ``damping_s``; every cycle logged, whatever the bus does."""
        r, clock = self.robot, self.clock
        n = len(r.joints)
        zeros = np.zeros(n)
        self.kp_cmd, self.kd_cmd, self.gain_scale = zeros, np.full(n, self.cfg.damping_kd), 0.0
        end = clock.now() + self.cfg.damping_s
        next_cycle = clock.now()
        errors = 0
        while clock.now() < end:
            self.cycle += 1
            self._stage = "damping"
            self.q_target = self.bus.states.q.copy()
            try:
                sent_t = self._t()
                states = self.bus.command(self.q_target, zeros, zeros, self.kd_cmd, zeros)
                self._log_cycle("damping", states, self._imu_reading, sent_t=sent_t)
            except Exception as exc:  # noqa: BLE001 - keep damping whatever the bus does
                errors += 1
                if errors <= 3:
                    self._write({"event": "damping command failed", "t": self._t(),
                                 "cycle": self.cycle, "error": f"{type(exc).__name__}: {exc}"})
            next_cycle = max(next_cycle + self.period, clock.now())
            clock.sleep_until(next_cycle)

    def _final_states(self) -> list[dict] | None:
        if self.bus is None or self.dry_run:
            return None
        s, r = self.bus.states, self.robot
        out = []
        for m in self.bus.motors:
            i = m.index
            out.append({
                "joint": r.joint_names[i], "can_id": m.can_id,
                "disable_confirmed": None if self.disable_confirmed is None
                else bool(self.disable_confirmed[i]),
                "seen": bool(s.seen[i]), "q": float(s.q[i]), "qd": float(s.qd[i]),
                "tau": float(s.tau[i]), "temperature": float(s.temperature[i]),
                "error": int(s.error[i]),
                "last_reply_t": None if np.isnan(s.stamp[i]) else float(s.stamp[i] - self._t0),
            })
        return out

    def _dry_run(self) -> None:
        """Everything but the motors: read the IMU, run the policy on a still robot at
        the default pose, log what would be commanded; nothing is sent."""
        from brachia_cli.deploy.bus import MotorStates

        r = self.robot
        n = len(r.joints)
        states = MotorStates(r.default_pose.copy(), np.zeros(n), np.zeros(n),
                             np.full(n, 30.0), np.zeros(n, dtype=int), np.zeros(n),
                             np.ones(n, dtype=bool))
        self._stage = "dry run"
        for _ in range(self.cfg.decimation * 10):
            self._check_keys_and_signals()
            imu = self._read_imu()
            self._check_imu(imu, states)
            self.q_target = self._policy_targets(states, imu)
            self._log_cycle("dry run", states, imu)
            self.cycle += 1
            self.clock.sleep(self.period)


def _rot(q) -> np.ndarray:
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
