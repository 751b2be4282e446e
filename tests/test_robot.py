"""The robot model: one URDF source, SPEC numbers, hook geometry, generated models."""

import math
import sys

import mujoco
import numpy as np
import pytest

from brachia_cli import ROBOTS_DIR
from brachia_cli.course.model import Bar, Course
from brachia_cli.engines.base import EngineConfig
from brachia_cli.engines.mujoco_engine import build_spec
from brachia_cli.engines.pybullet_engine import render_urdf
from brachia_cli.errors import BrachiaError
from brachia_cli.robot.kinematics import hook_points, link_frames, solve_hanging
from brachia_cli.robot.model import JOINT_NAMES, load_robot

SPEC_ARM_MASSES = [0.196, 2.063, 2.027, 1.323, 0.208]


def test_committed_urdf_is_what_its_generator_writes():
    sys.path.insert(0, str(ROBOTS_DIR / "mevita_dual_arm"))
    try:
        import generate_urdf
    finally:
        sys.path.pop(0)
    committed = (ROBOTS_DIR / "mevita_dual_arm" / "robot.urdf").read_text()
    assert committed == generate_urdf.build_urdf(), "run generate_urdf.py and commit robot.urdf"


def test_joint_order_and_names_follow_the_spec(robot):
    assert robot.joint_names == JOINT_NAMES
    assert robot.joint_names[:5] == ("l_shoulder_roll", "l_shoulder_pitch", "l_shoulder_yaw",
                                     "l_elbow_pitch", "l_wrist_pitch")


def test_masses_match_the_spec(robot):
    assert robot.total_mass == pytest.approx(19.6, abs=0.1)
    for side in ("l", "r"):
        chain = [j for j in robot.joints if j.name.startswith(side + "_")]
        masses = [robot.link(j.child).mass for j in chain]
        np.testing.assert_allclose(masses[:4], SPEC_ARM_MASSES[:4])
        assert masses[4] > SPEC_ARM_MASSES[4]  # the wrist link carries the hook


def test_arm_segment_lengths(robot):
    f = link_frames(robot, np.zeros(10))
    pos = {name: T[:3, 3] for name, T in f.items()}
    assert np.linalg.norm(pos["l_forearm"] - pos["l_shoulder_pitch_link"]) == pytest.approx(0.35)
    assert np.linalg.norm(pos["l_hand"] - pos["l_forearm"]) == pytest.approx(0.28)


def test_actuators_gains_and_limits(robot):
    for j in robot.joints:
        big = j.name.endswith(("shoulder_pitch", "elbow_pitch"))
        assert j.actuator.name == ("AK10-9" if big else "AK70-10")
        assert j.actuator.torque == (48.0 if big else 25.0)
        assert j.actuator.velocity == (26.0 if big else 24.0)
        assert j.actuator.armature == (8.12e-3 if big else 4.14e-3)
        assert j.actuator.mit["t_max"] == (65.0 if big else 25.0)
        expected = {"roll": (100, 3), "pitch": (100, 3), "yaw": (70, 2), "elbow": (100, 3),
                    "wrist": (30, 0.5)}
        key = "elbow" if "elbow" in j.name else "wrist" if "wrist" in j.name else \
            j.name.split("_")[-1]
        assert (j.kp, j.kd) == expected[key]
        assert j.lower < 0 < j.upper


def test_hook_is_a_60mm_half_circle_of_capsules(robot):
    for hook in robot.hooks:
        link = robot.link(hook.link)
        centre = hook.arc_centre
        arcs = [c for c in link.collisions if c.name.startswith(hook.collisions[0][:7] + "arc")]
        assert len(arcs) >= 4 and all(c.kind == "capsule" for c in arcs)
        # closest approach of each capsule's surface to the arc centre: the inner radius
        inner = []
        ends = []
        for c in arcs:
            axis = c.origin[:3, 2]
            mid = c.origin[:3, 3]
            a, b = mid - axis * c.size[1] / 2, mid + axis * c.size[1] / 2
            ends += [a, b]
            t = np.clip(np.dot(centre - a, b - a) / np.dot(b - a, b - a), 0, 1)
            inner.append(np.linalg.norm(a + t * (b - a) - centre) - c.size[0])
        assert min(inner) == pytest.approx(0.030, abs=1e-4)
        angles = [(math.degrees(math.atan2(p[2] - centre[2], p[0] - centre[0])) + 90) % 360 - 90
                  for p in ends]
        assert max(angles) - min(angles) == pytest.approx(180.0, abs=0.5)


