"""WGRL waypoint math and the threshold curriculum (paper Eqs. 3-6), by hand."""

import math
from dataclasses import replace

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


def end_phases(t, passed, reached=False, start=0):
    """End one phase per entry of ``passed`` (waypoints passed), started at ``start``."""
    n = len(passed)
    ids = torch.arange(n)
    t.start_phase(ids, square_points(n), torch.zeros(n, 2),
                  index=torch.full((n,), start, dtype=torch.long))
    t.index[ids] = torch.as_tensor(passed, dtype=torch.long)
    t.end_phase(ids, reached)


def test_curriculum_grows_a_threshold_only_when_more_phases_passed_than_not():
    t = tracker(4, threshold_start=0.03, threshold_step=0.01, threshold_max=0.035,
                curriculum_min_phases=1)
    end_phases(t, [1, 1, 1, 0])  # w1: 3 passed vs 1 not; w2: 0 vs 4
    grew = t.update_curriculum()
    assert grew.tolist() == [True, False, False, False, False]
    assert t.threshold[0].item() == pytest.approx(0.035)  # 0.04 capped at max
    assert t.threshold[1].item() == pytest.approx(0.03)
    assert t.pass_rate().tolist() == pytest.approx([0.75, 0.0, 0.0, 0.0, 0.0])
    end_phases(t, [1, 1, 0, 0])  # a tie does not grow it
    assert not t.update_curriculum()[0]
    assert t.pass_rate()[0].item() == pytest.approx(0.5)


def test_curriculum_runs_every_interval_steps_on_the_phases_ended_since():
    t = tracker(2, threshold_start=0.5, curriculum_interval=3, curriculum_min_phases=2,
                threshold_max=0.6)
    t.start_phase(torch.tensor([0, 1]), square_points(2), torch.zeros(2, 2))
    t.update(torch.tensor([[1.0, 0.0], [1.0, 0.0]]))  # both envs pass w1 at once
    t.end_phase(torch.tensor([0, 1]), False)  # and then fall
    t.update(torch.tensor([[0.0, 0.0], [0.0, 0.0]]))
    assert t.threshold[0].item() == pytest.approx(0.5)  # not yet: every 3 steps
    t.update(torch.tensor([[0.0, 0.0], [0.0, 0.0]]))
    assert t.threshold[0].item() == pytest.approx(0.51)
    assert t.threshold[1:].tolist() == pytest.approx([0.5] * 4)
    assert t.phases_voted.tolist() == [0] * 5  # decided: the records are cleared


def test_a_perfect_policy_drives_every_threshold_to_its_cap():
    """Every phase ends in a reach: all five waypoints pass in every interval, so each
    threshold climbs by one step per interval until the cap (issue 9: under the
    instantaneous count w3-w5 could never pass)."""
    t = tracker(16, threshold_start=0.03, threshold_step=0.01, threshold_max=0.6)
    intervals = 0
    while (t.threshold < 0.6 - 1e-6).any():
        end_phases(t, [0] * 16, reached=True)  # the index at the reach does not matter
        t.update_curriculum()
        intervals += 1
        assert intervals < 100
    assert intervals == 57  # (0.6 - 0.03) / 0.01
    assert t.threshold.tolist() == pytest.approx([0.6] * 5)
    assert t.pass_rate().tolist() == [1.0] * 5


def test_each_waypoint_has_its_own_cap_and_starts_at_most_there():
    caps = (0.6, 0.6, 0.6, 0.6, 0.3)
    t = tracker(16, threshold_start=0.35, threshold_step=0.01, threshold_max=caps)
    assert t.threshold.tolist() == pytest.approx([0.35] * 4 + [0.3])  # w5 starts at its cap
    for _ in range(40):
        end_phases(t, [0] * 16, reached=True)
        t.update_curriculum()
    assert t.threshold.tolist() == pytest.approx(list(caps))


