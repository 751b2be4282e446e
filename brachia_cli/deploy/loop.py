"""The deploy loop: the policy at 50 Hz, MIT commands at 200 Hz, every safety rule.

Order of events (docs/deploy.md): confirmation -> enable (zero gains) -> pre-flight
(every motor answers, temperatures 0-70 degC, positions inside the limits, pose near
the hanging pose, a fresh IMU) -> soft start (gains ramp over >= 3 s toward the default
pose) -> policy control. Any rule that fires -> damping mode (kp 0, kd > 0) for a
moment, then disable. Ctrl-C, SIGTERM and the e-stop key are rules too. On every exit
path the motors get a zero command, then disable. Every cycle is logged.
"""

from __future__ import annotations

import json
import math
import queue
import signal
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from brachia_cli.task.observations import actor_observation


@dataclass(frozen=True)
class DeployConfig:
    motor_hz: float = 200.0
    decimation: int = 4  # motor cycles per policy step (50 Hz policy)
    soft_start_s: float = 3.0
    damping_kd: float = 1.0
    damping_s: float = 0.5
    temperature_min_c: float = 0.0
    temperature_max_c: float = 70.0
    pose_tolerance: float = 0.6  # rad, pre-flight: |q - default pose|
    limit_margin: float = 0.02  # rad, pre-flight: inside the joint limits by this
    velocity_ratio: float = 1.0  # fault above ratio * motor speed limit
    torque_ratio: float = 1.0  # fault above ratio * motor torque limit (measured)
    imu_timeout_s: float = 0.1
    max_tilt_deg: float = 75.0
    max_missing_replies: int = 3  # consecutive cycles without a reply from one motor
    max_bus_errors: int = 3  # in one cycle
    overrun_s: float = 0.025  # a motor cycle (5 ms) that takes longer than this
    action_limit: float = 5.0  # |action| beyond this is out of range
    phase_mode: str = "key"  # "key": the operator; "auto": alternate every auto_period_s
    auto_period_s: float = 2.5
    duration_s: float | None = None  # stop (normally) after this long under the policy


