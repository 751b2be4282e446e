"""The issue's physics, each a scripted run in both engines (docs/physics.md)."""

import pytest

from brachia_cli.evaluation import physics_checks as pc

ENGINES = ["pybullet", "mujoco", "mjx"]


@pytest.mark.parametrize("engine", ENGINES)
def test_two_hands_on_one_bar_hold_the_default_pose_for_10s(engine, robot):
    r = pc.two_hand_hang(engine, robot, seconds=10.0)
    assert not r.figures["fell"]
    assert r.figures["both_engaged_at_end"]
    assert r.figures["both_engaged_fraction"] == 1.0
    assert abs(r.figures["energy_error_J"]) <= pc.ENERGY_TOLERANCE, r.figures
    assert r.passed


@pytest.mark.parametrize("engine", ENGINES)
def test_one_hook_holds_the_robot_for_10s(engine, robot):
    r = pc.one_hand_hang(engine, robot, seconds=10.0)
    assert r.passed, r.figures
    assert r.figures["right_free_throughout"]


@pytest.mark.parametrize("engine", ENGINES)
def test_backward_hand_rotation_releases_a_hook(engine, robot):
    r = pc.release(engine, robot)
    assert r.figures["right_engaged_before"]
    assert not r.figures["right_engaged_after"]
    assert r.figures["right_hook_clearance_m"] > 0.06
    assert r.passed, r.figures


@pytest.mark.parametrize("engine", ENGINES)
def test_hook_lowered_from_above_engages_and_carries_the_robot(engine, robot):
    r = pc.hooking(engine, robot)
    assert not r.figures["right_engaged_at_start"]
    assert r.figures["both_engaged_after_2s_free"]
    assert r.passed, r.figures


@pytest.mark.parametrize("engine", ENGINES)
def test_end_caps_stop_a_sliding_hook_and_a_capless_bar_drops_it(engine, robot):
    capped = pc.end_caps(engine, robot)
    control = pc.end_caps(engine, robot, caps=False)
    assert capped.passed, capped.figures
    assert capped.figures["left_hook_max_y_m"] <= capped.figures["bar_end_y_m"]
    # without caps the same throw slides the hook off: the caps are what holds it
    assert control.figures["left_slid_off"], control.figures


def test_same_scripted_trajectory_agrees_between_engines(robot):
    r = pc.sim_to_sim(robot)
    assert r.figures["torso_swing_x_m"] > 0.08  # the trajectory really moves the robot
    assert r.figures["torso_diff_max_m"] <= pc.SIM2SIM_BOUND, r.figures
    assert r.passed


@pytest.mark.parametrize("engine", ENGINES)
def test_pd_is_stable_with_rotor_inertia_and_unstable_without(engine, robot):
    with_rotor = pc.pd_stability(engine, robot)
    control = pc.pd_stability(engine, robot, armature=False)
    assert with_rotor.figures["stable"], with_rotor.figures
    # the control shows why the armature is modelled: the explicit 200 Hz PD diverges
    assert not control.figures["stable"], control.figures
