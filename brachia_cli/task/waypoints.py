"""WGRL waypoints (paper Sec. III-C/D): where they are, which one is the target, and the
per-waypoint threshold curriculum. Batched over envs, torch.

Positions live in the sagittal plane of the support bar: p~ = (s, z), s measured along
the support bar's forward normal from its axis, z world height. Projection removes the
lateral component, as the paper's tilde does.
"""

from __future__ import annotations

import numpy as np
import torch

from brachia_cli.errors import BrachiaError
from brachia_cli.task.config import WaypointConfig

NUM_WAYPOINTS = 5
#: the points of the reaching hand that can follow the waypoints (WaypointConfig)
REFERENCES = ("tip", "hand", "hook")


def reference_point(hook, reference: str) -> np.ndarray:
    """(3,) hand-frame position of a waypoint ``reference`` on ``hook`` (a robot Hook):
    its tip, the hand link's origin (the wrist) or its arc centre."""
    return {"tip": hook.tip, "hand": np.zeros(3), "hook": hook.arc_centre}[reference]


class WaypointTracker:
    """Target waypoint per env, cos(theta), normalised distance, progress and advances.

    State per env: ``index`` (0..4 the target waypoint w_{index+1}; 5 = all passed, the
    target stays w5), ``p_prev`` and ``p_ref`` (N, 2), and the last normalised distance.

    Curriculum records (see :meth:`end_phase`): per waypoint, how many ended phases
    voted on it and how many of those passed it, since the last decision.
    """

    def __init__(self, num_envs: int, cfg: WaypointConfig, device="cpu"):
        if cfg.reference not in REFERENCES:
            raise BrachiaError(f"waypoints.reference: {cfg.reference!r} is not one of "
                               f"{', '.join(map(repr, REFERENCES))}")
        if cfg.w2_anchor not in ("reach", "support"):
            raise BrachiaError(f"waypoints.w2_anchor: {cfg.w2_anchor!r} is not one of "
                               "'reach', 'support'")
        if cfg.curriculum_votes not in ("leg", "all"):
            raise BrachiaError(f"waypoints.curriculum_votes: {cfg.curriculum_votes!r} is "
                               "not one of 'leg', 'all'")
        if cfg.pass_check not in ("swept", "point"):
            raise BrachiaError(f"waypoints.pass_check: {cfg.pass_check!r} is not one of "
                               "'swept', 'point'")
        self.cfg = cfg
        self.num_envs = num_envs
        self.device = device
        self.points = torch.zeros(num_envs, NUM_WAYPOINTS, 2, device=device)  # (N, 5, 2)
        self.index = torch.zeros(num_envs, dtype=torch.long, device=device)
        self.p_prev = torch.zeros(num_envs, 2, device=device)
        cap = torch.as_tensor(cfg.threshold_max, dtype=torch.float32, device=device)
        if cap.numel() not in (1, NUM_WAYPOINTS):
            raise BrachiaError(f"waypoints.threshold_max: {cfg.threshold_max!r} is not one "
                               f"number or {NUM_WAYPOINTS}")
        self.threshold_cap = cap.expand(NUM_WAYPOINTS).clone()  # (5,)
        self.threshold = torch.full((NUM_WAYPOINTS,), cfg.threshold_start,
                                    device=device).minimum(self.threshold_cap)
        self.cos_theta = torch.zeros(num_envs, device=device)
        self.dist_norm = torch.ones(num_envs, device=device)
        self.progress = torch.zeros(num_envs, device=device)
        self.advanced = torch.zeros(num_envs, dtype=torch.bool, device=device)
        self._last_dist = torch.ones(num_envs, device=device)
        self._hand_last = torch.zeros(num_envs, 2, device=device)  # hand at the last step
        # the waypoint each env's phase started at: it votes only on that one and later
        self.start_index = torch.zeros(num_envs, dtype=torch.long, device=device)
        self.phases_voted = torch.zeros(NUM_WAYPOINTS, dtype=torch.long, device=device)
        self.phases_passed = torch.zeros(NUM_WAYPOINTS, dtype=torch.long, device=device)
        # passed / voted of each waypoint's last decided interval (the logged pass rate)
        self.phase_pass_rate = torch.zeros(NUM_WAYPOINTS, device=device)
        self._steps = 0

    # --------------------------------------------------------------- phase start
    def start_phase(self, env_ids, points, hand_now, index=None) -> None:
        """New reaching phase for ``env_ids``: waypoints (k, 5, 2), hand now (k, 2);
        ``index`` (k,) long is the waypoint it starts at (a start mid-reach, the earlier
        ones counted as passed), default 0."""
        self.points[env_ids] = points
        if index is None:
            self.index[env_ids] = 0
        else:
            self.index[env_ids] = torch.as_tensor(index, dtype=torch.long,
                                                  device=self.device).clamp(0, NUM_WAYPOINTS)
        self.start_index[env_ids] = self.index[env_ids]
        self.p_prev[env_ids] = hand_now
        if index is not None:  # mid-reach: the previous point is the waypoint before it,
            # so l~ is normalised as in a phase that passed the earlier ones
            k = self.index[env_ids]
            later = (k > 0).nonzero(as_tuple=True)[0]
            if len(later):
                ids = torch.as_tensor(env_ids, device=self.device).reshape(-1)[later]
                self.p_prev[ids] = self.points[ids, k[later] - 1]
        self._hand_last[env_ids] = hand_now
        d = self._distance(env_ids, hand_now)
        self._last_dist[env_ids] = d
        self.dist_norm[env_ids] = d

    @property
    def hand(self) -> torch.Tensor:
        """(N, 2) the reaching point's (s, z) at the last update (or the phase start)."""
        return self._hand_last

    @property
    def target_dist_norm(self) -> torch.Tensor:
        """(N,) l~ of the hand against the current target ``p_ref``: ``dist_norm``, except
        on the step the target advanced, where ``dist_norm`` is against the waypoint
        just passed (r_pos of that step) and this is against the new one."""
        return self._last_dist

    @property
    def p_ref(self) -> torch.Tensor:
        """(N, 2) the current target waypoint."""
        idx = self.index.clamp(max=NUM_WAYPOINTS - 1)
        return self.points[torch.arange(self.num_envs, device=self.device), idx]

    def _distance(self, env_ids, p) -> torch.Tensor:
        idx = self.index[env_ids].clamp(max=NUM_WAYPOINTS - 1)
        ref = self.points[env_ids, idx]
        seg = (ref - self.p_prev[env_ids]).norm(dim=-1).clamp(min=self.cfg.min_segment)
        return (ref - p).norm(dim=-1) / seg

    # --------------------------------------------------------------------- step
    def update(self, hand: torch.Tensor) -> None:
        """Advance with the reaching hook's projected position ``hand`` (N, 2).

        Computes cos(theta) and l~ (paper Eqs. 3-4) against the current target, the
        progress l~_{t-1} - l~_t against that same target, then advances the target
        where l~ < threshold of that waypoint (Eq. 6). With ``pass_check="swept"`` the
        l~ of that test is the distance from the target to the hand's straight path
        since the last step, so a fast hand cannot step over the small first balls.
        """
        ref = self.p_ref
        to_ref = ref - hand  # (N, 2)
        seg = ref - self.p_prev
        seg_len = seg.norm(dim=-1).clamp(min=self.cfg.min_segment)
        dist = to_ref.norm(dim=-1)
        self.cos_theta = (to_ref * seg).sum(-1) / (dist.clamp(min=1e-6) * seg_len)
        self.dist_norm = dist / seg_len
        self.progress = self._last_dist - self.dist_norm
        active = self.index < NUM_WAYPOINTS
        idx = self.index.clamp(max=NUM_WAYPOINTS - 1)
        if self.cfg.pass_check == "swept":
            pass_dist = _point_segment_distance(ref, self._hand_last, hand) / seg_len
        else:
            pass_dist = self.dist_norm
        self._hand_last = hand.clone()
        self.advanced = active & (pass_dist < self.threshold[idx])
        if self.advanced.any():
            ids = self.advanced.nonzero(as_tuple=True)[0]
            # past w5 the target stays w5: with ``keep_last_leg`` so does its leg (from
            # w4), else the leg shrinks to min_segment and l~ grows fourfold or more
            moves = ids[self.index[ids] < NUM_WAYPOINTS - 1] if self.cfg.keep_last_leg else ids
            self.p_prev[moves] = ref[moves]
            self.index[ids] += 1
            # distance to the new target, so the next step's progress is measured fairly
            self._last_dist[ids] = self._distance(ids, hand[ids])
        keep = ~self.advanced
        self._last_dist[keep] = self.dist_norm[keep]
        self._steps += 1
        if self._steps % self.cfg.curriculum_interval == 0:
            self.update_curriculum()

    def skip_to(self, env_ids, index: int) -> None:
        """Move ``env_ids`` whose target is before waypoint ``index`` (0-based) on to it,
        as if the ones before had been passed (the leg normalised from waypoint
        ``index - 1``), without counting them for the curriculum: the phase votes from
        ``index`` on, as a start mid-reach does."""
        env_ids = torch.as_tensor(env_ids, dtype=torch.long, device=self.device).reshape(-1)
        ids = env_ids[self.index[env_ids] < index]
        if not len(ids):
            return
        self.index[ids] = index
        self.start_index[ids] = torch.clamp(self.start_index[ids], min=index)
        if index > 0:
            self.p_prev[ids] = self.points[ids, index - 1]
        d = self._distance(ids, self._hand_last[ids])
        self._last_dist[ids] = d
        self.dist_norm[ids] = d

    # --------------------------------------------------------------- curriculum
    def end_phase(self, env_ids, reached) -> None:
        """Record the phases of ``env_ids`` that end now, before a new one starts.

        A phase that ends in a reach (``reached`` True) passed all five waypoints; one
        that ends in a fall or a time-out passed ``index`` of them. It votes on the
        waypoints from its ``start_index`` on (a mid-reach start had no chance at the
        earlier ones) and, with ``curriculum_votes="leg"``, only up to the one it was
        flying toward when it ended. ``reached``: a bool or a (k,) bool tensor.
        """
        env_ids = torch.as_tensor(env_ids, dtype=torch.long, device=self.device).reshape(-1)
        if not len(env_ids):
            return
        reached = torch.as_tensor(reached, dtype=torch.bool, device=self.device)
        reached = reached.expand(len(env_ids))
        passed = torch.where(reached, NUM_WAYPOINTS, self.index[env_ids])  # (k,)
        k = torch.arange(NUM_WAYPOINTS, device=self.device)
        votes = k[None, :] >= self.start_index[env_ids, None]  # (k, 5)
        if self.cfg.curriculum_votes == "leg":  # only the legs it got to
            votes &= k[None, :] <= passed[:, None]
        self.phases_voted += votes.sum(dim=0)
        self.phases_passed += (votes & (k[None, :] < passed[:, None])).sum(dim=0)

    def pass_rate(self) -> torch.Tensor:
        """(5,) per waypoint, passed / voted over the phases of its last decided
        curriculum interval (0 before the first decision)."""
        return self.phase_pass_rate.clone()

    def instant_pass_rate(self) -> torch.Tensor:
        """(5,) fraction of envs whose current phase has passed each waypoint, now (the
        rule before phase records; at most about half past w3 even for a perfect policy,
        as the index resets at each reach)."""
        k = torch.arange(NUM_WAYPOINTS, device=self.device)
        return (self.index[:, None] > k[None, :]).float().mean(dim=0)

    def update_curriculum(self) -> torch.Tensor:
        """The paper's rule over the phases that ended since the last update: a
        waypoint's threshold grows when more of the phases that voted on it passed it
        than did not. Growth is additive, ``threshold_step`` per update, capped at
        ``threshold_max`` (one cap, or one per waypoint). A waypoint with fewer than
        ``curriculum_min_phases`` votes is not decided: its votes carry over to the next
        update. Returns the mask of waypoints that grew."""
        voted, passed = self.phases_voted, self.phases_passed
        decided = (voted >= self.cfg.curriculum_min_phases) & (voted > 0)
        grow = decided & (passed > voted - passed)
        self.threshold = torch.where(
            grow, (self.threshold + self.cfg.threshold_step).minimum(self.threshold_cap),
            self.threshold,
        )
        rate = passed.float() / voted.clamp(min=1).float()
        self.phase_pass_rate = torch.where(decided, rate, self.phase_pass_rate)
        self.phases_voted = torch.where(decided, torch.zeros_like(voted), voted)
        self.phases_passed = torch.where(decided, torch.zeros_like(passed), passed)
        return grow

    def state_dict(self) -> dict:
        return {"threshold": self.threshold.clone(), "steps": self._steps,
                "phases_voted": self.phases_voted.clone(),
                "phases_passed": self.phases_passed.clone(),
                "phase_pass_rate": self.phase_pass_rate.clone()}

    def load_state_dict(self, state: dict) -> None:
        """Also loads state dicts saved before the phase records (they start empty)."""
        self.threshold = state["threshold"].to(self.device).clone()
        self._steps = int(state["steps"])
        zeros = torch.zeros(NUM_WAYPOINTS, dtype=torch.long, device=self.device)
        self.phases_voted = state.get("phases_voted", zeros).to(self.device).clone()
        self.phases_passed = state.get("phases_passed", zeros).to(self.device).clone()
        self.phase_pass_rate = state.get(
            "phase_pass_rate", torch.zeros(NUM_WAYPOINTS)).to(self.device).clone()


def _point_segment_distance(p, a, b) -> torch.Tensor:
    """(N,) distance from points ``p`` to the segments ``a``-``b`` (all (N, 2))."""
    ab = b - a
    t = ((p - a) * ab).sum(-1) / (ab * ab).sum(-1).clamp(min=1e-12)
    closest = a + t.clamp(0.0, 1.0)[:, None] * ab
    return (p - closest).norm(dim=-1)


def phase_waypoints(cfg: WaypointConfig, reach_bar, support_bar, target_bar) -> torch.Tensor:
    """(N, 5, 2) waypoints in the support bar's sagittal plane.

    Each argument is (N, 2): that bar's (s, z) in the support bar's plane.
    """
    offsets = torch.tensor([cfg.w1, cfg.w2, cfg.w3, cfg.w4, cfg.w5], dtype=torch.float32,
                           device=reach_bar.device)
    w2_bar = reach_bar if cfg.w2_anchor == "reach" else support_bar
    anchors = torch.stack([reach_bar, w2_bar, support_bar, target_bar, target_bar], dim=1)
    return anchors + offsets[None]