def test_a_threshold_cap_of_the_wrong_length_is_a_clear_error():
    from brachia_cli.errors import BrachiaError

    with pytest.raises(BrachiaError, match="waypoints.threshold_max"):
        tracker(1, threshold_max=(0.6, 0.3))


def test_phases_that_fail_at_w2_grow_w1_only():
    t = tracker(16)
    for _ in range(5):
        end_phases(t, [1] * 16)  # passed w1, fell before w2
        t.update_curriculum()
    assert t.threshold[0].item() == pytest.approx(0.03 + 5 * 0.01)
    assert t.threshold[1:].tolist() == pytest.approx([0.03] * 4)
    assert t.pass_rate().tolist() == [1.0, 0.0, 0.0, 0.0, 0.0]


@pytest.mark.parametrize("votes, expected", [("leg", [16, 16, 0, 0, 0]),
                                             ("all", [16, 16, 16, 16, 16])])
def test_a_phase_votes_on_the_legs_it_flew_or_on_all(votes, expected):
    """"leg": a phase that fell on the way to w2 votes w1 passed and w2 not, and says
    nothing of w3-w5, so a later waypoint's threshold is decided by the phases that got
    to its leg; "all": it votes "not passed" on w2-w5."""
    t = WaypointTracker(16, WaypointConfig(curriculum_votes=votes))
    end_phases(t, [1] * 16)
    assert t.phases_voted.tolist() == expected
    assert t.phases_passed.tolist() == [16, 0, 0, 0, 0]


def test_an_unknown_w2_anchor_is_a_clear_error():
    from brachia_cli.errors import BrachiaError

    with pytest.raises(BrachiaError, match="waypoints.w2_anchor: 'target'"):
        WaypointTracker(2, WaypointConfig(w2_anchor="target"))


def test_an_unknown_curriculum_vote_rule_is_a_clear_error():
    from brachia_cli.errors import BrachiaError

    with pytest.raises(BrachiaError, match="waypoints.curriculum_votes: 'some'"):
        WaypointTracker(2, WaypointConfig(curriculum_votes="some"))


def test_phases_started_mid_reach_vote_only_from_their_start_waypoint():
    t = tracker(16)
    end_phases(t, [3] * 16, start=3)  # started at w4 and fell there
    assert t.phases_voted.tolist() == [0, 0, 0, 16, 0]  # w5: that leg was not flown
    assert t.phases_passed.tolist() == [0, 0, 0, 0, 0]
    t.update_curriculum()
    assert t.threshold.tolist() == pytest.approx([0.03] * 5)  # w1-w3 not decided
    end_phases(t, [5] * 16, start=3)  # started at w4, passed w4 and w5, then timed out
    t.update_curriculum()
    assert t.threshold.tolist() == pytest.approx([0.03, 0.03, 0.03, 0.04, 0.04])


def test_a_mid_reach_start_targets_its_waypoint_from_the_one_before():
    t = tracker(1)
    t.start_phase(torch.tensor([0]), square_points(1), torch.tensor([[2.5, 0.0]]),
                  index=torch.tensor([2]))
    assert t.index.item() == 2 and t.start_index.item() == 2
    assert t.p_ref.tolist() == [[3.0, 0.0]] and t.p_prev.tolist() == [[2.0, 0.0]]
    assert t.dist_norm.item() == pytest.approx(0.5)  # normalised by the w2-w3 segment


def test_skipping_to_a_waypoint_targets_it_from_the_one_before_without_a_vote():
    t = tracker(2)
    t.start_phase(torch.tensor([0, 1]), square_points(2), torch.tensor([[0.0, 0.0]] * 2))
    t.index[1] = 3  # already past w1..w3: not moved back
    t.skip_to(torch.tensor([0, 1]), 1)
    assert t.index.tolist() == [1, 3] and t.start_index.tolist() == [1, 0]
    assert t.p_ref[0].tolist() == [2.0, 0.0] and t.p_prev[0].tolist() == [1.0, 0.0]
    assert t.dist_norm[0].item() == pytest.approx(2.0)  # 2 m from w2, on the w1-w2 leg
    t.end_phase(torch.tensor([0]), False)  # it fell on the way to w2
    assert t.phases_voted.tolist() == [0, 1, 0, 0, 0]  # w1 not voted on: not passed
    assert t.phases_passed.tolist() == [0, 0, 0, 0, 0]


