"""``brachia export``: exported TorchScript / ONNX actors act exactly like the checkpoint's."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner

from brachia_cli.cli import cli
from brachia_cli.errors import BrachiaError
from brachia_cli.policy.export import export_policy, sidecar_path
from brachia_cli.policy.load import load_policy
from brachia_cli.task.observations import ACTOR_DIM, ACTOR_LAYOUT

ort = pytest.importorskip("onnxruntime")

# torch deprecates TorchScript, but a TorchScript file is what this format is
pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit.load` is deprecated:DeprecationWarning")


def _brachia(*args: str):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


@pytest.fixture(scope="session")
def trained_run(tmp_path_factory) -> tuple[Path, Path]:
    """(runs dir, checkpoint) of a one-iteration training run, made once per session."""
    runs = tmp_path_factory.mktemp("export_runs")
    args = "train --num-envs 2 --engine mujoco --iterations 1 --run-name t".split()
    result = _brachia(*args, "--runs-dir", str(runs))
    assert result.exit_code == 0, result.output
    checkpoint = runs / "t" / "checkpoints" / "latest.pt"
    assert checkpoint.is_file()
    return runs, checkpoint


@pytest.fixture(scope="module")
def policy(trained_run, robot):
    """The trained policy with a normaliser far from identity, so that it matters."""
    policy = load_policy(trained_run[1], robot)
    norm = policy.actor.obs_normalizer
    gen = torch.Generator().manual_seed(1)
    std = 0.3 + 2.0 * torch.rand(1, ACTOR_DIM, generator=gen)
    with torch.no_grad():
        norm._mean.copy_(torch.randn(1, ACTOR_DIM, generator=gen))
        norm._var.copy_(std**2)
        norm._std.copy_(std)
    return policy


@pytest.fixture(scope="module")
def exported(policy, robot, tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("export")
    return {
        "torchscript": export_policy(policy, out / "policy.pt", "torchscript", robot),
        "onnx": export_policy(policy, out / "policy.onnx", "onnx", robot),
    }


@pytest.fixture(scope="module")
def observations(policy) -> torch.Tensor:
    """(64, 27) float32 observations spread around the normaliser's mean."""
    gen = torch.Generator().manual_seed(2)
    norm = policy.actor.obs_normalizer
    return norm._mean + norm._std * torch.randn(64, ACTOR_DIM, generator=gen)


def _run_onnx(path: Path, obs: torch.Tensor) -> torch.Tensor:
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    (actions,) = session.run(["actions"], {"obs": obs.numpy().astype(np.float32)})
    return torch.from_numpy(actions)


def test_torchscript_export_acts_like_the_policy(exported, policy, observations):
    model = torch.jit.load(str(exported["torchscript"]))
    for obs in (observations, observations[:1]):
        with torch.no_grad():
            actions = model(obs)
        assert actions.shape == (len(obs), 10) and actions.dtype == torch.float32
        torch.testing.assert_close(actions, policy.act(obs), atol=1e-5, rtol=0)


def test_onnx_export_acts_like_the_policy_for_any_batch_size(exported, policy, observations):
    for obs in (observations, observations[:1], observations[:7]):
        actions = _run_onnx(exported["onnx"], obs)
        assert actions.shape == (len(obs), 10)
        torch.testing.assert_close(actions, policy.act(obs), atol=1e-5, rtol=0)


def test_exported_models_include_the_normaliser(exported, policy, observations):
    with torch.no_grad():
        without_normaliser = policy.actor.mlp(observations)
        scripted = torch.jit.load(str(exported["torchscript"]))(observations)
    for actions in (scripted, _run_onnx(exported["onnx"], observations)):
        assert (actions - without_normaliser).abs().max() > 0.05


@pytest.mark.parametrize("fmt", ["torchscript", "onnx"])
def test_sidecar_says_what_a_deployer_needs(exported, policy, robot, fmt):
    model = exported[fmt]
    sidecar = json.loads(sidecar_path(model).read_text())
    assert sidecar_path(model).name == model.name + ".json"
    assert sidecar["format"] == fmt and sidecar["model"] == model.name
    assert sidecar["joint_names"] == list(robot.joint_names)
    assert [(e["name"], e["size"]) for e in sidecar["observation_layout"]] == list(ACTOR_LAYOUT)
    assert sidecar["input"] == {"name": "obs", "shape": [None, 27], "dtype": "float32"}
    assert sidecar["output"]["shape"] == [None, 10]
    assert sidecar["action_scale"] == policy.action_scale
    np.testing.assert_allclose(sidecar["default_pose"], robot.default_pose)
    np.testing.assert_allclose(sidecar["joint_lower"], robot.lower)
    np.testing.assert_allclose(sidecar["joint_upper"], robot.upper)
    np.testing.assert_allclose(sidecar["joint_velocity_limit"], robot.velocity_limit)
    assert sidecar["target_speed_ratio"] == policy.target_speed_ratio == 0.0  # trained without
    assert sidecar["source"] == {
        "checkpoint": str(policy.path.resolve()),
        "iteration": policy.iteration,
    }
    # atomic writes leave no temporary files behind
    assert sorted(p.name for p in model.parent.iterdir()) == sorted(
        [m.name for m in exported.values()] + [sidecar_path(m).name for m in exported.values()]
    )


