"""The example third-party reward plugin is found through its entry point, like any other.

Nothing is pip-installed: a minimal ``.dist-info`` on ``sys.path`` is what an installed
distribution looks like to ``importlib.metadata``.
"""

import math
import sys
from pathlib import Path

import pytest
import torch

from brachia_cli import plugins

PLUGIN_SOURCE = Path(__file__).resolve().parent.parent / "plugins" / "brachia_example_reward"
ENTRY_POINT = "torso_upright = brachia_example_reward.terms:torso_upright"


class Env:
    def __init__(self, base_quat):
        self.base_quat = torch.as_tensor(base_quat, dtype=torch.float32)  # (N, 4) w-x-y-z


@pytest.fixture
def example_plugin_on_path(tmp_path, monkeypatch):
    dist_info = tmp_path / "brachia_example_reward-0.1.dist-info"
    dist_info.mkdir()
    (dist_info / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: brachia-example-reward\nVersion: 0.1\n"
    )
    (dist_info / "entry_points.txt").write_text(f"[brachia.rewards]\n{ENTRY_POINT}\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.syspath_prepend(str(PLUGIN_SOURCE))
    before = set(sys.modules)
    yield
    for name in set(sys.modules) - before:  # forget the imported plugin with its path
        if name.startswith("brachia_example_reward"):
            del sys.modules[name]


@pytest.fixture
def torso_upright(example_plugin_on_path):
    return plugins.load("rewards", "torso_upright")


def test_the_term_is_listed_among_the_reward_plugins(example_plugin_on_path):
    assert "torso_upright" in plugins.available("rewards")


def test_the_term_loads_through_the_entry_point(torso_upright):
    assert callable(torso_upright)
    assert torso_upright.__module__ == "brachia_example_reward.terms"


def test_an_upright_torso_scores_zero_whatever_its_heading(torso_upright):
    yaw = 0.7
    quats = [[1.0, 0.0, 0.0, 0.0], [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]]
    value = torso_upright(Env(quats))
    assert value.shape == (2,)
    assert torch.allclose(value, torch.zeros(2), atol=1e-6)


def test_a_tilted_torso_scores_its_squared_tilt(torso_upright):
    tilt = 0.3
    half = tilt / 2
    quats = [
        [math.cos(half), math.sin(half), 0.0, 0.0],  # roll by `tilt`
        [math.cos(half), 0.0, math.sin(half), 0.0],  # pitch by `tilt`
        [2 * math.cos(half), 0.0, 2 * math.sin(half), 0.0],  # same, not normalized
        [0.0, 1.0, 0.0, 0.0],  # upside down
    ]
    value = torso_upright(Env(quats))
    expected = torch.tensor([tilt**2, tilt**2, tilt**2, math.pi**2])
    assert torch.allclose(value, expected, atol=1e-5)


def test_the_term_rejects_params_it_does_not_have(torso_upright):
    with pytest.raises(TypeError, match="no params"):
        torso_upright(Env([[1.0, 0.0, 0.0, 0.0]]), scale=2.0)