def test_a_waypoint_with_too_few_phases_carries_its_votes_over():
    t = tracker(8, curriculum_min_phases=8, curriculum_votes="all")
    end_phases(t, [5, 5, 5, 5, 5], start=3)  # 5 votes on w4, w5: too few
    end_phases(t, [1] * 8)  # 8 votes on w1-w5, passed w1 only
    t.update_curriculum()
    assert t.threshold[0].item() == pytest.approx(0.04)  # 8 of 8
    assert t.threshold[1:].tolist() == pytest.approx([0.03] * 4)  # 0 of 8
    assert t.phases_voted.tolist() == [0, 0, 0, 0, 0]
    end_phases(t, [5, 5, 5], start=4)  # 3 more on w5 only
    t.update_curriculum()
    assert t.phases_voted.tolist() == [0, 0, 0, 0, 3]  # w5 waits for 8
    assert t.threshold[4].item() == pytest.approx(0.03)
    end_phases(t, [5] * 5, start=4)  # now 8: passed by all
    t.update_curriculum()
    assert t.threshold[4].item() == pytest.approx(0.04)
    assert t.pass_rate()[4].item() == pytest.approx(1.0)


def test_instant_pass_rate_counts_envs_past_each_waypoint_now():
    t = tracker(4)
    t.index = torch.tensor([0, 1, 3, 5])
    assert t.instant_pass_rate().tolist() == [0.75, 0.5, 0.5, 0.25, 0.25]


def test_phase_waypoints_are_offsets_from_their_bars():
    cfg = WaypointConfig()
    reach, support, target = (torch.tensor([[-0.4, 2.0]]), torch.tensor([[0.0, 2.0]]),
                              torch.tensor([[0.4, 2.0]]))
    pts = phase_waypoints(cfg, reach, support, target)[0]
    assert pts[0].tolist() == pytest.approx([-0.4 + cfg.w1[0], 2.0 + cfg.w1[1]])
    assert pts[1].tolist() == pytest.approx([-0.4 + cfg.w2[0], 2.0 + cfg.w2[1]])  # w2_anchor
    assert pts[2].tolist() == pytest.approx([cfg.w3[0], 2.0 + cfg.w3[1]])
    assert pts[4].tolist() == pytest.approx([0.4 + cfg.w5[0], 2.0 + cfg.w5[1]])
    # the tip hangs at the bar's underside, 4 cm in front of its axis (the seated arc
    # centre 1.5 cm below the axis): w1 lifts it over the top of the reaching bar, w2 is
    # behind and below that bar, w3 beneath the support bar, in front; w4 is above and behind
    # the target bar, clear of its top (1.5 cm above the axis), and w5 is the tip on the
    # far side at seat height
    assert pts[0, 1] > 2.0 + 0.015 and abs(pts[0, 0] + 0.4) < 0.03
    assert pts[1, 1] < 2.0 - 0.2 and pts[2, 1] < 2.0 - 0.2 and pts[1, 0] < -0.4 < 0 < pts[2, 0]
    assert pts[3, 0] < 0.4 - 0.05 and pts[3, 1] > 2.0 + 0.015 + 0.03
    assert pts[4, 0] > 0.4 + 0.015 and abs(pts[4, 1] - 2.0) < 0.02


