"""Training courses drawn per env and per reset, their difficulty set by a curriculum.

Each env has a *level* in ``0 .. levels - 1``. At every hanging reset in training the env
gets a new course from a ``brachia.courses`` generator (``CourseCurriculumConfig.
generator``; the built-in ``varied`` unless a config names another), drawn at its level:
the path's turn per bar and climb per bar are uniform in ``+-share x`` their top-level
bound, the nominal spacing in ``bar_spacing +- share x spacing``, and the per-bar noise
(interval, height, yaw) between its level-0 and top-level values, where ``share`` is
``level / (levels - 1)``. The bar diameter is not a difficulty (the hook's 60 mm opening
takes every bar in the range): each env draws one, uniform over the range, when the run
starts and keeps it for all its courses, since PyBullet cannot resize a bar once built.

The levels move as legged_gym moves its terrain levels: an env whose episode reached at
least ``promote`` of the bars ahead of its start goes up one level; one whose episode
ended in a failure having reached less than ``demote`` of them goes down one; an env
that passes the top level goes to a random level, so the top does not empty the lower
ones. Envs start uniform in ``0 .. start_level``.

A generator used here takes the keyword parameters :meth:`CourseCurriculum.params`
gives (``num_bars``, ``spacing``, ``height``, ``turn``, ``climb``, ``spacing_noise``,
``height_noise``, ``yaw_noise``, ``bar_diameter``, ``seed``, ``name``: those of the
built-in ``varied``); a third-party generator for the curriculum takes the same.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from brachia_cli import plugins
from brachia_cli.course.model import Course
from brachia_cli.errors import BrachiaError

#: the lowest bar's height (m): the robot hangs about 1 m below its bar, and the floor
#: must stay below its feet on a course that descends
LOWEST_BAR_M = 2.0


@dataclass(frozen=True)
class CourseCurriculumConfig:
    """The training courses' distribution and its curriculum (the module docstring).
    ``levels`` 0 (the default) is off: each env keeps the one perturbed straight course
    it was built with (:func:`brachia_cli.task.env.training_courses`)."""

    levels: int = 0
    generator: str = "varied"
    start_level: int = 0
    #: rad, the top level's bound on |turn per bar|; circular36 turns 10 deg per bar
    turn_per_bar: float = math.radians(12.0)
    #: rad, the top level's bound on |climb per bar| (a steady slope up or down);
    #: incline5 climbs 5 deg
    climb_per_bar: float = math.radians(8.0)
    #: m, the top level's bound on the nominal spacing's offset from ``bar_spacing``
    spacing: float = 0.05
    #: (level 0, top level): per-bar uniform noise; level 0 is the SPEC's perturbation,
    #: the top level the paper's perturbed-course bounds and past them
    interval_noise: tuple[float, float] = (0.02, 0.03)  # m
    height_noise: tuple[float, float] = (0.04, 0.06)  # m
    yaw_noise: tuple[float, float] = (0.2, 0.3)  # rad
    #: m, each env's bar diameter, uniform, drawn once per env
    diameter: tuple[float, float] = (0.025, 0.040)
    #: share of the bars ahead of the start reached in an episode: up a level. A 20 s
    #: episode on 12 bars has 9-11 ahead; the shipped default makes about 8 in 20 s on
    #: flat400 (25 a minute), so 0.6 (6-7 bars) is a traverse a good policy makes
    promote: float = 0.6
    demote: float = 0.3  # a failed episode with less than this share: down a level

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> CourseCurriculumConfig:
        data = {k: tuple(v) if isinstance(v, list) else v for k, v in dict(data).items()}
        return cls(**data)


def check_course_curriculum(cfg: CourseCurriculumConfig, where: str) -> None:
    """A one-line error naming the field that is out of range."""
    def bad(name, message):
        return BrachiaError(f"{where} 'course_curriculum.{name}': {getattr(cfg, name)!r} "
                            f"{message}")

    def number(value) -> bool:
        return isinstance(value, (int, float)) and not isinstance(value, bool) \
            and math.isfinite(value)

    for name in ("levels", "start_level"):
        value = getattr(cfg, name)
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            raise bad(name, "must be a whole number >= 0")
    if cfg.levels and cfg.start_level >= cfg.levels:
        raise bad("start_level", f"must be below levels ({cfg.levels})")
    for name in ("turn_per_bar", "climb_per_bar", "spacing"):
        if not number(getattr(cfg, name)) or getattr(cfg, name) < 0:
            raise bad(name, "must be a number >= 0")
    if cfg.climb_per_bar >= math.radians(45.0):
        raise bad("climb_per_bar", "must be under 45 degrees (0.785 rad)")
    for name in ("interval_noise", "height_noise", "yaw_noise", "diameter"):
        pair = getattr(cfg, name)
        if not (isinstance(pair, tuple) and len(pair) == 2 and all(map(number, pair))
                and 0 <= pair[0] <= pair[1]):
            raise bad(name, "must be [low, high] with 0 <= low <= high")
    if cfg.diameter[0] <= 0:
        raise bad("diameter", "must be positive (m)")
    for name in ("promote", "demote"):
        if not number(getattr(cfg, name)) or not 0 <= getattr(cfg, name) <= 1:
            raise bad(name, "must be a share in [0, 1]")
    if cfg.demote > cfg.promote:
        raise bad("demote", f"must not exceed promote ({cfg.promote})")
    if cfg.levels and cfg.generator not in plugins.available("courses"):
        raise bad("generator", "is not a course generator; available: "
                  + ", ".join(plugins.available("courses")))


class CourseCurriculum:
    """Each env's level, the courses drawn at it, and the levels' moves."""

    def __init__(self, cfg: CourseCurriculumConfig, num_envs: int, num_bars: int,
                 bar_spacing: float, seed: int):
        self.cfg = cfg
        self.num_bars, self.bar_spacing = num_bars, bar_spacing
        self.rng = np.random.default_rng([seed, 0xC0D5E])
        self.generate = plugins.load("courses", cfg.generator)
        self.levels = self.rng.integers(0, cfg.start_level + 1, num_envs)
        self.diameters = self.rng.uniform(*cfg.diameter, num_envs)  # (N,) m, per env
        self.draws = 0  # courses drawn so far (each course's seed)
        self.moves = {"up": 0, "down": 0, "top": 0}  # since the last log

    @property
    def top(self) -> int:
        return self.cfg.levels - 1

    def share(self, level: int) -> float:
        return level / self.top if self.top > 0 else 1.0

    def params(self, level: int, diameter: float | None = None) -> dict:
        """The generator's keyword parameters for one course at ``level`` (random), its
        bars ``diameter`` m thick (default: drawn from the range)."""
        c, r, f = self.cfg, self.rng, self.share(level)
        between = lambda pair: pair[0] + f * (pair[1] - pair[0])  # noqa: E731
        spacing = self.bar_spacing + f * c.spacing * r.uniform(-1.0, 1.0)
        climb = f * c.climb_per_bar * r.uniform(-1.0, 1.0)
        # a descending course starts high enough that its last bar is at about
        # LOWEST_BAR_M (the spacing noise moves it by a few cm)
        drop = max(0.0, -math.tan(climb)) * spacing * (self.num_bars - 1)
        self.draws += 1
        return {
            "num_bars": self.num_bars, "spacing": spacing, "height": LOWEST_BAR_M + drop,
            "turn": f * c.turn_per_bar * r.uniform(-1.0, 1.0),
            "climb": climb,
            "spacing_noise": between(c.interval_noise),
            "height_noise": between(c.height_noise),
            "yaw_noise": between(c.yaw_noise),
            "bar_diameter": r.uniform(*c.diameter) if diameter is None else float(diameter),
            "seed": int(self.rng.integers(2**31)),
            "name": f"curriculum-l{level}-{self.draws}",
        }

    def draw(self, env_ids) -> list[Course]:
        """A new course for each env in ``env_ids``, at its level, of its diameter."""
        return [self.generate(**self.params(int(self.levels[e]), self.diameters[e]))
                for e in env_ids]

    def update(self, env_ids, bars_reached, bars_ahead, failed) -> None:
        """Move the levels of envs whose episodes just ended: ``bars_reached``,
        ``bars_ahead`` (the bars ahead of each start) and ``failed`` are (k,) arrays."""
        ids = np.asarray(env_ids, dtype=int)
        share = np.asarray(bars_reached, float) / np.maximum(np.asarray(bars_ahead, float), 1)
        up = share >= self.cfg.promote
        down = np.asarray(failed, bool) & (share < self.cfg.demote) & ~up
        old = self.levels[ids]
        levels = old + up.astype(int) - down.astype(int)
        passed_top = levels > self.top
        levels[passed_top] = self.rng.integers(0, self.top + 1, int(passed_top.sum()))
        self.levels[ids] = np.clip(levels, 0, self.top)
        self.moves["up"] += int((up & ~passed_top).sum())
        self.moves["down"] += int((down & (old > 0)).sum())
        self.moves["top"] += int(passed_top.sum())

    def record(self) -> dict:
        """The level distribution for the run's metrics line: each level's share of the
        envs (``course_levels``), their mean level, and the moves since the last record
        (``course_moves``: up, down, sent back from the top)."""
        counts = np.bincount(self.levels, minlength=self.cfg.levels) / len(self.levels)
        out = {"course_levels": counts.tolist(),
               "course_level_mean": float(self.levels.mean()),
               "course_moves": dict(self.moves)}
        self.moves = dict.fromkeys(self.moves, 0)
        return out

    def state_dict(self) -> dict:
        return {"levels": self.levels.tolist(), "diameters": self.diameters.tolist(),
                "draws": self.draws, "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict) -> None:
        levels = np.asarray(state["levels"], dtype=int)
        if levels.shape != self.levels.shape:
            raise BrachiaError(f"course curriculum: the checkpoint has {len(levels)} envs' "
                               f"levels, this run {len(self.levels)}")
        self.levels = np.clip(levels, 0, self.top)
        # the engine was built with this run's diameters (drawn from the same seed)
        self.diameters = np.asarray(state.get("diameters", self.diameters), dtype=float)
        self.draws = int(state["draws"])
        self.rng.bit_generator.state = state["rng"]
