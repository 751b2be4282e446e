"""The safety envelope: the rules that say whether the robot is still brachiating safely,
defined once, in the robot's ``envelope.yaml``, and read by eval (would deploy stop this
trial, when, by which rule), training (:mod:`brachia_cli.builtin.terminations`) and deploy
(:mod:`brachia_cli.deploy.safety`).

Every rule reads only what the real robot has: the torso IMU (angular rate, specific
force, orientation) and the motors' encoders (q, q-dot). ``support_lost`` needs the hooks'
world heights, which nothing on the robot measures: :class:`HookHeightEstimate` estimates
them from the IMU and forward kinematics (the torso's vertical velocity integrated from
the accelerometer, pulled towards what the slower hook's kinematics says it is if that hook
holds its bar), and eval and deploy both apply the rule to that estimate. ``free_fall``
reads the accelerometer in both: eval passes the simulator's torso acceleration, deploy the
IMU's. Each rule in the file states its threshold, unit, source and the fault it catches;
a rule without a source or with a threshold that is not a positive number is a one-line
error naming the file and the rule.

:class:`EnvelopeMonitor` evaluates the rules on a batch, one call per sample, at any rate:
arrays are ``(N, ...)``, ``N`` robots (eval's trials). Deploy applies the same thresholds
through :func:`brachia_cli.deploy.safety.check_imu`, its reply check, its free-fall check
(:func:`low_pass_specific_force`, the function the monitor uses) and its support check
(:class:`HookHeightEstimate` and :class:`SupportLostWindow`, the monitor's own).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from brachia_cli.errors import BrachiaError, read_yaml

GRAVITY = 9.81  # m/s^2

#: the rules a file must define, in the order eval reports them
RULES = ("support_lost", "free_fall", "angular_rate", "joint_speed", "joint_position")

#: the IMU's ranges a reading must lie in (``imu_range`` in the file)
IMU_RANGES = ("gyro", "accel", "quat_norm_error")


@dataclass(frozen=True)
class Rule:
    name: str
    threshold: float
    unit: str
    source: str
    fault: str
    window_s: float = 0.0  # the rule's time window or filter constant, where it has one
    #: support_lost only: the time constant that pulls :class:`HookHeightEstimate`'s
    #: integrated torso velocity towards the supporting hook's kinematics
    estimator_tau_s: float = 0.0


@dataclass(frozen=True)
class Envelope:
    path: Path
    rules: dict[str, Rule]
    imu_range: dict[str, float]

    def __getitem__(self, name: str) -> Rule:
        return self.rules[name]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.rules)


def envelope_path(robot=None) -> Path:
    """The robot's ``envelope.yaml``, beside its URDF (the default robot's if None)."""
    if robot is None:
        from brachia_cli import DEFAULT_ROBOT

        return Path(DEFAULT_ROBOT).parent / "envelope.yaml"
    return Path(robot.urdf_path).parent / "envelope.yaml"


def _positive(path: Path, where: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value <= 0:
        raise BrachiaError(f"{path}: {where}: threshold must be a positive number, "
                           f"got {value!r}")
    return float(value)


def load_envelope(path: str | Path | None = None) -> Envelope:
    """The envelope in ``path`` (default: the default robot's), checked."""
    path = Path(path) if path is not None else envelope_path()
    data = read_yaml(path, "envelope file")
    if not isinstance(data, dict) or data.get("format") != "brachia-envelope":
        raise BrachiaError(f"{path}: not a brachia envelope file "
                           "(expected 'format: brachia-envelope')")
    raw = data.get("rules")
    if not isinstance(raw, dict):
        raise BrachiaError(f"{path}: 'rules' must be a mapping of rule name to rule")
    unknown = sorted(set(raw) - set(RULES))
    missing = [r for r in RULES if r not in raw]
    if unknown or missing:
        raise BrachiaError(f"{path}: rules must be {', '.join(RULES)}"
                           + (f"; unknown: {', '.join(unknown)}" if unknown else "")
                           + (f"; missing: {', '.join(missing)}" if missing else ""))
    rules = {}
    for name in RULES:
        spec = raw[name]
        if not isinstance(spec, dict):
            raise BrachiaError(f"{path}: rule {name!r}: must be a mapping")
        for key in ("source", "fault", "unit"):
            if not isinstance(spec.get(key), str) or not spec[key].strip():
                raise BrachiaError(f"{path}: rule {name!r}: needs a {key!r} (text)")
        allowed = {"threshold", "unit", "source", "fault", "window_s"}
        if name == "support_lost":
            allowed.add("estimator_tau_s")
        extra = sorted(set(spec) - allowed)
        if extra:
            raise BrachiaError(f"{path}: rule {name!r}: unknown field(s) {', '.join(extra)}")
        window = spec.get("window_s", 0.0)
        if name in ("free_fall", "support_lost"):
            window = _positive(path, f"rule {name!r} window_s", window)
        tau = 0.0
        if name == "support_lost":
            tau = _positive(path, f"rule {name!r} estimator_tau_s", spec.get("estimator_tau_s"))
        rules[name] = Rule(name, _positive(path, f"rule {name!r}", spec.get("threshold")),
                           spec["unit"].strip(), spec["source"].strip(),
                           spec["fault"].strip(), float(window), tau)
    ranges = data.get("imu_range")
    if not isinstance(ranges, dict) or sorted(ranges) != sorted(IMU_RANGES):
        raise BrachiaError(f"{path}: 'imu_range' must give {', '.join(IMU_RANGES)}")
    imu_range = {k: _positive(path, f"imu_range {k!r}", ranges[k]) for k in IMU_RANGES}
    return Envelope(path, rules, imu_range)


def low_pass_specific_force(force, accel, dt: float, rule: Rule):
    """One step of the ``free_fall`` rule's first-order low-pass (time constant
    ``rule.window_s``) of the specific force's magnitude: the filtered value after a sample
    ``accel`` (..., 3) m/s^2 taken ``dt`` s after the last one, from ``force`` (...). Start
    it at :data:`GRAVITY` (a robot at rest reads g): from 0 it would fire at once."""
    a = min(1.0, max(0.0, dt) / rule.window_s)
    return force + a * (np.linalg.norm(np.asarray(accel, dtype=float), axis=-1) - force)


def is_free_fall(force, rule: Rule):
    """The ``free_fall`` rule on the filtered specific force (:func:`low_pass_specific_force`)."""
    return force < rule.threshold


class HookHeightEstimate:
    """The hooks' world heights (up to one constant), from what the robot measures: the
    IMU's orientation and specific force, and the hooks' positions in the torso frame from
    forward kinematics on the encoders. One :meth:`update` per sample, ``n`` robots.

    Nothing on the robot measures the torso's height, so the torso's vertical velocity
    ``v`` is integrated from the accelerometer: ``a_z = (R f)_z - g``. Integration alone
    drifts (the start's velocity, a bias), so each sample pulls ``v`` towards the velocity
    the kinematics give if the hook that moves least holds its bar (that hook's world speed
    towards zero), with time constant ``tau``: a hanging or swinging robot always has a
    hook on a bar, and that hook's world speed is near zero. In a fall no hook holds: the
    accelerometer says the torso falls while the kinematics say no hook is fixed, and the
    slower hook's estimated speed falls towards ``-g tau`` (``-g t`` for ``t << tau``).

    Each hook's height is the torso's (integrated ``v``) plus ``(R r_h)_z``, its height
    above the torso. The ``support_lost`` rule (:class:`SupportLostWindow`) reads them."""

    def __init__(self, n: int, tau: float):
        if not tau > 0:
            raise ValueError(f"HookHeightEstimate: tau must be positive, got {tau!r}")
        from brachia_cli.robot.rotations import quat_to_rot  # the robot package is heavy

        self._rotation = quat_to_rot
        self.tau = float(tau)
        self.v = np.zeros(n)  # (N,) the torso's estimated vertical velocity, m/s
        self.z = np.zeros(n)  # (N,) the torso's estimated height change since the start, m
        self.rel_z: np.ndarray | None = None  # (N, 2) the hooks' heights above the torso
        self.a_z: np.ndarray | None = None  # (N,) the last sample's vertical acceleration

    def update(self, dt: float, quat, accel, hooks_torso) -> np.ndarray:
        """The (N, 2) hook heights after a sample taken ``dt`` s after the last one:
        ``quat`` (N, 4) w-x-y-z the torso's orientation, ``accel`` (N, 3) the specific force
        in the torso frame (m/s^2; +g upward at rest), ``hooks_torso`` (N, 2, 3) the hooks'
        points in the torso frame (m)."""
        R = self._rotation(np.asarray(quat, dtype=float))  # (N, 3, 3)
        rel_z = np.einsum("nj,nhj->nh", R[:, 2, :], np.asarray(hooks_torso, dtype=float))
        a_z = np.einsum("nj,nj->n", R[:, 2, :], np.asarray(accel, dtype=float)) - GRAVITY
        if self.rel_z is None or dt <= 0:
            self.rel_z, self.a_z = rel_z, a_z
            return self.z[:, None] + rel_z
        # the trapezoid over the interval, as the finite difference of rel_z spans it
        self.v = self.v + 0.5 * (self.a_z + a_z) * dt
        self.a_z = a_z
        hook_v = self.v[:, None] + (rel_z - self.rel_z) / dt  # (N, 2) each hook's speed
        slower = np.take_along_axis(hook_v, np.abs(hook_v).argmin(axis=1)[:, None], 1)[:, 0]
        self.v = self.v - min(1.0, dt / self.tau) * slower
        self.z = self.z + self.v * dt
        self.rel_z = rel_z
        return self.z[:, None] + rel_z


class SupportLostWindow:
    """The ``support_lost`` rule on a stream of hook heights: both hooks lower than
    ``window_s`` ago by more than the threshold (neither holds a bar: a swing moves the
    support hook a few cm about its bar). Samples are stamped, so any rate works."""

    def __init__(self, rule: Rule):
        self.rule = rule
        self.samples: list[tuple[float, np.ndarray]] = []  # (t, (N, 2) heights), oldest first
        self.drop: np.ndarray | None = None  # (N,) the last sample's drop of the higher hook

    def update(self, t: float, hook_z) -> np.ndarray:
        """Feed the heights at time ``t`` (s); the (N,) bool: the rule broken now."""
        self.samples.append((float(t), np.asarray(hook_z, dtype=float)))
        # keep the newest sample at least window_s old, and everything after it
        while len(self.samples) > 1 and self.samples[1][0] <= t - self.rule.window_s + 1e-9:
            self.samples.pop(0)
        self.drop = (self.samples[0][1] - self.samples[-1][1]).min(axis=-1)
        return self.drop > self.rule.threshold


class EnvelopeMonitor:
    """The envelope's rules on ``n`` robots, one :meth:`update` per sample.

    ``velocity_limit`` (J,) rad/s and ``lower``/``upper`` (J,) rad are the robot files'
    motor speed and joint limits."""

    def __init__(self, envelope: Envelope, n: int, velocity_limit, lower, upper):
        self.env = envelope
        self.velocity_limit = np.asarray(velocity_limit, dtype=float)
        self.lower, self.upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        self.force = np.full(n, GRAVITY)  # the low-passed specific force, m/s^2
        sl = envelope["support_lost"]
        self.hooks = HookHeightEstimate(n, sl.estimator_tau_s)
        self.support = SupportLostWindow(sl)
        self.t = 0.0  # s since the first sample

    def update(self, dt: float, quat, ang_vel, q, qd, accel=None, hooks_torso=None,
               hook_z=None) -> dict[str, np.ndarray]:
        """Each rule's (N,) bool: broken at this sample. ``quat`` (N, 4) w-x-y-z,
        ``ang_vel`` (N, 3) rad/s, ``accel`` (N, 3) the accelerometer's specific force
        (m/s^2), both in the torso frame; ``q``/``qd`` (N, J); ``hooks_torso`` (N, 2, 3)
        the hooks' points in the torso frame (forward kinematics). ``support_lost`` reads
        :class:`HookHeightEstimate`'s heights from ``accel`` and ``hooks_torso``, as deploy
        does; ``hook_z`` (N, 2), the hooks' true heights (a simulator's), replaces that
        estimate for analysis. Without ``accel`` the free-fall rule cannot fire; without
        ``hooks_torso`` or ``accel`` (and no ``hook_z``) the support rule cannot."""
        e = self.env
        quat = np.asarray(quat, dtype=float)
        self.t += dt
        out = {}
        if hook_z is None and hooks_torso is not None and accel is not None:
            hook_z = self.hooks.update(dt, quat, accel, hooks_torso)
        if hook_z is None:
            out["support_lost"] = np.zeros(len(quat), dtype=bool)
        else:
            out["support_lost"] = self.support.update(self.t, hook_z)
        ff = e["free_fall"]
        if accel is None:
            out["free_fall"] = np.zeros(len(quat), dtype=bool)
        else:
            self.force = low_pass_specific_force(self.force, accel, dt, ff)
            out["free_fall"] = is_free_fall(self.force, ff)
        out["angular_rate"] = np.linalg.norm(ang_vel, axis=-1) > e["angular_rate"].threshold
        speed = np.abs(np.asarray(qd, dtype=float)) / self.velocity_limit
        out["joint_speed"] = (speed > e["joint_speed"].threshold).any(axis=-1)
        q = np.asarray(q, dtype=float)
        margin = e["joint_position"].threshold
        out["joint_position"] = ((q < self.lower - margin) | (q > self.upper + margin)).any(-1)
        return out


def check_imu_values(envelope: Envelope, quat, ang_vel, accel=None) -> str | None:
    """Why one IMU reading cannot be trusted (non-finite, out of the sensor's range, a
    quaternion far from unit norm), or None."""
    r = envelope.imu_range
    quat, ang_vel = np.asarray(quat, dtype=float), np.asarray(ang_vel, dtype=float)
    parts = [("quaternion", quat), ("angular rate", ang_vel)]
    if accel is not None:
        parts.append(("acceleration", np.asarray(accel, dtype=float)))
    for what, value in parts:
        if not np.isfinite(value).all():
            return f"{what} not finite ({np.array2string(value, precision=3)})"
    norm = float(np.linalg.norm(quat))
    if abs(norm - 1.0) > r["quat_norm_error"]:
        return f"quaternion norm {norm:.3f} (1 within {r['quat_norm_error']})"
    rate = float(np.abs(ang_vel).max())
    if rate > r["gyro"]:
        return f"angular rate {rate:.1f} rad/s beyond the gyro's range {r['gyro']}"
    if accel is not None:
        acc = float(np.abs(np.asarray(accel, dtype=float)).max())
        if acc > r["accel"]:
            return f"acceleration {acc:.1f} m/s^2 beyond the sensor's range {r['accel']}"
    return None


__all__ = ["Envelope", "EnvelopeMonitor", "HookHeightEstimate", "Rule", "RULES",
           "SupportLostWindow", "load_envelope", "envelope_path", "check_imu_values",
           "low_pass_specific_force", "is_free_fall"]
