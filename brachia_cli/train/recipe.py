"""Training recipes: a run's stages as data (``format: brachia-recipe``, docs/training.md).

A recipe lists stages. Each names its task file and reward file, which of the reward
file's two weight columns it trains with, how long it runs (an iteration count, or a stop
rule on a logged metric with a cap), its PPO settings, and what it carries over from the
stage before (networks, normalisers, optimiser, curriculum). ``brachia train --recipe
NAME|FILE`` runs every stage in one run folder (brachia_cli/train/run.py).

The bundled recipes are ``recipes/*.yaml``. A stage's task and reward files are paths
relative to the recipe file, or the names of bundled files (``recipes/``, then
``task/configs/``, with or without ``.yaml``).

:func:`load_recipe` reads a file and checks every field; :meth:`Recipe.to_dict` is the
resolved recipe a run records in its config.yaml, every stage's task and reward config
written out, and :meth:`Recipe.from_dict` reads that record back, so a run resumes from
its own record whatever the files say by then.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from brachia_cli.errors import BrachiaError, read_yaml
from brachia_cli.task.config import TaskConfig, load_task_config
from brachia_cli.task.rewards import DEFAULT_REWARDS, parse_reward_config

FORMAT = "brachia-recipe"
VERSION = 1
RECIPES_DIR = Path(__file__).resolve().parent / "recipes"
#: where a stage's task or reward file given by name is looked for, in order
BUNDLED_CONFIG_DIRS = (RECIPES_DIR, DEFAULT_REWARDS.parent)
#: what a stage may carry over from the stage before it
CARRY = ("networks", "normalizers", "optimizer", "curriculum")
#: the ``brachia train`` options a recipe may give defaults for (the option, when given, wins)
DEFAULT_OPTIONS = {"engine": str, "num_envs": int}
#: the PPO settings a stage may set, and the PPOConfig field each sets
PPO_FIELDS = {"learning_rate": "learning_rate", "lr_schedule": "schedule",
              "entropy_coef": "entropy_coef", "init_std": "init_std"}
LR_SCHEDULES = ("adaptive", "fixed")
RECIPE_FIELDS = ("format", "version", "description", "defaults", "stages")
STAGE_FIELDS = ("name", "task", "rewards", "reward_stage", "iterations", "until",
                "max_iterations", *PPO_FIELDS, "reset_std", "carry", "keep_best", "engine")
UNTIL_FIELDS = ("metric", "at_least", "over")
#: a stage's ``keep_best``: evaluate the hardware start every ``every`` iterations
#: (``episodes`` trials of ``seconds`` on ``course``) and keep the best checkpoint as
#: ``checkpoints/best.pt`` (brachia_cli/train/start_eval.py); the defaults of the others
KEEP_BEST_DEFAULTS = {"episodes": 10, "seconds": 30.0, "course": "flat400"}
#: ``engines`` (optional): the engines the trials run in, the worst one's bars counting
#: (default: the run's engine)
KEEP_BEST_FIELDS = ("every", *KEEP_BEST_DEFAULTS, "engines")
#: the metrics.jsonl keys a stop rule may read: a number, a list of the five waypoints'
#: numbers (``waypoint_pass_rate.w3``), or a mapping (``episode.bars_reached``,
#: ``start_eval.bars_reached_mean``)
SCALAR_METRICS = ("bars_reached", "mean_reward", "mean_episode_length", "learning_rate")
WAYPOINT_METRICS = ("waypoint_pass_rate", "waypoint_pass_rate_now", "waypoint_threshold")
MAPPING_METRICS = ("episode", "start_eval")
#: a stage's name: it names files when a policy is shipped (brachia ship)
STAGE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


def metric_value(record: dict, metric: str) -> float | None:
    """The number ``metric`` (a dotted path, e.g. ``episode.bars_reached`` or
    ``waypoint_pass_rate.w2``) names in one metrics.jsonl line; None where the line has
    none (no episode ended that iteration, no hardware-start evaluation)."""
    value = record
    for part in metric.split("."):
        if isinstance(value, dict):
            value = value.get(part)
        elif isinstance(value, list) and re.fullmatch(r"w[1-9]", part) \
                and int(part[1:]) <= len(value):
            value = value[int(part[1:]) - 1]
        else:
            return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        return None
    return float(value)


@dataclass(frozen=True)
class StopRule:
    """A stage ends once the mean of ``metric`` over its last ``over`` logged values
    (iterations that logged none are skipped) is at least ``at_least``."""

    metric: str
    at_least: float
    over: int

    def holds(self, window: list[float]) -> bool:
        """Whether the rule holds on a stage's logged values, oldest first."""
        return len(window) >= self.over and \
            sum(window[-self.over:]) / self.over >= self.at_least

    def describe(self) -> str:
        return f"until {self.metric} >= {self.at_least:g} over {self.over}"


