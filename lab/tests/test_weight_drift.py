"""lab/scripts/weight_drift.py: a random walk's changes from the base against a steady drift's."""

import math

import pytest
import torch
from lab_scripts import load_script

DIM = 20000


def save(folder, updates, vector):
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"model_{updates - 1}.pt"
    # the normaliser and the std are not layers: a change there must not count
    torch.save({"format": "brachia-checkpoint-1", "iter": updates - 1,
                "actor_state_dict": {"mlp.0.weight": vector.reshape(100, -1),
                                     "obs_normalizer._mean": torch.full((3,), 9.0 * updates),
                                     "distribution.std_param": torch.ones(2) * updates}},
               path)
    return str(path)


def test_a_random_walk_and_a_steady_drift_are_told_apart(tmp_path):
    drift = load_script("weight_drift")
    base = save(tmp_path / "base" / "checkpoints", 1, torch.zeros(DIM))
    generator = torch.Generator().manual_seed(0)
    steps = torch.randn(400, DIM, generator=generator, dtype=torch.float64) * 1e-3
    walk = torch.cumsum(steps, dim=0)
    walked = [save(tmp_path / "walk" / "checkpoints", t, walk[t - 1].float())
              for t in (50, 200, 400)]
    direction = torch.randn(DIM, generator=generator)
    steady = [save(tmp_path / "steady" / "checkpoints", t, 1e-4 * t * direction)
              for t in (50, 400)]
    result = drift.drift(base, walked + steady)
    assert [r["updates"] for r in result["checkpoints"]] == [50, 200, 400, 50, 400]
    assert result["checkpoints"][2]["rms"] == pytest.approx(1e-3 * math.sqrt(400), rel=0.05)
    assert result["rms_exponent"]["walk"] == pytest.approx(0.5, abs=0.05)
    assert result["rms_exponent"]["steady"] == pytest.approx(1.0, abs=1e-6)
    walk_pairs = [p for p in result["same_run_pairs"] if p["run"] == "walk"]
    assert [p["updates"] for p in walk_pairs] == [[50, 200], [50, 400], [200, 400]]
    for p in walk_pairs:
        assert p["cosine"] == pytest.approx(p["random_walk"], abs=0.05)
    steady_pair = [p for p in result["same_run_pairs"] if p["run"] == "steady"][0]
    assert steady_pair["cosine"] == pytest.approx(1.0) and steady_pair["random_walk"] < 0.36
    assert abs(result["cosine"][2][4]) < 0.05  # the walk and the drift: unrelated


def test_a_checkpoint_of_another_network_is_named(tmp_path):
    drift = load_script("weight_drift")
    base = save(tmp_path / "a", 1, torch.zeros(DIM))
    other = save(tmp_path / "b", 5, torch.zeros(DIM // 2))
    with pytest.raises(SystemExit, match="10000 layer weights, the base has 20000"):
        drift.drift(base, [other])