def test_hanging_pose_seats_both_hooks_and_gives_e_ref(robot):
    pose = solve_hanging(robot, (0.0, 0.0, 2.0), (0.0, 0.0, 2.0))
    T = np.eye(4)
    T[:3, 3] = pose.base_pos
    hooks = hook_points(robot, pose.q, T)
    np.testing.assert_allclose(hooks[:, [0, 2]], [[0.0, 1.985]] * 2, atol=1e-9)
    energy = robot.torso_mass * 9.81 * (pose.base_pos[2] - 2.0)
    assert energy == pytest.approx(robot.energy_reference, abs=5.0)


def test_hanging_pose_on_adjacent_bars_and_out_of_reach(robot):
    pose = solve_hanging(robot, (0.0, 0.0, 2.0), (0.4, 0.0, 2.0))
    T = np.eye(4)
    T[:3, 3] = pose.base_pos
    np.testing.assert_allclose(hook_points(robot, pose.q, T)[1, [0, 2]], [0.4, 1.985], atol=1e-9)
    with pytest.raises(BrachiaError, match="reach"):
        solve_hanging(robot, (0.0, 0.0, 2.0), (1.5, 0.0, 2.0))


def test_mujoco_model_is_generated_from_the_urdf(robot):
    course = Course("one", (Bar((0.0, 0.0, 2.0)),))
    model = build_spec(robot, course, EngineConfig()).compile()
    for j in robot.joints:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j.name)
        np.testing.assert_allclose(model.jnt_range[jid], [j.lower, j.upper])  # radians
        assert model.dof_armature[model.jnt_dofadr[jid]] == pytest.approx(j.actuator.armature)
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, j.child)
        assert model.body_mass[bid] == pytest.approx(robot.link(j.child).mass)
    torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, robot.torso_link)
    assert model.body_subtreemass[torso] == pytest.approx(robot.total_mass)


def test_pybullet_model_adds_rotor_inertia_about_each_joint_axis(robot):
    from lxml import etree

    tree = etree.fromstring(render_urdf(robot).encode())
    wrist = next(el for el in tree.iter("link") if el.get("name") == "l_hand")
    iyy = float(wrist.find("inertial/inertia").get("iyy"))
    base = robot.link("l_hand").inertia[1, 1]
    assert iyy == pytest.approx(base + 4.14e-3)


def test_a_bad_robot_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "robot.yaml"
    bad.write_text("format: something-else\n")
    with pytest.raises(BrachiaError, match="not a brachia robot file"):
        load_robot(bad)
    with pytest.raises(BrachiaError, match="cannot read robot file"):
        load_robot(tmp_path / "missing.yaml")
    text = (ROBOTS_DIR / "mevita_dual_arm" / "robot.yaml").read_text()
    swapped = text.replace("l_shoulder_roll,", "TMP,").replace("l_shoulder_pitch,",
                                                              "l_shoulder_roll,")
    (tmp_path / "robot.urdf").write_text((ROBOTS_DIR / "mevita_dual_arm/robot.urdf").read_text())
    (tmp_path / "r2.yaml").write_text(swapped.replace("TMP,", "l_shoulder_pitch,"))
    with pytest.raises(BrachiaError, match="order"):
        load_robot(tmp_path / "r2.yaml")


def test_robot_yaml_arc_centre_matches_the_urdf_generator():
    sys.path.insert(0, str(ROBOTS_DIR / "mevita_dual_arm"))
    try:
        import generate_urdf
    finally:
        sys.path.pop(0)
    robot = load_robot()
    for hook in robot.hooks:
        np.testing.assert_allclose(hook.arc_centre, generate_urdf.arc_centre())
        np.testing.assert_allclose(hook.tip, generate_urdf.tip())