def test_state_round_trip_keeps_thresholds_and_phase_records():
    t = tracker(2, curriculum_min_phases=1, curriculum_votes="all")
    t.threshold = torch.tensor([0.1, 0.2, 0.3, 0.4, 0.5])
    end_phases(t, [2, 2])
    t.update_curriculum()
    end_phases(t, [1, 5], start=1)  # recorded, not yet decided
    u = tracker(2, curriculum_min_phases=1, curriculum_votes="all")
    u.load_state_dict(t.state_dict())
    assert torch.equal(u.threshold, t.threshold)
    assert u.phases_voted.tolist() == [0, 2, 2, 2, 2]
    assert u.phases_passed.tolist() == [0, 1, 1, 1, 1]
    assert torch.equal(u.pass_rate(), t.pass_rate())


def test_a_state_saved_before_the_phase_records_still_loads():
    u = tracker(2)
    u.load_state_dict({"threshold": torch.tensor([0.1, 0.2, 0.3, 0.4, 0.5]), "steps": 48})
    assert u.threshold.tolist() == pytest.approx([0.1, 0.2, 0.3, 0.4, 0.5])
    assert u.phases_voted.tolist() == [0] * 5 and u.pass_rate().tolist() == [0.0] * 5


def test_a_reach_and_a_done_on_the_same_step_count_the_phase_once(robot):
    """Env 0 reaches on the step its episode times out: the reach records its phase (all
    five passed) and the time-out does not record the fresh phase again. Env 1 just
    times out: its phase counts what it passed."""
    from brachia_cli.course.resolve import resolve_course
    from brachia_cli.task.config import TaskConfig
    from brachia_cli.task.env import BrachiationEnv
    from brachia_cli.task.rewards import load_reward_config

    cfg = TaskConfig(observation_noise=False, domain_randomization=False, episode_s=0.2,
                     mid_reach_prob=0.0)
    cfg = replace(cfg, waypoints=replace(cfg.waypoints, curriculum_votes="all"))
    env = BrachiationEnv(robot, load_reward_config(), cfg, num_envs=2, engine="mujoco",
                         courses=resolve_course("hw4"))
    ingest = env._ingest

    def hooked_on_target(state):  # env 0's reaching hook holds its target bar
        ingest(state)
        env.hook_engaged[0, env.phase[0]] = True
        env.hook_bar[0, env.phase[0]] = env.target_bar[0]

    env._ingest = hooked_on_target
    for _ in range(cfg.reach_hold_steps - 1):
        env.step(torch.zeros(2, 10))
    assert env.waypoints.phases_voted.tolist() == [0] * 5
    passed_1 = env.waypoints.index[1].item()
    _, _, done, extras = env.step(torch.zeros(2, 10))
    assert env.reached.tolist() == [True, False]
    assert done.all() and extras["time_outs"].all()
    wp = env.waypoints
    assert wp.phases_voted.tolist() == [2] * 5  # one phase each, not two for env 0
    assert wp.phases_passed.tolist() == [1 + (passed_1 > k) for k in range(5)]
    env.close()


@pytest.mark.parametrize("keep, seg", [(True, 1.0), (False, 0.05)])
def test_past_w5_the_distance_is_normalised_on_the_last_leg_or_min_segment(keep, seg):
    t = tracker(1, threshold_start=0.1, keep_last_leg=keep)
    t.start_phase(torch.tensor([0]), square_points(1), torch.tensor([[0.0, 0.0]]),
                  index=torch.tensor([4]))  # target w5 = (5, 0), previous w4 = (4, 0)
    t.update(torch.tensor([[4.95, 0.0]]))  # passes w5: the target stays w5
    assert t.advanced.item() and t.index.item() == NUM_WAYPOINTS
    t.update(torch.tensor([[5.0, 0.3]]))  # 0.3 from w5
    assert t.dist_norm.item() == pytest.approx(0.3 / seg)
    if keep:  # the direction is still that of the w4 -> w5 leg
        assert t.p_prev.tolist() == [[4.0, 0.0]]
        assert t.cos_theta.item() == pytest.approx(0.0, abs=1e-6)