@dataclass(frozen=True)
class Stage:
    """One stage of a recipe, its files read (see the module doc)."""

    name: str
    task: TaskConfig = field(default_factory=TaskConfig)
    #: the reward file's contents as read (its "{reward}" filled in at training, with
    #: ``brachia train --reward``)
    rewards: dict = field(default_factory=dict)
    reward_stage: int = 1  # the reward file's weight column
    iterations: int | None = None  # None with ``until``; None without: open (no end)
    until: StopRule | None = None
    max_iterations: int | None = None  # with ``until``
    #: PPO settings the stage gives (PPO_FIELDS' keys); PPOConfig's defaults otherwise
    ppo: dict = field(default_factory=dict)
    #: with carried networks, set the action noise std to ``init_std`` (else capped there)
    reset_std: bool = False
    carry: tuple[str, ...] = ()
    #: evaluate the hardware start during the stage and keep the best checkpoint
    #: (KEEP_BEST_FIELDS, every one given); None: the run's --eval-every, if any
    keep_best: dict | None = None
    #: the engine (or mix, ``mujoco=3+pybullet=1``) this stage trains in; None: the run's
    #: (``--engine``, else the recipe's default)
    engine: str | None = None
    task_file: str | None = None  # as the recipe names them; None: the defaults
    rewards_file: str | None = None
    #: where the reward file was found (a run's config.yaml names it as reward_config)
    rewards_path: str | None = None

    @property
    def most_iterations(self) -> int | None:
        """The most iterations it can run (None: open-ended)."""
        return self.max_iterations if self.until is not None else self.iterations

    def length_text(self) -> str:
        if self.until is not None:
            return f"{self.until.describe()}, at most {self.max_iterations}"
        return "open" if self.iterations is None else str(self.iterations)

    def to_dict(self) -> dict:
        out = {"name": self.name, "task_file": self.task_file,
               "task": _plain(self.task.to_dict()), "rewards_file": self.rewards_file,
               "rewards_path": self.rewards_path, "rewards": _plain(self.rewards),
               "reward_stage": self.reward_stage}
        out.update(_length_spec(self))
        out.update(ppo=dict(self.ppo), reset_std=self.reset_std, carry=list(self.carry))
        if self.keep_best is not None:  # absent otherwise: runs recorded before the field
            out["keep_best"] = dict(self.keep_best)
        if self.engine is not None:  # the same
            out["engine"] = self.engine
        return out

    @classmethod
    def from_dict(cls, data: dict) -> Stage:
        until = data.get("until")
        return cls(name=data["name"], task=TaskConfig.from_dict(data.get("task") or {}),
                   rewards=dict(data.get("rewards") or {}),
                   reward_stage=int(data.get("reward_stage", 1)),
                   iterations=data.get("iterations"),
                   until=StopRule(until["metric"], float(until["at_least"]),
                                  int(until["over"])) if until else None,
                   max_iterations=data.get("max_iterations"), ppo=dict(data.get("ppo") or {}),
                   reset_std=bool(data.get("reset_std", False)),
                   carry=tuple(data.get("carry") or ()),
                   keep_best=dict(data["keep_best"]) if data.get("keep_best") else None,
                   engine=data.get("engine"),
                   task_file=data.get("task_file"),
                   rewards_file=data.get("rewards_file"),
                   rewards_path=data.get("rewards_path"))


