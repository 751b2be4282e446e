"""How robust a policy's start from the still one-bar hang is to small changes of its
weights: the follower's one-bar measurement (MuJoCo, 16 envs, one 4 s phase, thresholds
0.6, as ``brachia follower --start one-bar``) of the policy as it is, then of K copies
whose layer weights and biases each get Gaussian noise of std SIGMA (the observation
normaliser and the action std are left alone), torch seeds 0..K-1. Optional further
checkpoints are measured as they are, e.g. a fine-tune's first ones, with the RMS of
their weight change from the policy, for scale.

    python lab/scripts/start_fragility.py POLICY SIGMA K [CHECKPOINT ...]

Prints one line per measurement, then a summary: what share of the perturbed copies
still hook the target bar in at least half of the phases.
"""

from __future__ import annotations

import sys

import torch

from brachia_cli.evaluation.follower import run_policy
from brachia_cli.policy.load import load_policy
from brachia_cli.robot.model import load_robot
from brachia_cli.train.search import perturbed


def layers(policy) -> dict[str, torch.Tensor]:
    """The actor's layer weights and biases (no normaliser, no action std)."""
    return {name: p for name, p in policy.actor.named_parameters() if name.startswith("mlp.")}


def one_bar(policy) -> float:
    return run_policy(policy, "mujoco", "one-bar", 16, 4.0, 0.6)["reached"]


def rms_change(a, b) -> float:
    la, lb = layers(a), layers(b)
    squares = sum(((la[k] - lb[k]) ** 2).sum().item() for k in la)
    return (squares / sum(v.numel() for v in la.values())) ** 0.5


def main(argv: list[str]) -> None:
    if len(argv) < 3:
        raise SystemExit(__doc__)
    robot = load_robot()
    base = load_policy(argv[0], robot)
    sigma, count = float(argv[1]), int(argv[2])
    print(f"{argv[0]} as it is: one-bar reached {one_bar(base):.0%}")
    kept = 0
    for seed in range(count):
        noisy = perturbed(base, sigma, seed)  # the same copies as brachia search's
        rate = one_bar(noisy)
        kept += rate >= 0.5
        print(f"  noise std {sigma:g}, seed {seed}: one-bar reached {rate:.0%} "
              f"(RMS change {rms_change(noisy, base):.4f})")
    print(f"{kept} of {count} perturbed copies hook the bar in at least half the phases")
    for path in argv[3:]:
        other = load_policy(path, robot)
        print(f"{path}: one-bar reached {one_bar(other):.0%} "
              f"(RMS change {rms_change(other, base):.4f})")


if __name__ == "__main__":
    main(sys.argv[1:])
