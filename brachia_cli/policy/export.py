"""Exporting a trained actor for deployment: a TorchScript or ONNX model plus a JSON sidecar.

The exported model is the actor alone and deterministic: the raw actor observation goes in
(float32, shape (N, 27), laid out as ``ACTOR_LAYOUT``) and the 10 actions come out, with the
empirical observation normaliser inside the model. The sidecar ``<model>.json`` says what the
numbers mean, so a deployer needs nothing else from brachia: joint order, observation layout,
and how actions become joint targets, as in ``BrachiationEnv.step``::

    q_target = clip(default_pose + action_scale * clip(actions, ±action_clip), lower, upper)

and, when ``target_speed_ratio`` > 0, each joint's ``q_target`` moved from the one before
by at most ``target_speed_ratio * joint_velocity_limit * policy_dt``
(:func:`brachia_cli.task.targets.bound_target_step`).

The network is not rebuilt here: rsl-rl's ``MLPModel.as_jit()`` / ``as_onnx()`` give the
export-ready modules, saved as rsl-rl's ``OnPolicyRunner.export_policy_to_jit/onnx`` save them,
with two differences for ONNX: the batch axis is dynamic (rsl-rl traces a fixed batch of 1) and
the weights are inside the ``.onnx`` file (torch's exporter otherwise writes a separate
``.onnx.data`` file, which would not survive the rename of an atomic write).
"""

from __future__ import annotations

import contextlib
import inspect
import json
import logging
import os
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from brachia_cli.errors import BrachiaError
from brachia_cli.task.config import TaskConfig

if TYPE_CHECKING:  # torch and the engines load inside the functions (a light `brachia`)
    import torch

    from brachia_cli.policy.load import Policy

#: export format -> file suffix of its model
FORMATS = {"torchscript": ".pt", "onnx": ".onnx"}
SIDECAR_FORMAT = "brachia-policy-export-1"
INPUT_NAME, OUTPUT_NAME = "obs", "actions"  # the names rsl-rl's ONNX wrapper gives
ONNX_OPSET = 18  # as rsl-rl's export_policy_to_onnx


def sidecar_path(model_path: Path) -> Path:
    """``policy.pt`` -> ``policy.pt.json`` (a TorchScript and an ONNX export can share a folder)."""
    return model_path.with_name(model_path.name + ".json")


def default_export_path(checkpoint: Path, fmt: str) -> Path:
    """``policy.pt`` / ``policy.onnx`` next to the checkpoint."""
    return checkpoint.with_name("policy" + FORMATS[fmt])


def export_policy(policy: Policy, out: str | Path, fmt: str, robot=None) -> Path:
    """Write ``policy``'s actor to ``out`` as ``fmt`` and its sidecar next to it; return ``out``.

    ``robot`` (default: the default robot) gives the default pose and joint limits; it must be
    the robot the policy was loaded for.
    """
    if fmt not in FORMATS:
        raise BrachiaError(f"unknown export format {fmt!r}; available: {', '.join(FORMATS)}")
    out = Path(out)
    other = {suffix: name for name, suffix in FORMATS.items() if name != fmt}
    if out.suffix in other:
        raise BrachiaError(f"{out}: named like a {other[out.suffix]} file, but the format is {fmt}")
    if out.is_dir():
        raise BrachiaError(f"{out}: is a directory; name the model file to write")
    if robot is None:
        from brachia_cli.robot.model import load_robot

        robot = load_robot()

    writer = _write_torchscript if fmt == "torchscript" else _write_onnx
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        _atomic_write(out, lambda tmp: writer(policy.actor, tmp))
        sidecar = json.dumps(_sidecar(policy, robot, out, fmt), indent=2) + "\n"
        _atomic_write(sidecar_path(out), lambda tmp: tmp.write_text(sidecar))
    except OSError as exc:
        raise BrachiaError(f"{out}: cannot write the export ({exc.strerror or exc})") from exc
    return out


def _sidecar(policy: Policy, robot, out: Path, fmt: str) -> dict:
    from brachia_cli.engines.base import EngineConfig
    from brachia_cli.task.observations import ACTOR_DIM, ACTOR_LAYOUT

    task = policy.train_config.get("task", {})
    num_actions = len(robot.joint_names)
    return {
        "sidecar": SIDECAR_FORMAT,
        "format": fmt,
        "model": out.name,
        "robot": robot.name,
        "input": {"name": INPUT_NAME, "shape": [None, ACTOR_DIM], "dtype": "float32"},
        "output": {"name": OUTPUT_NAME, "shape": [None, num_actions], "dtype": "float32"},
        "observation_normalizer": "inside the model: feed raw observations",
        "observation_layout": [{"name": name, "size": size} for name, size in ACTOR_LAYOUT],
        "joint_names": list(robot.joint_names),
        "action_scale": policy.action_scale,
        "action_clip": float(task.get("action_clip", TaskConfig.action_clip)),
        # the bound on each target's step per policy step: ratio x joint speed limit x dt
        "target_speed_ratio": policy.target_speed_ratio,
        "default_pose": [float(q) for q in robot.default_pose],
        "joint_lower": [float(q) for q in robot.lower],
        "joint_upper": [float(q) for q in robot.upper],
        "joint_velocity_limit": [float(v) for v in robot.velocity_limit],
        # training always steps the policy at the engine's default rate (not in the checkpoint)
        "policy_dt": EngineConfig().policy_dt,
        "source": {"checkpoint": str(policy.path.resolve()), "iteration": policy.iteration},
    }


def _write_torchscript(actor: torch.nn.Module, path: Path) -> None:
    import torch

    model = actor.as_jit().to("cpu").eval()
    with _quiet_torch():
        scripted = torch.jit.script(model)
    scripted.save(str(path))


def _write_onnx(actor: torch.nn.Module, path: Path) -> None:
    import torch

    # rsl-rl-lib 5.5.1 takes ``verbose``; 5.5.2 dropped it (and prints nothing)
    kwargs = {"verbose": False} if "verbose" in inspect.signature(actor.as_onnx).parameters else {}
    model = actor.as_onnx(**kwargs).to("cpu").eval()
    batch = torch.export.Dim("batch")
    try:
        with _quiet_torch():
            torch.onnx.export(
                model,
                model.get_dummy_inputs(),
                str(path),
                input_names=model.input_names,
                output_names=model.output_names,
                opset_version=ONNX_OPSET,
                dynamic_shapes=({0: batch},),
                external_data=False,
                verbose=False,
            )
    except ImportError as exc:  # torch's exporter needs onnx and onnxscript
        raise BrachiaError(f"ONNX export needs the onnx and onnxscript packages ({exc})") from exc


@contextlib.contextmanager
def _quiet_torch() -> Iterator[None]:
    """Hide torch's notes about its own internals (nothing the user can act on)."""
    registration = logging.getLogger("torch.onnx._internal.exporter._registration")
    level = registration.level
    registration.setLevel(logging.ERROR)  # "torchvision is not installed. Skipping ..."
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=r"`torch\.jit\.script` is deprecated")
            warnings.filterwarnings("ignore", message=r"`isinstance\(treespec, LeafSpec\)`")
            yield
    finally:
        registration.setLevel(level)


def _atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """Write through ``write(tmp)`` then rename, so ``path`` is never half written."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