@dataclass(frozen=True)
class Recipe:
    name: str
    stages: tuple[Stage, ...]
    description: str = ""
    #: defaults for DEFAULT_OPTIONS (the command's option, when given, wins)
    defaults: dict = field(default_factory=dict)
    source: str = "<memory>"

    @property
    def most_iterations(self) -> int | None:
        lengths = [s.most_iterations for s in self.stages]
        return None if None in lengths else sum(lengths)

    def to_dict(self) -> dict:
        return {"name": self.name, "source": self.source, "description": self.description,
                "defaults": dict(self.defaults),
                "stages": [s.to_dict() for s in self.stages]}

    @classmethod
    def from_dict(cls, data: dict) -> Recipe:
        return cls(name=data["name"], stages=tuple(Stage.from_dict(s) for s in data["stages"]),
                   description=data.get("description", ""),
                   defaults=dict(data.get("defaults") or {}),
                   source=data.get("source", "<memory>"))

    def same_training(self, other: Recipe) -> bool:
        """Whether the two train alike: the same stages, every file's contents included
        (the files' names and places, and the description, aside)."""
        def content(recipe):
            return [{k: v for k, v in s.to_dict().items()
                     if k not in ("task_file", "rewards_file", "rewards_path")}
                    for s in recipe.stages]
        return content(self) == content(other)


def _length_spec(stage) -> dict:
    """A stage's length as a recipe file writes it: ``iterations``, or ``until`` and its
    ``max_iterations``."""
    if stage.until is None:
        return {"iterations": stage.iterations}
    return {"until": {"metric": stage.until.metric, "at_least": stage.until.at_least,
                      "over": stage.until.over},
            "max_iterations": stage.max_iterations}


def _plain(data):
    """``data`` as YAML and JSON give it back: tuples as lists."""
    return json.loads(json.dumps(data))


# --------------------------------------------------------------------------- files


def bundled_recipes() -> list[str]:
    """The names of the recipes brachia ships (``brachia info recipes``)."""
    return sorted(p.stem for p in RECIPES_DIR.glob("*.yaml"))


def resolve_recipe(name_or_path: str | Path) -> Recipe:
    """A recipe file, or a bundled recipe by name; an unknown one is a one-line error
    listing the bundled names."""
    path = Path(name_or_path)
    if path.is_file():
        return load_recipe(path)
    bundled = RECIPES_DIR / f"{name_or_path}.yaml"
    if Path(str(name_or_path)).name == str(name_or_path) and bundled.is_file():
        return load_recipe(bundled, name=str(name_or_path))
    raise BrachiaError(f"--recipe {name_or_path}: no such recipe file, and no bundled recipe "
                       f"of that name (bundled: {', '.join(bundled_recipes())})")


def load_recipe(path: str | Path, name: str | None = None) -> Recipe:
    """Read and check a recipe file: a malformed one is a one-line error naming the file
    and the field."""
    path = Path(path)
    return parse_recipe(read_yaml(path, "recipe"), str(path), path.parent,
                        name or path.stem)


def parse_recipe(data, source: str, folder: Path, name: str) -> Recipe:
    """A :class:`Recipe` from a recipe file's contents; ``folder``: where its relative
    paths start."""

    def fail(msg: str):
        raise BrachiaError(f"{source}: {msg}")

    if not isinstance(data, dict) or data.get("format") != FORMAT:
        fail(f"not a brachia recipe (expected 'format: {FORMAT}')")
    if data.get("version") != VERSION:
        fail(f"field 'version': {data.get('version')!r} is not supported (supported: "
             f"{VERSION})")
    _refuse_unknown(data, RECIPE_FIELDS, "", fail)
    description = data.get("description", "")
    if not isinstance(description, str):
        fail("field 'description': must be text")
    defaults = data.get("defaults") or {}
    if not isinstance(defaults, dict):
        fail("field 'defaults': must be a mapping of option defaults (engine, num_envs)")
    for key, value in defaults.items():
        kind = DEFAULT_OPTIONS.get(key)
        if kind is None:
            fail(f"field 'defaults.{key}': not an option a recipe gives (choices: "
                 f"{', '.join(DEFAULT_OPTIONS)})")
        if not isinstance(value, kind) or isinstance(value, bool) \
                or (kind is int and value < 1) or (kind is str and not value):
            fail(f"field 'defaults.{key}': {value!r} must be "
                 + ("a whole number >= 1" if kind is int else "a name"))
    stages = data.get("stages")
    if not isinstance(stages, list) or not stages:
        fail("field 'stages': must be a non-empty list of stages")
    parsed: list[Stage] = []
    for i, spec in enumerate(stages):
        parsed.append(_parse_stage(spec, i, parsed, fail, folder))
    return Recipe(name, tuple(parsed), description.strip(), dict(defaults), source)


