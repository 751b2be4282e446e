"""Forward kinematics of the arms and the closed-form hanging-pose solver."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brachia_cli.errors import BrachiaError
from brachia_cli.robot.rotations import quat_to_rot  # (w, x, y, z) -> matrix


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) rotation about a unit axis."""
    x, y, z = axis / np.linalg.norm(axis)
    c, s = math.cos(angle), math.sin(angle)
    C = 1.0 - c
    return np.array(
        [
            [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
        ]
    )


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """(4,) unit quaternion, (w, x, y, z) order — the convention used across brachia."""
    w = math.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1.0 + R[0, 0] - R[1, 1] - R[2, 2])) / 2, R[2, 1] - R[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1.0 - R[0, 0] + R[1, 1] - R[2, 2])) / 2, R[0, 2] - R[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1.0 - R[0, 0] - R[1, 1] + R[2, 2])) / 2, R[1, 0] - R[0, 1])
    q = np.array([w, x, y, z])
    return q / np.linalg.norm(q)


def link_frames(robot, q: np.ndarray, base: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """(4, 4) world frame of every link for joint angles ``q`` (10,) in SPEC order."""
    frames = {robot.torso_link: np.eye(4) if base is None else base}
    for joint, angle in zip(robot.joints, q, strict=True):
        T = frames[joint.parent] @ joint.origin
        R = np.eye(4)
        R[:3, :3] = axis_angle(joint.axis, float(angle))
        frames[joint.child] = T @ R
    return frames


def hook_points(robot, q: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
    """(2, 3) arc centres of the left and right hooks."""
    frames = link_frames(robot, q, base)
    return np.stack([(frames[h.link] @ np.append(h.arc_centre, 1.0))[:3] for h in robot.hooks])


@dataclass(frozen=True)
class HangingPose:
    base_pos: np.ndarray  # (3,) torso origin, world
    base_quat: np.ndarray  # (4,) w x y z
    q: np.ndarray  # (10,)


def solve_hanging(
    robot,
    left_bar_point,
    right_bar_point,
    bar_radius: float = 0.015,
    heading: float = 0.0,
    reach: float = 0.995,
) -> HangingPose:
    """Torso pose and joint angles that seat each hook on the given bar-axis point.

    In the sagittal plane of the robot (roll and yaw joints at zero): the torso is level,
    centred between the hands and as low as the longer arm allows at ``reach`` of full
    extension (a slight elbow bend keeps the arm off its singularity). Each hand is
    pitched along its arm's line of pull (from its shoulder to its bar), as a hanging
    hand aligns itself, so the bar rests in the top of the arc and the pull never
    drags it toward the hook's open side. ``heading`` is the robot's yaw about world z.
    """
    q0 = np.zeros(len(robot.joints))
    frames = link_frames(robot, q0)
    c, s = math.cos(heading), math.sin(heading)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    seat_drop = robot.hooks[0].inner_radius - bar_radius
    # seat targets of the arc centres in the heading frame, relative to the left point
    seats = [
        Rz.T @ (np.asarray(p, dtype=float) - np.asarray(left_bar_point, dtype=float))
        - np.array([0.0, 0.0, seat_drop])
        for p in (left_bar_point, right_bar_point)
    ]
    arms = []
    for k in range(2):
        chain = robot.joints[5 * k : 5 * k + 5]
        shoulder = frames[chain[1].child][:3, 3]
        elbow = frames[chain[3].child][:3, 3]
        wrist = frames[chain[4].child][:3, 3]
        arms.append((shoulder, np.linalg.norm(elbow - shoulder), np.linalg.norm(wrist - elbow)))
    pitches = [0.0, 0.0]
    base_x = base_z = 0.0
    for it in range(5):  # fixed point: hand pitch <-> torso placement
        if it:
            pitches = [math.atan2(seats[k][0] - (base_x + arms[k][0][0]),
                                  seats[k][2] - (base_z + arms[k][0][2])) for k in range(2)]
        wrists = []
        for k, hook in enumerate(robot.hooks):
            hx, _, hz = hook.arc_centre
            cp, sp = math.cos(pitches[k]), math.sin(pitches[k])
            wrists.append(seats[k] - np.array([cp * hx + sp * hz, 0.0, -sp * hx + cp * hz]))
        base_x = 0.5 * (wrists[0][0] + wrists[1][0]) - 0.5 * (arms[0][0][0] + arms[1][0][0])
        base_z = -math.inf  # as low as the arm that is shortest of its bar allows
        for (shoulder, upper, fore), w in zip(arms, wrists, strict=True):
            dx = w[0] - (base_x + shoulder[0])
            d = reach * (upper + fore)
            if abs(dx) >= d:
                raise BrachiaError(
                    f"cannot hang: hooks {abs(seats[1][0]):.2f} m apart exceed the arms' reach"
                )
            base_z = max(base_z, w[2] - shoulder[2] - math.sqrt(d * d - dx * dx))
    sol_q = q0.copy()
    for k, ((shoulder, upper, fore), w) in enumerate(zip(arms, wrists, strict=True)):
        dx, dz = w[0] - (base_x + shoulder[0]), w[2] - (base_z + shoulder[2])
        d = math.hypot(dx, dz)
        cos_el = (d * d - upper * upper - fore * fore) / (2 * upper * fore)
        elbow = -math.acos(max(-1.0, min(1.0, cos_el)))  # elbow points forward
        shoulder_pitch = math.atan2(dx, dz) - math.atan2(
            fore * math.sin(elbow), upper + fore * math.cos(elbow)
        )
        sol_q[5 * k + 1] = shoulder_pitch
        sol_q[5 * k + 3] = elbow
        sol_q[5 * k + 4] = pitches[k] - (shoulder_pitch + elbow)
    if np.any(sol_q < robot.lower) or np.any(sol_q > robot.upper):
        raise BrachiaError("cannot hang: the hanging pose violates joint limits")
    # laterally, centre the torso between where the hooks must be and where they are
    hook_y = [frames[h.link][1, 3] for h in robot.hooks]
    base_y = 0.5 * sum(t[1] - y for t, y in zip(seats, hook_y, strict=True))
    base = Rz @ np.array([base_x, base_y, base_z]) + np.asarray(left_bar_point, dtype=float)
    return HangingPose(base, quat_from_matrix(Rz), sol_q)


def arm_geometry(robot, arm: int) -> tuple[np.ndarray, float, float]:
    """Arm ``arm``'s shoulder-pitch joint (3,) in the torso frame, and its upper-arm and
    forearm lengths (shoulder to elbow, elbow to wrist), m."""
    frames = link_frames(robot, np.zeros(len(robot.joints)))
    chain = robot.joints[5 * arm : 5 * arm + 5]
    shoulder = frames[chain[1].child][:3, 3]
    elbow, wrist = frames[chain[3].child][:3, 3], frames[chain[4].child][:3, 3]
    return shoulder, float(np.linalg.norm(elbow - shoulder)), float(np.linalg.norm(wrist - elbow))


def arm_ik(robot, arm: int, base_pos, base_quat, arc_target, hand_pitch: float = 0.0,
           clamp: bool = False) -> np.ndarray:
    """Joint angles (10,) with arm ``arm`` (0 left, 1 right) placing its arc centre at
    ``arc_target`` (world); yaw at zero. Shoulder roll tilts the arm's plane toward the
    target's lateral offset; in that plane the hand is pitched ``hand_pitch`` (rad) from
    the torso's vertical. The other arm's joints are zero.

    Raises BrachiaError if the target is out of reach, unless ``clamp`` (then the arm
    stretches toward it, just short of full extension).
    """
    R = quat_to_rot(np.asarray(base_quat, dtype=float))
    local = R.T @ (np.asarray(arc_target, dtype=float) - np.asarray(base_pos, dtype=float))
    q = np.zeros(len(robot.joints))
    shoulder, upper, fore = arm_geometry(robot, arm)
    hx, _, hz = robot.hooks[arm].arc_centre
    c, s = math.cos(hand_pitch), math.sin(hand_pitch)
    # arc-centre offset from the wrist in the arm's plane: (forward, up)
    off_x, off_z = c * hx + s * hz, -s * hx + c * hz
    rel = local - shoulder
    # roll about x by phi turns the arm's "up" into (0, -sin phi, cos phi)
    height = math.hypot(rel[1], rel[2])
    roll = math.atan2(-rel[1], rel[2])
    dx, dz = rel[0] - off_x, height - off_z
    d = math.hypot(dx, dz)
    if d >= upper + fore:
        if not clamp:
            raise BrachiaError(f"arm {arm}: target {np.round(arc_target, 3)} is out of reach")
        d = 0.999 * (upper + fore)
    cos_el = (d * d - upper * upper - fore * fore) / (2 * upper * fore)
    elbow = -math.acos(max(-1.0, min(1.0, cos_el)))
    shoulder_pitch = math.atan2(dx, dz) - math.atan2(fore * math.sin(elbow),
                                                     upper + fore * math.cos(elbow))
    q[5 * arm] = roll
    q[5 * arm + 1] = shoulder_pitch
    q[5 * arm + 3] = elbow
    q[5 * arm + 4] = hand_pitch - (shoulder_pitch + elbow)
    return q
