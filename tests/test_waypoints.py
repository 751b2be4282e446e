"""WGRL waypoint math and the threshold curriculum (paper Eqs. 3-6), by hand."""

import math

import pytest
import torch

from brachia_cli.task.config import WaypointConfig
from brachia_cli.task.waypoints import NUM_WAYPOINTS, WaypointTracker, phase_waypoints


def tracker(n=2, **kw):
    return WaypointTracker(n, WaypointConfig(**kw))


def square_points(n):
    # w1..w5 at (1,0), (2,0), (3,0), (4,0), (5,0)
    pts = torch.tensor([[float(i + 1), 0.0] for i in range(NUM_WAYPOINTS)])
    return pts.repeat(n, 1, 1)


def test_cos_theta_and_normalised_distance_by_hand():
    t = tracker(1)
    t.start_phase(torch.tensor([0]), square_points(1), torch.tensor([[0.0, 0.0]]))
    # target w1 = (1, 0), previous = start (0, 0); hand at (0.5, 0.5)
    t.update(torch.tensor([[0.5, 0.5]]))
    to_ref = torch.tensor([0.5, -0.5])
    assert t.cos_theta.item() == pytest.approx(float(to_ref[0] / to_ref.norm()))  # cos 45 deg
    assert t.dist_norm.item() == pytest.approx(math.sqrt(0.5))
    assert not t.advanced.item()


def test_progress_is_the_decrease_of_the_normalised_distance():
    t = tracker(1)
    t.start_phase(torch.tensor([0]), square_points(1), torch.tensor([[0.0, 0.0]]))
    t.update(torch.tensor([[0.2, 0.0]]))
    assert t.progress.item() == pytest.approx(1.0 - 0.8)
    t.update(torch.tensor([[0.5, 0.0]]))
    assert t.progress.item() == pytest.approx(0.8 - 0.5)
    t.update(torch.tensor([[0.4, 0.0]]))  # moving away: negative progress
    assert t.progress.item() == pytest.approx(-0.1)


def test_target_advances_below_the_threshold_and_success_fires_once():
    t = tracker(1, threshold_start=0.1)
    t.start_phase(torch.tensor([0]), square_points(1), torch.tensor([[0.0, 0.0]]))
    t.update(torch.tensor([[0.95, 0.0]]))  # l~ = 0.05 < 0.1
    assert t.advanced.item() and t.index.item() == 1
    assert t.p_ref.tolist() == [[2.0, 0.0]] and t.p_prev.tolist() == [[1.0, 0.0]]
    t.update(torch.tensor([[0.95, 0.0]]))  # same place, new target w2 (l~ = 1.05)
    assert not t.advanced.item()
    assert t.dist_norm.item() == pytest.approx(1.05)
    assert t.progress.item() == pytest.approx(0.0)  # measured against the new target


@pytest.mark.parametrize("check, passes", [("swept", True), ("point", False)])
def test_a_hand_that_steps_over_a_waypoint_passes_it_only_with_the_swept_check(check, passes):
    t = tracker(1, threshold_start=0.03, pass_check=check)
    t.start_phase(torch.tensor([0]), square_points(1), torch.tensor([[0.0, 0.0]]))
    t.update(torch.tensor([[0.6, 0.01]]))  # 0.4 short of w1 = (1, 0)
    assert not t.advanced.item()
    t.update(torch.tensor([[1.4, 0.01]]))  # past it; the path came 0.01 from it
    assert t.advanced.item() == passes
    assert t.dist_norm.item() == pytest.approx(math.hypot(0.4, 0.01))  # reward: the point


def test_the_swept_path_starts_at_the_last_step_not_the_phase_start():
    t = tracker(1, threshold_start=0.03)
    t.start_phase(torch.tensor([0]), square_points(1), torch.tensor([[0.0, 0.0]]))
    t.update(torch.tensor([[0.0, 1.0]]))  # up and away
    t.update(torch.tensor([[2.0, 1.0]]))  # level pass 1.0 above w1: far from it
    assert not t.advanced.item()
    # a new phase starts its path at the hand where that phase starts
    t.start_phase(torch.tensor([0]), square_points(1), torch.tensor([[1.0, -0.5]]))
    t.update(torch.tensor([[1.0, 0.5]]))  # straight through w1 from below
    assert t.advanced.item()


def test_after_w5_the_target_stays_w5():
    t = tracker(1, threshold_start=0.5)
    t.start_phase(torch.tensor([0]), square_points(1), torch.tensor([[0.0, 0.0]]))
    for x in (1.0, 2.0, 3.0, 4.0, 5.0):
        t.update(torch.tensor([[x, 0.0]]))
    assert t.index.item() == NUM_WAYPOINTS
    t.update(torch.tensor([[5.0, 0.0]]))
    assert not t.advanced.item() and t.p_ref.tolist() == [[5.0, 0.0]]


def test_curriculum_grows_a_threshold_only_when_more_envs_passed_than_not():
    t = tracker(4, threshold_start=0.03, threshold_step=0.01, threshold_max=0.035)
    t.index = torch.tensor([1, 1, 1, 0])  # w1: 3 passed vs 1 not; w2: 0 vs 4
    grew = t.update_curriculum()
    assert grew.tolist() == [True, False, False, False, False]
    assert t.threshold[0].item() == pytest.approx(0.035)  # 0.04 capped at max
    assert t.threshold[1].item() == pytest.approx(0.03)
    t.index = torch.tensor([1, 1, 0, 0])  # a tie does not grow it
    assert not t.update_curriculum()[0]


def test_curriculum_runs_every_interval_steps():
    t = tracker(2, threshold_start=0.5, curriculum_interval=3)
    t.start_phase(torch.tensor([0, 1]), square_points(2), torch.zeros(2, 2))
    for _ in range(3):
        t.update(torch.tensor([[1.0, 0.0], [1.0, 0.0]]))  # both envs pass w1 at once
    assert t.threshold[0].item() == pytest.approx(0.51)


def test_phase_waypoints_are_offsets_from_their_bars():
    cfg = WaypointConfig()
    reach, support, target = (torch.tensor([[-0.4, 2.0]]), torch.tensor([[0.0, 2.0]]),
                              torch.tensor([[0.4, 2.0]]))
    pts = phase_waypoints(cfg, reach, support, target)[0]
    assert pts[0].tolist() == pytest.approx([-0.4 + cfg.w1[0], 2.0 + cfg.w1[1]])
    assert pts[1].tolist() == pytest.approx([cfg.w2[0], 2.0 + cfg.w2[1]])
    assert pts[4].tolist() == pytest.approx([0.4 + cfg.w5[0], 2.0 + cfg.w5[1]])
    # the hand hangs 17 cm below a bar's axis (arc centre 15.5 cm above the wrist, seat
    # 1.5 cm below the axis): w1 behind and above that (rotated back about the bar),
    # w2-w3 well beneath the support bar, w4-w5 above the hanging seat on the target
    seat = 2.0 - 0.17
    assert pts[0, 0] < -0.4 - 0.05 and pts[0, 1] > seat
    assert pts[1, 1] < seat - 0.1 and pts[2, 1] < seat - 0.1
    assert pts[3, 1] > seat + 0.04 and pts[4, 1] > seat + 0.04


def test_state_round_trip():
    t = tracker(2)
    t.threshold = torch.tensor([0.1, 0.2, 0.3, 0.4, 0.5])
    u = tracker(2)
    u.load_state_dict(t.state_dict())
    assert torch.equal(u.threshold, t.threshold)