def _parse_stage(spec, i: int, before: list[Stage], fail, folder: Path) -> Stage:
    where = f"stage {i + 1}"
    if not isinstance(spec, dict):
        fail(f"{where}: must be a mapping with name, rewards and iterations (or until)")
    _refuse_unknown(spec, STAGE_FIELDS, f"{where}: ", fail)
    name = spec.get("name")
    if not isinstance(name, str) or not STAGE_NAME.fullmatch(name):
        fail(f"{where}: field 'name': {name!r} must be a name of letters, digits, '-', "
             "'_' or '.'")
    if any(s.name == name for s in before):
        fail(f"{where}: field 'name': {name!r} names an earlier stage too")
    where = f"stage {i + 1} ({name})"

    def whole(key: str, value, least: int = 1) -> int:
        if not isinstance(value, int) or isinstance(value, bool) or value < least:
            fail(f"{where}: field '{key}': {value!r} must be a whole number >= {least}")
        return value

    def number(key: str, value, positive: bool = False) -> float:
        if not isinstance(value, int | float) or isinstance(value, bool) \
                or not math.isfinite(value) or value < 0 or (positive and value == 0):
            fail(f"{where}: field '{key}': {value!r} must be a number "
                 + ("> 0" if positive else ">= 0"))
        return float(value)

    task, task_file = TaskConfig(), spec.get("task")
    if task_file is not None:
        path = _find(task_file, folder, f"{where}: field 'task'", fail)
        try:
            task = load_task_config(path)
        except BrachiaError as exc:
            fail(f"{where}: field 'task': {exc}")
    rewards_file = spec.get("rewards")
    rewards_path = DEFAULT_REWARDS if rewards_file is None else \
        _find(rewards_file, folder, f"{where}: field 'rewards'", fail)
    try:
        rewards = read_yaml(rewards_path, "reward config")
        parse_reward_config(rewards, str(rewards_path))  # checked now, not at its stage
    except BrachiaError as exc:
        fail(f"{where}: field 'rewards': {exc}")
    reward_stage = spec.get("reward_stage", 1)
    if reward_stage not in (1, 2) or isinstance(reward_stage, bool):
        fail(f"{where}: field 'reward_stage': {reward_stage!r} must be 1 or 2 (the reward "
             "file's weight column)")

    iterations, until, most = spec.get("iterations"), spec.get("until"), None
    if (iterations is None) == (until is None):
        fail(f"{where}: give 'iterations' or 'until' (with 'max_iterations'), one of them")
    if iterations is not None:
        iterations = whole("iterations", iterations)
        if "max_iterations" in spec:
            fail(f"{where}: field 'max_iterations': only with 'until'")
    else:
        if not isinstance(until, dict) or set(until) != set(UNTIL_FIELDS):
            fail(f"{where}: field 'until': must be a mapping of {', '.join(UNTIL_FIELDS)}, "
                 f"got {until!r}")
        metric = until["metric"]
        if not isinstance(metric, str) or not _known_metric(metric):
            fail(f"{where}: field 'until.metric': {metric!r} is not a logged metric; "
                 f"choices: {', '.join(SCALAR_METRICS)}, {', '.join(WAYPOINT_METRICS)}"
                 f" with .w1 to .w5, {', '.join(MAPPING_METRICS)} with .KEY")
        at_least = until["at_least"]
        if not isinstance(at_least, int | float) or isinstance(at_least, bool) \
                or not math.isfinite(at_least):
            fail(f"{where}: field 'until.at_least': {at_least!r} must be a number")
        over = whole("until.over", until["over"])
        if "max_iterations" not in spec:
            fail(f"{where}: field 'max_iterations': a stage with 'until' needs its cap")
        most = whole("max_iterations", spec["max_iterations"])
        if most < over:
            fail(f"{where}: field 'max_iterations': {most} is less than until.over ({over}): "
                 "the rule could never hold")
        until = StopRule(metric, float(at_least), over)

    ppo = {}
    for key in ("learning_rate", "init_std"):
        if key in spec:
            ppo[key] = number(key, spec[key], positive=True)
    if "entropy_coef" in spec:
        ppo["entropy_coef"] = number("entropy_coef", spec["entropy_coef"])
    if "lr_schedule" in spec:
        if spec["lr_schedule"] not in LR_SCHEDULES:
            fail(f"{where}: field 'lr_schedule': {spec['lr_schedule']!r} must be one of "
                 f"{', '.join(LR_SCHEDULES)}")
        ppo["lr_schedule"] = spec["lr_schedule"]
        if spec["lr_schedule"] == "fixed" and "learning_rate" not in spec:
            fail(f"{where}: field 'lr_schedule': fixed needs the stage's 'learning_rate'")
    reset_std = spec.get("reset_std", False)
    if not isinstance(reset_std, bool):
        fail(f"{where}: field 'reset_std': {reset_std!r} must be true or false")

    carry = spec.get("carry", [] if not before else list(CARRY))
    if not isinstance(carry, list) or not all(isinstance(c, str) for c in carry):
        fail(f"{where}: field 'carry': must be a list, a subset of {', '.join(CARRY)}")
    bad = [c for c in carry if c not in CARRY]
    if bad or len(set(carry)) != len(carry):
        fail(f"{where}: field 'carry': {carry!r} must be a subset of {', '.join(CARRY)}, "
             "each once")
    if carry and not before:
        fail(f"{where}: field 'carry': the first stage has no stage before it to carry from")
    if "optimizer" in carry and "networks" not in carry:
        fail(f"{where}: field 'carry': the optimizer's state is of the networks' weights; "
             "carry networks too")
    if reset_std and "networks" not in carry:
        fail(f"{where}: field 'reset_std': only with carried networks (fresh ones start "
             "at init_std)")
    keep_best = None
    if "keep_best" in spec:
        given = spec["keep_best"]
        if not isinstance(given, dict) or "every" not in given:
            fail(f"{where}: field 'keep_best': must be a mapping with 'every' (and "
                 f"optionally {', '.join(KEEP_BEST_DEFAULTS)}), got {given!r}")
        _refuse_unknown(given, KEEP_BEST_FIELDS, f"{where}: field 'keep_best': ", fail)
        keep_best = {**KEEP_BEST_DEFAULTS, **given}
        keep_best["every"] = whole("keep_best.every", keep_best["every"])
        keep_best["episodes"] = whole("keep_best.episodes", keep_best["episodes"])
        keep_best["seconds"] = number("keep_best.seconds", keep_best["seconds"], positive=True)
        if not isinstance(keep_best["course"], str) or not keep_best["course"]:
            fail(f"{where}: field 'keep_best.course': {keep_best['course']!r} must be a "
                 "course's name or file")
        if "engines" in keep_best:
            from brachia_cli import plugins

            known, engines = plugins.available("engines"), keep_best["engines"]
            if not isinstance(engines, list) or not engines or \
                    not all(isinstance(e, str) and e in known for e in engines) or \
                    len(set(engines)) != len(engines):
                fail(f"{where}: field 'keep_best.engines': {engines!r} must be a list of "
                     f"engines, each once (choices: {', '.join(known)})")
    engine = spec.get("engine")
    if engine is not None:
        engine = _engine(engine, f"{where}: field 'engine'", fail)
    return Stage(name=name, task=task, rewards=rewards, reward_stage=reward_stage,
                 iterations=iterations, until=until, max_iterations=most, ppo=ppo,
                 reset_std=reset_std, carry=tuple(c for c in CARRY if c in carry),
                 keep_best=keep_best, engine=engine,
                 task_file=task_file, rewards_file=rewards_file,
                 rewards_path=str(rewards_path))


