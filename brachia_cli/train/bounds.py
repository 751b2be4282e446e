"""PPO's bound loss: the actor's mean action kept inside the joints' range.

The env sends ``default pose + action_scale * action`` to the PD controller, clamped to
the joint limits. A mean action whose target lies past a limit therefore does the same
thing however far past it lies, and PPO's exploration there (mean + noise) changes
nothing: the advantage does not depend on the noise, the policy gradient in that joint
is noise, and the mean has no force pulling it back. The shipped policy's shoulder-roll
targets lie past their limits in 69 % (left) and 97 % (right) of the steps of its
flat400 trials, by a median 0.96 and 0.67 rad, two to three hundred times its learned
noise (``lab/scripts/policy_probes.py POLICY saturation``; lab/gap.md, section 9).

The bound loss (as rl_games' ``bounds_loss_coef``) adds ``coef * mean over the batch of
sum over joints of (mean - bound)^2`` for every mean past its bound to PPO's loss, so the
mean comes back to the limit, where exploration reaches inside the range again. It is
zero inside the range (and, with a margin, up to the margin past it), and it changes no
action the env can tell apart until the mean is back at the limit.

It is added without re-implementing rsl-rl's update, and it moves the output layer
alone: a forward hook on the actor's last linear layer (whose output is the Gaussian's
mean) adds a zero, ``b - b.detach()``, where ``b`` is that layer recomputed on its input
cut from the graph, and :class:`_BoundGradient` gives ``b`` the bound loss's gradient on
the way back. So the mean and PPO's own gradient are exactly what they were, and the bound
loss reaches only the output layer's weights and biases, and among them only the rows of
joints past a bound. Through the whole network it had moved every layer 24 times as far
as PPO's own 50 updates do, and lost the start (``wgrl14-bound10-s0``, docs/wgrl.md). The
hook acts only where autograd is recording (PPO's update); rollouts run under inference
mode and are untouched.
"""

from __future__ import annotations

import torch


def action_bounds(default_pose: torch.Tensor, lower: torch.Tensor, upper: torch.Tensor,
                  action_scale: float, action_clip: float) -> tuple[torch.Tensor, torch.Tensor]:
    """The actions whose PD targets are the joint limits, per joint: (lo, hi), each (J,),
    within the env's action clip."""
    lo = ((lower - default_pose) / action_scale).clamp(-action_clip, action_clip)
    hi = ((upper - default_pose) / action_scale).clamp(-action_clip, action_clip)
    return lo, hi


def robot_action_bounds(robot, task) -> tuple[torch.Tensor, torch.Tensor]:
    """:func:`action_bounds` of ``robot``'s default pose and limits under ``task``'s action
    scale and clip (a TaskConfig)."""
    def as_tensor(x):
        return torch.as_tensor(x, dtype=torch.float32)
    return action_bounds(as_tensor(robot.default_pose), as_tensor(robot.lower),
                         as_tensor(robot.upper), task.action_scale, task.action_clip)


def overshoot(mean: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor) -> torch.Tensor:
    """How far each mean action lies past its bound, 0 inside: (B, J)."""
    return (mean - hi).clamp(min=0) + (lo - mean).clamp(min=0)


def bound_loss(mean: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor) -> torch.Tensor:
    """The bound loss without its coefficient: mean over the batch of the summed squares."""
    return overshoot(mean, lo, hi).pow(2).sum(-1).mean()


class _BoundGradient(torch.autograd.Function):
    """Identity forward; backward gives ``coef * d bound_loss / d mean`` (whatever comes
    from the loss: the branch adds zero to it)."""

    @staticmethod
    def forward(ctx, mean, lo, hi, coef):
        ctx.save_for_backward(mean, lo, hi)
        ctx.coef = coef
        return mean.view_as(mean)

    @staticmethod
    def backward(ctx, grad):
        mean, lo, hi = ctx.saved_tensors
        signed = (mean - hi).clamp(min=0) - (lo - mean).clamp(min=0)  # (B, J)
        return ctx.coef * 2.0 * signed / mean.shape[0], None, None, None