class SafetyFault(Exception):
    """A safety rule fired; ``rule`` names it (for the log and the exit message)."""

    def __init__(self, rule: str, detail: str = ""):
        super().__init__(f"{rule}: {detail}" if detail else rule)
        self.rule = rule
        self.detail = detail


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
                 dry_run: bool = False, hooks=None):
        self.robot, self.policy, self.bus, self.imu = robot, policy, bus, imu
        self.cfg = cfg or DeployConfig()
        self.keys = keys or KeySource()
        self.dry_run = dry_run
        self.hooks = hooks or {}  # test hooks: "before_cycle"(loop), "policy"(obs)->act
        self.log_path = Path(log_path) if log_path else None
        self._log = None
        self.phase = 1  # the paper's hardware run starts with the right hand
        self.cycle = 0
        self.fault: SafetyFault | None = None
        self.stop_reason = "finished"
        self._signal: str | None = None
        self.q_target = robot.default_pose.copy()
        self.action_scale = policy.action_scale if policy is not None else 0.5
        self.period = 1.0 / self.cfg.motor_hz
        self.gain_scale = 0.0

    # ------------------------------------------------------------------ logging
    def _write(self, record: dict) -> None:
        if self._log is not None:
            self._log.write(json.dumps(record) + "\n")

    def _log_cycle(self, stage: str, states, imu, t: float, kp_scale: float) -> None:
        if self._log is None:
            return
        self._write({
            "t": t, "cycle": self.cycle, "stage": stage, "phase": self.phase,
            "q": states.q.tolist(), "qd": states.qd.tolist(), "tau": states.tau.tolist(),
            "temperature": states.temperature.tolist(), "q_target": self.q_target.tolist(),
            "gain_scale": kp_scale,
            "imu_quat": None if imu is None else imu.quat.tolist(),
            "imu_ang_vel": None if imu is None else imu.ang_vel.tolist(),
            "missing": self.bus.stats.missing.tolist(),
        })

    # -------------------------------------------------------------------- rules
    def _check_bus(self) -> None:
        st = self.bus.stats
        if st.bus_errors >= self.cfg.max_bus_errors:
            raise SafetyFault("bus errors", f"{st.bus_errors} in one cycle ({st.last_error})")
        if st.wrong_id:
            raise SafetyFault("wrong-id reply", f"{st.wrong_id} reply(ies) from an unexpected id")
        worst = int(st.missing.argmax())
        if st.missing[worst] >= self.cfg.max_missing_replies:
            raise SafetyFault("missing replies",
                              f"{self.robot.joint_names[worst]} silent for "
                              f"{st.missing[worst]} cycles")

    def _check_motors(self, states) -> None:
        c, r = self.cfg, self.robot
        hot = np.nonzero((states.temperature > c.temperature_max_c)
                         | (states.temperature < c.temperature_min_c))[0]
        if len(hot):
            i = int(hot[0])
            raise SafetyFault("motor temperature",
                              f"{r.joint_names[i]} at {states.temperature[i]:.0f} degC "
                              f"(allowed {c.temperature_min_c:.0f}-{c.temperature_max_c:.0f})")
        fast = np.nonzero(np.abs(states.qd) > c.velocity_ratio * r.velocity_limit)[0]
        if len(fast):
            i = int(fast[0])
            raise SafetyFault("velocity limit", f"{r.joint_names[i]} at {states.qd[i]:.1f} "
                              f"rad/s (limit {r.velocity_limit[i]:.0f})")
        strong = np.nonzero(np.abs(states.tau) > c.torque_ratio * r.torque_limit + 1e-6)[0]
        if len(strong):
            i = int(strong[0])
            raise SafetyFault("torque limit", f"{r.joint_names[i]} at {states.tau[i]:.1f} N m "
                              f"(limit {r.torque_limit[i]:.0f})")

    def _check_imu(self, imu) -> None:
        now = time.monotonic()
        if imu is None or now - imu.stamp > self.cfg.imu_timeout_s:
            age = "no sample" if imu is None else f"{now - imu.stamp:.3f} s old"
            raise SafetyFault("IMU stale or missing", f"{age} (limit {self.cfg.imu_timeout_s} s)")
        w, x, y, z = imu.quat
        up_z = 1 - 2 * (x * x + y * y)  # torso z axis, world z component
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, up_z))))
        if tilt > self.cfg.max_tilt_deg:
            raise SafetyFault("excessive tilt", f"torso {tilt:.0f} deg from upright "
                              f"(limit {self.cfg.max_tilt_deg:.0f})")

    def _check_keys_and_signals(self) -> None:
        if self._signal:
            raise SafetyFault(self._signal, "operator stop")
        for key in self.keys.poll():
            if key in ("e", "q", "\x1b"):
                raise SafetyFault("e-stop key", repr(key))
            if key == "l":
                self.phase = 0
            elif key == "r":
                self.phase = 1
            elif key == " ":
                self.phase = 1 - self.phase

    def preflight(self, states, imu) -> None:
        """Every motor answers, temperatures, positions inside limits, hanging pose."""
        r, c = self.robot, self.cfg
        if not states.seen.all():
            silent = [r.joint_names[i] for i in np.nonzero(~states.seen)[0]]
            raise SafetyFault("pre-flight: motors not answering", ", ".join(silent))
        self._check_motors(states)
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
        self._check_imu(imu)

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
        target = self.robot.default_pose + self.action_scale * action
        # per-cycle clamp to the joint limits
        return np.clip(target, self.robot.lower, self.robot.upper)

    # ------------------------------------------------------------------- run
    def run(self) -> int:
        """0: stopped normally; 1: a safety rule fired (``self.fault`` says which)."""
        c, r = self.cfg, self.robot
        previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

        def on_signal(signum, frame):
            self._signal = "Ctrl-C" if signum == signal.SIGINT else "SIGTERM"

        for s in previous:
            signal.signal(s, on_signal)
        if self.log_path is not None:
            self.log_path.parent.mkdir(parents=True, exist_ok=True)
            self._log = self.log_path.open("w")
            self._write({"header": True, "joint_names": list(r.joint_names),
                         "config": asdict(c), "dry_run": self.dry_run,
                         "energy_reference": r.energy_reference,
                         "torso_mass": r.torso_mass})
        start = time.monotonic()
        try:
            if self.dry_run:
                self._dry_run()
                return 0
            self._warm_up()
            states = self.bus.enable()
            for _ in range(3):  # a frame lost at start-up is not yet a fault
                states = self.bus.zero_command()
                if states.seen.all():
                    break
            self.preflight(states, self.imu.read())
            self._write({"event": "pre-flight passed", "t": time.monotonic() - start})
            self._control(start)
            return 0
        except SafetyFault as fault:
            self.fault = fault
            self.stop_reason = fault.rule
            self._write({"event": "safety", "rule": fault.rule, "detail": fault.detail,
                         "t": time.monotonic() - start, "cycle": self.cycle})
            if not self.dry_run:
                self._damp()
            return 1
        finally:
            if not self.dry_run:
                try:
                    self.bus.zero_command()
                finally:
                    self.bus.disable()
                    self._write({"event": "zero command, disabled",
                                 "t": time.monotonic() - start})
            for s, h in previous.items():
                signal.signal(s, h)
            if self._log is not None:
                self._log.close()
                self._log = None

    def _control(self, start: float) -> None:
        c, r = self.cfg, self.robot
        t0 = time.monotonic()
        states = self.bus.states
        hold = states.q.copy()
        next_cycle = time.monotonic()
        policy_started = None
        last_auto = None
        while True:
            cycle_start = time.monotonic()
            if "before_cycle" in self.hooks:
                self.hooks["before_cycle"](self)
            self._check_keys_and_signals()
            imu = self.imu.read()
            self._check_imu(imu)
            t = cycle_start - t0
            ramp = min(1.0, t / c.soft_start_s) if c.soft_start_s > 0 else 1.0
            if ramp < 1.0:  # soft start: gains ramp up, the pose blends to the default
                stage = "soft start"
                self.q_target = hold + ramp * (r.default_pose - hold)
            else:
                stage = "policy"
                if policy_started is None:
                    policy_started = cycle_start
                    last_auto = cycle_start
                if c.phase_mode == "auto" and cycle_start - last_auto >= c.auto_period_s:
                    self.phase = 1 - self.phase
                    last_auto = cycle_start
                if self.cycle % c.decimation == 0:
                    self.q_target = self._policy_targets(states, imu)
                if c.duration_s is not None and cycle_start - policy_started >= c.duration_s:
                    self._write({"event": "duration reached", "t": cycle_start - start})
                    return
            self.gain_scale = ramp
            zeros = np.zeros(len(r.joints))
            target = np.clip(self.q_target, r.lower, r.upper)
            states = self.bus.command(target, zeros, ramp * r.kp, ramp * r.kd, zeros)
            self._check_bus()
            self._check_motors(states)
            self._log_cycle(stage, states, imu, cycle_start - start, ramp)
            self.cycle += 1
            elapsed = time.monotonic() - cycle_start
            if elapsed > c.overrun_s:
                raise SafetyFault("control-loop overrun",
                                  f"cycle {self.cycle} took {elapsed * 1000:.1f} ms "
                                  f"(limit {c.overrun_s * 1000:.0f} ms)")
            next_cycle += self.period
            sleep = next_cycle - time.monotonic()
            if sleep > 0:
                time.sleep(sleep)
            else:
                next_cycle = time.monotonic()

    def _warm_up(self) -> None:
        """Run the policy a few times before the motors are live: a TorchScript model's
        first calls are compiled and can take tens of ms (a loop overrun mid-flight)."""
        if self.policy is None:
            return
        from brachia_cli.task.observations import ACTOR_DIM

        for _ in range(5):
            self.policy.act(torch.zeros(1, ACTOR_DIM))

    def _damp(self) -> None:
        """Damping mode: no stiffness, some damping, for ``damping_s``."""
        r = self.robot
        zeros = np.zeros(len(r.joints))
        kd = np.full(len(r.joints), self.cfg.damping_kd)
        end = time.monotonic() + self.cfg.damping_s
        while time.monotonic() < end:
            try:
                self.bus.command(self.bus.states.q.copy(), zeros, zeros, kd, zeros)
            except Exception:  # noqa: BLE001 - keep damping whatever the bus does
                pass
            time.sleep(self.period)

    def _dry_run(self) -> None:
        """Everything but the motors: read the IMU, run the policy on a still robot at
        the default pose, log what would be commanded; nothing is sent."""
        from brachia_cli.deploy.bus import MotorStates

        r = self.robot
        n = len(r.joints)
        states = MotorStates(r.default_pose.copy(), np.zeros(n), np.zeros(n),
                             np.full(n, 30.0), np.zeros(n, dtype=int), np.zeros(n),
                             np.ones(n, dtype=bool))
        for _ in range(self.cfg.decimation * 10):
            self._check_keys_and_signals()
            imu = self.imu.read()
            self._check_imu(imu)
            self.q_target = self._policy_targets(states, imu)
            self._log_cycle("dry run", states, imu, self.cycle * self.period, 0.0)
            self.cycle += 1
            time.sleep(self.period)


def _rot(q) -> np.ndarray:
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
