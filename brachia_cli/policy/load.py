"""Loading a trained policy from a brachia checkpoint, safely and with clear errors.

A policy is named by a checkpoint file, a run directory, a run name or a shipped policy
name, found by :func:`brachia_cli.runs.resolve_checkpoint` (which owns the run layout); no
name is the shipped default policy.
Checkpoints are read with ``torch.load(weights_only=True)``
(no pickled code runs) and checked against the robot: joint names and order, and the
observation layout, must match, every weight and the observation normaliser's statistics
must be finite, or loading stops with one line saying what differs. An exported model's
input and output shapes are checked against its sidecar and the robot, and one zero
observation is run through every policy deploy loads (:func:`check_runs`), so a bad
model is a setup error (exit 2) before any motor is enabled.
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass, field, replace
from pathlib import Path

import torch
from tensordict import TensorDict

from brachia_cli.errors import BrachiaError
from brachia_cli.policy.runs import (
    RULES_FILE,
    checkpoint_in,
    policies_dir,
    resolve_checkpoint,
    run_of_checkpoint,
)
from brachia_cli.task.config import TaskConfig
from brachia_cli.task.observations import ACTOR_DIM

CHECKPOINT_FORMAT = "brachia-checkpoint-1"


@dataclass
class Policy:
    """A deterministic actor: (N, 27) observations -> (N, 10) actions."""

    actor: torch.nn.Module
    path: Path
    iteration: int
    train_config: dict
    action_scale: float
    action_clip: float = TaskConfig.action_clip  # the task's clip of each action
    #: task fields the policy runs under instead of its training's (a shipped policy's
    #: rules.yaml: :data:`RULE_FIELDS`), e.g. {"lost_support_s": 0.5}
    task_rules: dict = field(default_factory=dict)

    @torch.no_grad()
    def act(self, obs: torch.Tensor) -> torch.Tensor:
        return self.actor(TensorDict({"policy": obs}, batch_size=[obs.shape[0]]))

    @property
    def target_speed_ratio(self) -> float:
        """Its training's bound on each joint target's step (``TaskConfig.
        target_speed_ratio``, 0 = none): deploy applies the same."""
        return self.task_config().target_speed_ratio

    def task_config(self) -> TaskConfig:
        """The task the policy runs in: its training's, with its rules applied."""
        return replace(TaskConfig.from_dict(self.train_config.get("task", {})),
                       **self.task_rules)


#: the task fields a shipped policy may run under other than as trained: rules of the
#: phase logic, not of what the actor sees or how it is rewarded
RULE_FIELDS = {"lost_support_s": float}
RULES_FORMAT = "brachia-rules"


def read_task_rules(path: Path) -> dict:
    """The task rules in ``path`` (a shipped policy's rules.yaml); {} if there is none."""
    import yaml

    if not path.is_file():
        return {}
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise BrachiaError(f"{path}: not a readable rules file ({type(exc).__name__})") from exc
    if not isinstance(data, dict) or data.get("format") != RULES_FORMAT:
        raise BrachiaError(f"{path}: not a brachia rules file (format: {RULES_FORMAT})")
    task = data.get("task") or {}
    if not isinstance(task, dict):
        raise BrachiaError(f"{path}: 'task' must be a mapping of task fields")
    rules = {}
    for key, value in task.items():
        kind = RULE_FIELDS.get(key)
        if kind is None:
            raise BrachiaError(f"{path}: task.{key} is not a rule a policy may run under "
                               f"(only {', '.join(sorted(RULE_FIELDS))})")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0:
            raise BrachiaError(f"{path}: task.{key} must be a number >= 0, got {value!r}")
        rules[key] = kind(value)
    return rules


def write_task_rules(path: Path, rules: dict) -> None:
    """Write ``rules`` (task field -> value, :data:`RULE_FIELDS`) as a rules file."""
    import yaml

    path.write_text(
        "# task rules this policy runs under instead of its training's "
        "(brachia ship --lost-support-s)\n"
        + yaml.safe_dump({"format": RULES_FORMAT, "version": 1, "task": dict(rules)},
                         sort_keys=False))


def _shown(path: Path) -> Path:
    """``path`` relative to the working folder where it lies under it (as a user types it)."""
    try:
        return Path(path).resolve().relative_to(Path.cwd().resolve())
    except ValueError:
        return Path(path)