class BoundLoss:
    """The forward hook on an actor's output layer; ``beyond()`` is the share of the means
    past their bounds per joint, over the update's mini-batches since the last call.

    With ``margin`` m > 0 the loss starts only ``m`` noise stds past each bound (``std()``,
    the joint's current std, (J,)): a mean there still pins the joint at its limit in all
    but a share Phi(-m) of the samples (2.3 % at m = 2), where at m = 0 it does in half,
    so a policy can press a joint against its limit under large noise, and exploration
    still reaches inside the range. Without it, from scratch at a noise std of 0.6 rad,
    the bound held the rolls off their limits and slowed the reach's last waypoints
    (``wgrl14-scratch-bound1-s0``, lab/gap.md section 9)."""

    def __init__(self, lo: torch.Tensor, hi: torch.Tensor, coef: float, margin: float = 0.0,
                 std=None):
        if margin and std is None:
            raise ValueError("a margin needs the noise std")
        self.lo, self.hi, self.coef = lo, hi, float(coef)
        self.margin, self.std = float(margin), std
        self._beyond = torch.zeros_like(lo)
        self._batches = 0

    def __call__(self, layer: torch.nn.Linear, inputs, mean):
        if not torch.is_grad_enabled():
            return mean
        lo, hi = self.lo.to(mean.device), self.hi.to(mean.device)
        with torch.no_grad():
            self._beyond += (overshoot(mean, lo, hi) > 0).float().mean(0).cpu()
            self._batches += 1
        if self.coef == 0:  # off: only counted
            return mean
        if self.margin:
            room = self.margin * self.std().detach().to(mean.device)  # (J,)
            lo, hi = lo - room, hi + room
        branch = torch.nn.functional.linear(inputs[0].detach(), layer.weight, layer.bias)
        branch = _BoundGradient.apply(branch, lo, hi, self.coef)
        return mean + (branch - branch.detach())  # + exact zeros

    def beyond(self) -> list[float] | None:
        if not self._batches:
            return None
        share = (self._beyond / self._batches).tolist()
        self._beyond.zero_()
        self._batches = 0
        return share


def noise_std(actor) -> torch.Tensor:
    """(J,) the action noise std of an rsl-rl Gaussian actor, as its distribution uses it."""
    dist = actor.distribution
    if getattr(dist, "std_type", "scalar") == "log":
        return dist.log_std_param.clamp(*dist.log_std_range).exp()
    return dist.std_param.clamp(*dist.std_range)


def install(actor: torch.nn.Module, lo: torch.Tensor, hi: torch.Tensor,
            coef: float, margin: float = 0.0) -> BoundLoss:
    """Hook the bound loss onto the last layer of ``actor.mlp`` (rsl-rl's MLPModel: the
    mean's layers, a Sequential ending in a Linear)."""
    layer = actor.mlp[-1]
    if not isinstance(layer, torch.nn.Linear):
        raise TypeError(f"the actor's last layer is a {type(layer).__name__}, not a Linear")
    hook = BoundLoss(lo, hi, coef, margin, (lambda: noise_std(actor)) if margin else None)
    layer.register_forward_hook(hook)
    return hook


def output_features(actor, obs: torch.Tensor) -> torch.Tensor:
    """The input of the actor's last layer for raw actor observations: (B, H)."""
    h = actor.obs_normalizer(obs)
    for layer in list(actor.mlp)[:-1]:
        h = layer(h)
    return h


@torch.no_grad()
def refit_output_rows(actor, obs: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor,
                      ridge: float = 1e-6, min_share: float = 0.01) -> list[int]:
    """Refit, in place, the output-layer rows of the joints whose mean lies past a bound
    in at least ``min_share`` of the states ``obs`` (B, 27): ridge regression of the
    clamped mean, ``clamp(mean, lo, hi)``, on the last layer's input. The clamped mean is
    what the env does with the action, so on those states the refit keeps the behaviour
    as well as a linear map can, with the means brought back toward the range. Returns
    the joints refitted."""
    layer = actor.mlp[-1]
    h = output_features(actor, obs)
    mean = layer(h)
    share = (overshoot(mean, lo, hi) > 0).float().mean(0)  # (J,)
    x = torch.cat([h, torch.ones(len(h), 1)], 1).double()  # (B, H + 1)
    gram = x.T @ x + ridge * len(h) * torch.eye(x.shape[1], dtype=torch.double)
    joints = [j for j in range(mean.shape[1]) if share[j] >= min_share]
    for j in joints:
        target = mean[:, j].clamp(lo[j], hi[j]).double()
        row = torch.linalg.solve(gram, x.T @ target).float()
        layer.weight[j] = row[:-1]
        layer.bias[j] = row[-1]
    return joints
