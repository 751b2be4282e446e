"""What a deploy did, read back from its log (``brachia deploy --log FILE``): the reaching
phases commanded and completed, the safety stop if one fired, and the fastest joint
against its velocity limit.

A deploy log records commanded phases, not grasps. A phase counts as completed when its
reaching hook ends it (the phase flips, or the run ends) within ``radius_m`` of the next
bar's axis; the paper table and ``brachia deploy`` pass the evaluation's attempt radius,
8 cm. Phases count in order, up to the first that is not completed. As on the paper's
hardware, the hooks are placed from the IMU and the joint angles by forward kinematics:
the support hook stays where it hangs, the first one on bar 0; when the phase flips, the
new support hook becomes the anchor where it is at that moment.
"""

from __future__ import annotations

import gzip
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from brachia_cli.errors import BrachiaError
from brachia_cli.robot.kinematics import link_frames
from brachia_cli.robot.rotations import quat_to_rot


def read_records(path: str | Path) -> list[dict]:
    """Every record of a deploy log (``.jsonl``, or ``.jsonl.gz``), in order."""
    path = Path(path)
    opener = gzip.open if path.suffix == ".gz" else open
    try:
        with opener(path, "rt") as f:
            lines = f.read().splitlines()
    except OSError as exc:
        raise BrachiaError(f"{path}: cannot read deploy log: {exc.strerror or exc}") from exc
    records = []
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError as exc:
            raise BrachiaError(f"{path} line {n}: not a deploy log record ({exc.msg})") from exc
    if not records or not records[0].get("header"):
        raise BrachiaError(f"{path}: not a brachia deploy log (no header line)")
    return records


def control_cycles(records: list[dict], stage: str | None = None) -> list[dict]:
    """The logged motor cycles (of one stage: "policy", "soft start", ...)."""
    return [r for r in records if "q" in r and "stage" in r
            and (stage is None or r["stage"] == stage)]


@dataclass(frozen=True)
class PhaseCount:
    commanded: int  # reaching phases under policy control (at most one per next bar)
    completed: int  # in order, up to the first not completed
    end_distance_m: tuple[float, ...]  # each phase's reaching hook to its next bar's axis
    radius_m: float  # a phase ending within this counts as completed


def count_phases(records: list[dict], robot, bars, radius_m: float,
                 phases: int | None = None) -> PhaseCount:
    """The reaching phases of a deploy on a course of ``bars``, the first support hook on
    bars[0]; ``phases`` caps the count (default: one per bar after the first)."""
    phases = len(bars) - 1 if phases is None else phases
    origin = np.asarray(bars[0].center, dtype=float)
    anchor, support, torso = origin, None, origin
    ends: list[np.ndarray] = []  # the reaching hook where each policy phase last was
    reaching_before = None
    for c in records:
        if "q" not in c or c.get("imu_quat") is None:
            continue
        R = quat_to_rot(np.asarray(c["imu_quat"]))
        frames = link_frames(robot, np.asarray(c["q"]))
        # each hook relative to the torso, in world axes
        hooks = [R @ (frames[h.link] @ np.append(h.arc_centre, 1.0))[:3] for h in robot.hooks]
        reaching = int(c["phase"])
        side = 1 - reaching
        if support is not None and side != support:  # the new support hook is the anchor
            anchor = torso + hooks[side]
        support = side
        torso = anchor - hooks[side]
        if c.get("stage") != "policy":
            continue
        hook = torso + hooks[reaching]
        if reaching == reaching_before:
            ends[-1] = hook
        else:  # a new phase
            ends.append(hook)
            reaching_before = reaching
    distances = []
    for k, hook in enumerate(ends[:phases]):
        bar = bars[min(k + 1, len(bars) - 1)]
        rel = hook - np.asarray(bar.center)
        axis = np.asarray(bar.axis)
        distances.append(float(np.linalg.norm(rel - (rel @ axis) * axis)))
    completed = next((k for k, d in enumerate(distances) if d >= radius_m), len(distances))
    return PhaseCount(len(distances), completed, tuple(distances), radius_m)


@dataclass(frozen=True)
class FastestJoint:
    joint: str
    speed: float  # rad/s, the largest |qd| it replied under policy control
    limit: float  # rad/s, the velocity rule's threshold for it

    @property
    def fraction(self) -> float:
        return self.speed / self.limit