def exported_model_error(path: Path) -> BrachiaError | None:
    """For a model exported by ``brachia export`` (a file with a brachia export sidecar
    beside it), the one line that says which file to give instead: the checkpoint it was
    exported from, and the policy's name where it is a shipped one. None for any other
    file. Only deploy runs exported models; eval and the rest read checkpoints."""
    import json

    side = Path(path).with_name(Path(path).name + ".json")
    try:
        sidecar = json.loads(side.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(sidecar, dict) or not str(sidecar.get("sidecar", "")).startswith(
            "brachia-policy-export"):
        return None
    source = (sidecar.get("source") or {}).get("checkpoint")
    source = Path(path).parent / source if source else None  # relative: to the model's folder
    folder = run_of_checkpoint(Path(path).absolute())
    checkpoint = (source if source is not None and source.is_file()
                  else checkpoint_in(run_of_checkpoint(Path(path))))
    give = (f"give the checkpoint {_shown(checkpoint)}" if checkpoint is not None
            else "give the checkpoint it was exported from")
    if folder.parent.resolve() == policies_dir().resolve():  # a shipped policy
        give += f" or the policy name {folder.name!r}"
    return BrachiaError(f"{path} is a model exported by `brachia export` (its sidecar "
                        f"{side.name}), which only `brachia deploy` runs: {give}")


def load_checkpoint(path: Path) -> dict:
    import warnings

    exported = exported_model_error(path)
    if exported is not None:
        raise exported
    unreadable = f"{path}: not a readable brachia checkpoint"
    try:
        with warnings.catch_warnings():  # torch's notes on pickle protocols of foreign files
            warnings.simplefilter("ignore")
            ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError as exc:
        raise BrachiaError(f"{path}: no such checkpoint") from exc
    except pickle.UnpicklingError as exc:
        if "Unsupported global" in str(exc):
            raise BrachiaError(
                f"{unreadable}: it contains pickled objects, "
                "refused because loading them could run code (weights_only)"
            ) from exc
        raise BrachiaError(f"{unreadable} (not a torch file)") from exc
    except EOFError as exc:
        raise BrachiaError(f"{unreadable} (the file ends early: truncated?)") from exc
    except Exception as exc:  # noqa: BLE001 - torch raises many types (and internal
        # messages such as "pop from empty list") for corrupt or foreign files
        zip_damage = "zip archive" in str(exc)
        raise BrachiaError(
            f"{unreadable} ({'truncated or damaged' if zip_damage else 'corrupt or not a'} "
            f"torch file)"
        ) from exc
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise BrachiaError(f"{path}: not a brachia checkpoint (format {CHECKPOINT_FORMAT})")
    return ckpt


def check_finite(path: Path, tensors) -> None:
    """Raise :class:`BrachiaError` naming the first (name, tensor) of ``tensors`` with a
    value that is not finite (NaN or infinite): a damaged or diverged policy."""
    for name, value in tensors:
        if not isinstance(value, torch.Tensor) or not value.is_floating_point():
            continue
        bad = int((~torch.isfinite(value)).sum())
        if bad:
            raise BrachiaError(f"{path}: tensor {name} has {bad} of {value.numel()} values "
                               "that are not finite (NaN or inf): a damaged policy, refused")


def check_runs(policy, robot) -> None:
    """One zero observation through ``policy``: it must run and give one finite action per
    joint, or :class:`BrachiaError` (one line) before anything is enabled."""
    try:
        action = policy.act(torch.zeros(1, ACTOR_DIM))
    except Exception as exc:  # noqa: BLE001 - a model that cannot run is a setup error
        first = (str(exc).strip().splitlines() or [""])[0]
        raise BrachiaError(f"{policy.path}: does not run on a zero observation of "
                           f"{ACTOR_DIM} numbers ({type(exc).__name__}: {first})") from exc
    action = torch.as_tensor(action)
    if tuple(action.shape) != (1, len(robot.joints)):
        raise BrachiaError(f"{policy.path}: gives actions of shape {tuple(action.shape)} for "
                           f"one observation; robot {robot.name!r} needs "
                           f"(1, {len(robot.joints)})")
    if not bool(torch.isfinite(action).all()):
        raise BrachiaError(f"{policy.path}: a zero observation gives actions that are not "
                           "finite (NaN or inf): a damaged policy, refused")


def load_policy(policy: str | Path | None, robot, runs_dir: str | Path | None = None) -> Policy:
    """Load the actor of a brachia checkpoint for ``robot`` (None: the shipped default)."""
    from rsl_rl.models import MLPModel

    path = resolve_checkpoint(policy, runs_dir)
    ckpt = load_checkpoint(path)
    infos = ckpt.get("infos") or {}
    joints = list(infos.get("joint_names", []))
    if joints != list(robot.joint_names):
        raise BrachiaError(
            f"{path}: trained for joints {joints[:3]}... ({len(joints)}), but robot "
            f"{robot.name!r} has {list(robot.joint_names[:3])}... ({len(robot.joint_names)})"
        )
    layout = infos.get("obs_layout", {})
    if layout.get("policy") != ACTOR_DIM:
        raise BrachiaError(
            f"{path}: actor observation has {layout.get('policy')} entries; this brachia "
            f"builds {ACTOR_DIM}"
        )
    cfg = infos.get("train_config", {})
    ppo = cfg.get("ppo", {})
    obs = TensorDict({"policy": torch.zeros(1, ACTOR_DIM)}, batch_size=[1])
    actor = MLPModel(
        obs, {"actor": ["policy"]}, "actor", len(robot.joints),
        hidden_dims=list(ppo.get("actor_hidden", [256, 128, 64])), activation="elu",
        obs_normalization=True,
        distribution_cfg={"class_name": "GaussianDistribution",
                          "init_std": ppo.get("init_std", 0.5)},
    )
    try:
        check_finite(path, ckpt["actor_state_dict"].items())
        actor.load_state_dict(ckpt["actor_state_dict"])
    except (KeyError, RuntimeError, AttributeError) as exc:
        first = str(exc).strip().splitlines()[0]
        raise BrachiaError(f"{path}: actor weights do not fit the network: {first}") from exc
    actor.eval()
    task = cfg.get("task", {})
    return Policy(actor, path, int(ckpt.get("iter", -1)), cfg,
                  float(task.get("action_scale", 0.5)),
                  float(task.get("action_clip", TaskConfig.action_clip)),
                  read_task_rules(run_of_checkpoint(path) / RULES_FILE))


class ExportedPolicy:
    """A policy exported by ``brachia export`` (TorchScript or ONNX) with its sidecar:
    the same ``act`` and ``action_scale`` as :class:`Policy`, for deploy."""

    def __init__(self, path: Path, sidecar: dict, run):
        self.path = path
        self.sidecar = sidecar
        self.action_scale = float(sidecar["action_scale"])
        self.action_clip = float(sidecar.get("action_clip", TaskConfig.action_clip))
        self.target_speed_ratio = float(sidecar.get("target_speed_ratio", 0.0))
        self.iteration = int(sidecar.get("source", {}).get("iteration", -1))
        self.train_config = {"task": {"action_scale": self.action_scale}}
        self._run = run

    @torch.no_grad()
    def act(self, obs: torch.Tensor) -> torch.Tensor:
        return self._run(obs)


def load_exported_policy(path: Path, robot) -> ExportedPolicy:
    import json

    side = path.with_name(path.name + ".json")
    try:
        sidecar = json.loads(side.read_text())
    except OSError as exc:
        raise BrachiaError(f"{path}: exported model without its sidecar {side.name}") from exc
    except json.JSONDecodeError as exc:
        raise BrachiaError(f"{side}: not valid JSON ({exc.msg})") from exc
    if list(sidecar.get("joint_names", [])) != list(robot.joint_names):
        raise BrachiaError(f"{path}: exported for other joints than robot {robot.name!r}")
    for key, size in (("input", ACTOR_DIM), ("output", len(robot.joints))):
        shape = (sidecar.get(key) or {}).get("shape")
        if not isinstance(shape, list) or len(shape) != 2 or shape[1] != size:
            what = "observation" if key == "input" else "action"
            raise BrachiaError(f"{side}: {key} shape {shape}, but robot {robot.name!r} has "
                               f"{size} {what}s per step ([None, {size}])")
    if sidecar.get("format") == "onnx":
        try:
            import onnxruntime
        except ImportError as exc:
            raise BrachiaError("running an ONNX policy needs onnxruntime "
                               "(pip install onnxruntime)") from exc
        session = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"])
        name = session.get_inputs()[0].name

        def run(obs):
            return torch.as_tensor(session.run(None, {name: obs.numpy()})[0])
    else:
        try:
            model = torch.jit.load(str(path), map_location="cpu")
        except Exception as exc:  # noqa: BLE001 - any failure means "not a TorchScript model"
            raise BrachiaError(f"{path}: not a TorchScript model ({type(exc).__name__})") from exc
        model.eval()
        check_finite(path, [*model.named_parameters(), *model.named_buffers()])
        run = model
    return ExportedPolicy(path, sidecar, run)


def load_deploy_policy(policy: str | Path, robot, runs_dir: str | Path | None = None):
    """A checkpoint (file, run directory, run name) or a model exported by ``brachia
    export`` (recognised by its ``<model>.json`` sidecar)."""
    path = Path(policy)
    if path.is_file() and path.with_name(path.name + ".json").is_file():
        loaded = load_exported_policy(path, robot)
    else:
        loaded = load_policy(policy, robot, runs_dir)
    check_runs(loaded, robot)
    return loaded