def _engine(value, where: str, fail) -> str:
    """A stage's engine: an engine plugin's name or a mix of them."""
    from brachia_cli.engines.mixed import check_engine

    if not isinstance(value, str) or not value:
        fail(f"{where}: {value!r} must be an engine or a mix (e.g. mujoco=3+pybullet=1)")
    try:
        check_engine(value)
    except BrachiaError as exc:
        fail(f"{where}: {exc}")
    return value


def _refuse_unknown(given: dict, allowed, prefix: str, fail) -> None:
    """One line naming the fields of ``given`` that are not ``allowed``, if any."""
    unknown = sorted(set(given) - set(allowed), key=str)
    if unknown:
        fail(f"{prefix}unknown field(s) {', '.join(map(str, unknown))}; choices: "
             f"{', '.join(allowed)}")


def _known_metric(metric: str) -> bool:
    head, *rest = metric.split(".")
    if head in SCALAR_METRICS:
        return not rest
    if head in WAYPOINT_METRICS:
        return len(rest) == 1 and re.fullmatch(r"w[1-5]", rest[0]) is not None
    return head in MAPPING_METRICS and len(rest) == 1 and bool(rest[0])


def _find(value, folder: Path, where: str, fail) -> Path:
    """A stage's task or reward file: a path (absolute, or relative to the recipe's
    folder), else a bundled file of that name."""
    if not isinstance(value, str) or not value:
        fail(f"{where}: {value!r} must be a file's path or a bundled file's name")
    path = Path(value)
    candidates = [path] if path.is_absolute() else [folder / path]
    if not path.is_absolute() and path.name == value:
        stem = value.removesuffix(".yaml")
        candidates += [d / f"{stem}.yaml" for d in BUNDLED_CONFIG_DIRS]
    found = next((c for c in candidates if c.is_file()), None)
    if found is None:
        bundled = sorted({p.stem for d in BUNDLED_CONFIG_DIRS for p in d.glob("*.yaml")}
                         - set(bundled_recipes()))
        fail(f"{where}: {value!r}: no such file (looked at {candidates[0]}), and no bundled "
             f"file of that name (bundled: {', '.join(bundled)})")
    return found