def fastest_joint(records: list[dict], robot) -> FastestJoint | None:
    """The joint that came closest to its velocity limit under policy control."""
    cycles = control_cycles(records, "policy")
    if not cycles:
        return None
    ratio = records[0].get("config", {}).get("velocity_ratio", 1.0)
    limit = ratio * robot.velocity_limit
    peak = np.abs(np.array([c["qd"] for c in cycles])).max(axis=0)  # (joints,)
    i = int(np.argmax(peak / limit))
    return FastestJoint(robot.joint_names[i], float(peak[i]), float(limit[i]))


@dataclass(frozen=True)
class DeploySummary:
    outcome: str  # "finished", "safety stop", "operator stop", "internal error"
    policy_start_t: float | None  # s since the log began; None if policy control never began
    policy_s: float  # seconds under policy control (holding the pose, without a policy)
    safety_rule: str | None  # the rule that stopped the run, if one did
    safety_detail: str | None
    safety_t: float | None  # s since the log began
    fastest: FastestJoint | None
    phases: PhaseCount | None  # with a course

    def as_dict(self) -> dict:
        """The summary as JSON (the paper table's HIL record)."""
        ph = self.phases
        return {"phases_commanded": None if ph is None else ph.commanded,
                "phases_completed": None if ph is None else ph.completed,
                "phase_end_distance_m": None if ph is None else list(ph.end_distance_m),
                "radius_m": None if ph is None else ph.radius_m,
                "policy_start_t": self.policy_start_t, "policy_s": self.policy_s,
                "outcome": self.outcome,
                "safety": None if self.safety_rule is None
                else f"{self.safety_rule}: {self.safety_detail}",
                "safety_t": self.safety_t,
                "fastest_joint": None if self.fastest is None else
                {"joint": self.fastest.joint, "speed": self.fastest.speed,
                 "limit": self.fastest.limit}}

    def lines(self) -> list[str]:
        """A few lines for the end of a deploy, each short enough for 80 columns."""
        out = []
        if self.phases is not None:
            ph = self.phases
            out.append(f"phases completed: {ph.completed} of {ph.commanded} commanded "
                       f"(ending within {ph.radius_m * 100:g} cm of the next bar)")
            if ph.end_distance_m:
                ends = ", ".join(f"{d * 100:.1f}" for d in ph.end_distance_m)
                out.append(f"reaching hook at each phase's end: {ends} cm from the next bar")
        if self.safety_rule is None:
            out.append(f"safety stop: none in {self.policy_s:.1f} s of policy control")
        else:
            into = "" if self.policy_start_t is None else \
                f" ({self.safety_t - self.policy_start_t:.2f} s into policy control)"
            out.append(f"safety stop: {self.safety_rule} at t = {self.safety_t:.2f} s{into}")
        if self.fastest is not None:
            f = self.fastest
            out.append(f"fastest joint: {f.joint} {f.speed:.1f} rad/s, {f.fraction:.0%} of "
                       f"its {f.limit:g} rad/s limit")
        return out


def summarize(records: list[dict], robot, bars=None, radius_m: float | None = None,
              phases: int | None = None) -> DeploySummary:
    """A deploy log's summary; with ``bars`` (the HIL's course) and ``radius_m``, the
    reaching phases too (:func:`count_phases`)."""
    if bars is not None and radius_m is None:
        raise ValueError("counting phases needs radius_m (the evaluation's ATTEMPT_RADIUS)")
    events = [r for r in records if "event" in r]
    safety = next((e for e in events if e["event"] == "safety"), None)
    stopped = next((e for e in events if e["event"] == "stopped"), None)
    policy_t = [c["t"] for c in control_cycles(records, "policy")]
    return DeploySummary(
        outcome=(stopped or {}).get("outcome", "finished"),
        policy_start_t=policy_t[0] if policy_t else None,
        policy_s=(policy_t[-1] - policy_t[0]) if policy_t else 0.0,
        safety_rule=None if safety is None else safety["rule"],
        safety_detail=None if safety is None else safety["detail"],
        safety_t=None if safety is None else safety["t"],
        fastest=fastest_joint(records, robot),
        phases=None if bars is None else count_phases(records, robot, bars, radius_m, phases))