def test_unknown_format_and_mismatched_file_name_are_refused(policy, robot, tmp_path):
    with pytest.raises(BrachiaError, match="unknown export format 'tflite'"):
        export_policy(policy, tmp_path / "policy.tflite", "tflite", robot)
    with pytest.raises(BrachiaError, match="named like a onnx file"):
        export_policy(policy, tmp_path / "policy.onnx", "torchscript", robot)
    assert list(tmp_path.iterdir()) == []


def test_cli_exports_next_to_the_checkpoint_by_default(trained_run, robot, tmp_path):
    runs, checkpoint = trained_run
    result = _brachia("export", "--policy", "t", "--runs-dir", str(runs), "--format", "torchscript")
    assert result.exit_code == 0, result.output
    model = checkpoint.with_name("policy.pt")
    assert str(model) in result.output and sidecar_path(model).is_file()

    out = tmp_path / "deploy" / "walker.onnx"
    result = _brachia("export", "--policy", str(checkpoint), "--format", "onnx", "-o", str(out))
    assert result.exit_code == 0, result.output
    assert str(out) in result.output
    assert json.loads(sidecar_path(out).read_text())["source"]["checkpoint"] == str(
        checkpoint.resolve()
    )

    untouched = load_policy(checkpoint, robot)
    obs = torch.randn(5, ACTOR_DIM, generator=torch.Generator().manual_seed(3))
    torch.testing.assert_close(
        torch.jit.load(str(model))(obs), untouched.act(obs), atol=1e-5, rtol=0
    )
    torch.testing.assert_close(_run_onnx(out, obs), untouched.act(obs), atol=1e-5, rtol=0)


class _Payload:
    """Pickles to a call of ``Path.touch``: code that runs if the file is unpickled freely."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


def _modified(checkpoint: Path, tmp_path: Path, change) -> Path:
    ckpt = torch.load(checkpoint, map_location="cpu", weights_only=True)
    change(ckpt)
    path = tmp_path / "modified.pt"
    torch.save(ckpt, path)
    return path


def _set_joint_names(ckpt):
    ckpt["infos"]["joint_names"] = [f"other_robot_joint_{i}" for i in range(10)]


def _set_policy_layout(ckpt):
    ckpt["infos"]["obs_layout"]["policy"] = 30


def _error_line(result) -> str:
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), result.output
    return lines[0]


def test_missing_checkpoint_is_one_line_naming_it(tmp_path):
    missing = tmp_path / "nope.pt"
    line = _error_line(_brachia("export", "--policy", str(missing), "--format", "onnx"))
    assert str(missing) in line


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (lambda: np.random.default_rng(0).bytes(4096), "not a readable brachia checkpoint"),
        (lambda: {"actor_state_dict": {"w": torch.zeros(2)}}, "not a brachia checkpoint"),
    ],
    ids=["random-bytes", "torch-file-without-format"],
)
def test_a_file_that_is_not_a_checkpoint_is_refused(tmp_path, content, message):
    path = tmp_path / "not_a_checkpoint.pt"
    data = content()
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        torch.save(data, path)
    line = _error_line(_brachia("export", "--policy", str(path), "--format", "torchscript"))
    assert str(path) in line and message in line
    assert not path.with_name("policy.pt").exists()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (_set_joint_names, "trained for joints ['other_robot_joint_0'"),
        (_set_policy_layout, "actor observation has 30 entries"),
    ],
    ids=["other-robot-joints", "other-observation-layout"],
)
def test_a_checkpoint_for_another_robot_or_layout_is_refused(
    trained_run, tmp_path, change, message
):
    path = _modified(trained_run[1], tmp_path, change)
    line = _error_line(_brachia("export", "--policy", str(path), "--format", "torchscript"))
    assert message in line and str(path) in line
    assert not path.with_name("policy.pt").exists()


def test_a_checkpoint_with_pickled_code_is_refused_without_running_it(tmp_path):
    marker = tmp_path / "payload_ran"
    path = tmp_path / "evil.pt"
    torch.save({"format": "brachia-checkpoint-1", "actor_state_dict": _Payload(marker)}, path)
    line = _error_line(_brachia("export", "--policy", str(path), "--format", "torchscript"))
    assert str(path) in line and "not a readable brachia checkpoint" in line
    assert not marker.exists()
    # the payload is live: unpickled without weights_only it does run
    torch.load(path, weights_only=False)
    assert marker.exists()


@pytest.mark.parametrize("fmt", ["torchscript", "onnx"])
def test_a_trained_target_bound_reaches_the_exported_policy(policy, robot, tmp_path, fmt):
    """target_speed_ratio goes from the training config to the Policy, the sidecar and
    the exported policy deploy loads (deploy applies it: tests/test_deploy.py)."""
    from dataclasses import replace

    from brachia_cli.policy.load import load_exported_policy

    task = dict(policy.train_config["task"], target_speed_ratio=0.5)
    bounded = replace(policy, train_config=dict(policy.train_config, task=task))
    assert bounded.target_speed_ratio == 0.5
    model = export_policy(bounded, tmp_path / f"policy.{fmt}", fmt, robot)
    assert json.loads(sidecar_path(model).read_text())["target_speed_ratio"] == 0.5
    assert load_exported_policy(model, robot).target_speed_ratio == 0.5