def write_recipe(folder: Path, recipe: Recipe) -> Path:
    """``recipe`` as files in ``folder``: ``recipe.yaml`` and each stage's task and
    reward file beside it, as the run resolved them; returns the recipe file's path.
    ``brachia train --recipe`` that file trains as the run did."""
    folder.mkdir(parents=True, exist_ok=True)
    stages = []
    for k, stage in enumerate(recipe.stages, start=1):
        task_name = f"{k}-{stage.name}-task.yaml"
        rewards_name = f"{k}-{stage.name}-rewards.yaml"
        task_from = stage.task_file or "the task defaults"
        (folder / task_name).write_text(
            f"# stage {k} ({stage.name})'s task as the run resolved it ({task_from})\n"
            + yaml.safe_dump({"format": "brachia-task", "version": 1,
                              "task": _plain(stage.task.to_dict())}, sort_keys=False))
        (folder / rewards_name).write_text(
            f"# stage {k} ({stage.name})'s reward config as the run read it "
            f"({stage.rewards_file or 'the bundled Table III weights'})\n"
            + yaml.safe_dump(_plain(stage.rewards), sort_keys=False))
        spec = {"name": stage.name, "task": task_name, "rewards": rewards_name,
                "reward_stage": stage.reward_stage}
        spec.update(_length_spec(stage))
        spec.update({key: stage.ppo[key] for key in PPO_FIELDS if key in stage.ppo})
        if stage.reset_std:
            spec["reset_std"] = True
        if k > 1:
            spec["carry"] = list(stage.carry)
        if stage.keep_best is not None:
            spec["keep_best"] = dict(stage.keep_best)
        if stage.engine is not None:
            spec["engine"] = stage.engine
        stages.append(spec)
    path = folder / "recipe.yaml"
    body = {"format": FORMAT, "version": VERSION, "description": recipe.description,
            **({"defaults": recipe.defaults} if recipe.defaults else {}), "stages": stages}
    path.write_text(f"# the recipe `{recipe.name}` as the run resolved it ({recipe.source})\n"
                    + yaml.safe_dump(body, sort_keys=False))
    return path
