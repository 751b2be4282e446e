"""Built-in course generators (entry-point group ``brachia.courses``).

A generator is a function ``fn(**params) -> Course`` with keyword parameters and defaults.
The course it returns records ``generator = {"name": ..., "params": {...all params...}}`` so
``brachia design-course`` can write the file that says how to make it again.

Geometry (SPEC "Monkey bars and courses"; frame and yaw convention in
:mod:`brachia_cli.course.model`): bar 0 is the start bar at x = y = 0 with yaw 0, the robot
travels along +x, ``height`` is the height of the bar axis. Coordinates are rounded to 1 µm
so the files stay readable; the rounding is far below any physical tolerance.
"""

from __future__ import annotations

import functools
import inspect
import math
import numbers
import random

from brachia_cli.course.model import Bar, Course
from brachia_cli.errors import BrachiaError

_MODEL_BAR = Bar(center=(0.0, 0.0, 0.0))  # bar sizes come from the model, not from here

#: SPEC randomization of the perturbed course (uniform, ± these)
INTERVAL_NOISE = 0.02  # m, bar-to-bar interval
HEIGHT_NOISE = 0.04  # m, bar height
YAW_NOISE = 0.2  # rad, relative to the forward direction


def _round(value: float) -> float:
    return round(value, 6) + 0.0  # + 0.0 turns -0.0 into 0.0


def _yaw(angle: float) -> float:
    """Wrap to [-pi, pi]; rounding must not push it past the file format's bound."""
    return min(math.pi, max(-math.pi, _round(math.remainder(angle, math.tau))))


def _invalid(generator: str, param: str, message: str, value) -> BrachiaError:
    return BrachiaError(
        f"course generator {generator!r}: parameter {param!r}: {message}, got {value!r}"
    )


def _course_generator(fn):
    """Check ``fn``'s keyword parameters by the type of their defaults; record them.

    Unknown names and wrong types raise :class:`BrachiaError` naming the generator, the
    parameter and the accepted parameters. Ints are accepted where a float is expected.
    """
    name = fn.__name__
    defaults = {p.name: p.default for p in inspect.signature(fn).parameters.values()}
    accepted = ", ".join(defaults)

    @functools.wraps(fn)
    def generate(**params) -> Course:
        for key in params:
            if key not in defaults:
                raise BrachiaError(
                    f"course generator {name!r}: unknown parameter {key!r}; accepted: {accepted}"
                )
        checked = {}
        for key, default in defaults.items():
            value = params.get(key, default)
            if isinstance(default, bool):
                ok = isinstance(value, bool)
                kind = "true or false"
            elif isinstance(default, int):
                ok = isinstance(value, int) and not isinstance(value, bool)
                kind = "an integer"
            elif isinstance(default, float):
                ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
                kind = "a number"
                if ok:
                    value = float(value)
                    ok = math.isfinite(value)
                    kind = "a finite number"
            else:
                ok = isinstance(value, str)
                kind = "text"
            if not ok:
                raise BrachiaError(
                    f"course generator {name!r}: parameter {key!r} must be {kind}, got "
                    f"{value!r} ({type(value).__name__}); accepted: {accepted}"
                )
            checked[key] = value
        course = fn(**checked)
        return Course(
            name=course.name,
            bars=course.bars,
            description=course.description,
            generator={"name": name, "params": checked},
        )

    return generate


def _check_common(generator: str, num_bars: int, spacing: float, height: float) -> None:
    if num_bars < 1:
        raise _invalid(generator, "num_bars", "must be at least 1", num_bars)
    if spacing <= 0:
        raise _invalid(generator, "spacing", "must be positive (m)", spacing)
    if height <= 0:
        raise _invalid(generator, "height", "must be positive (m above the floor)", height)


def _bar(x: float, y: float, z: float, yaw: float, length: float, diameter: float) -> Bar:
    return Bar(
        center=(_round(x), _round(y), _round(z)), yaw=_yaw(yaw), length=length, diameter=diameter
    )


def _sinc(angle: float) -> float:
    """sin(angle) / angle, 1 at 0."""
    return math.sin(angle) / angle if angle else 1.0


@_course_generator
def straight(
    *,
    num_bars: int = 40,
    spacing: float = 0.4,
    height: float = 2.0,
    bar_length: float = _MODEL_BAR.length,
    bar_diameter: float = _MODEL_BAR.diameter,
    name: str = "straight",
    description: str = "",
) -> Course:
    """Equal bars in a straight line along +x, ``spacing`` m apart at ``height`` m."""
    _check_common("straight", num_bars, spacing, height)
    bars = tuple(
        _bar(i * spacing, 0.0, height, 0.0, bar_length, bar_diameter) for i in range(num_bars)
    )
    description = description or f"{num_bars} straight bars, {spacing:g} m apart at {height:g} m"
    return Course(name=name, bars=bars, description=description)


@_course_generator
def perturbed(
    *,
    num_bars: int = 40,
    spacing: float = 0.4,
    height: float = 2.0,
    interval_noise: float = INTERVAL_NOISE,
    height_noise: float = HEIGHT_NOISE,
    yaw_noise: float = YAW_NOISE,
    seed: int = 0,
    bar_length: float = _MODEL_BAR.length,
    bar_diameter: float = _MODEL_BAR.diameter,
    name: str = "perturbed",
    description: str = "",
) -> Course:
    """A straight course with the SPEC's randomization, uniform and seeded by ``seed``.

    Each interval is ``spacing ± interval_noise``, each bar height ``height ± height_noise``
    and each yaw ``± yaw_noise``. Bar 0, the start bar, is not perturbed.
    """
    _check_common("perturbed", num_bars, spacing, height)
    for key, value in (("interval_noise", interval_noise), ("height_noise", height_noise)):
        if value < 0:
            raise _invalid("perturbed", key, "must not be negative (m)", value)
    if interval_noise >= spacing:
        raise _invalid(
            "perturbed", "interval_noise", "must be smaller than spacing", interval_noise
        )
    if not 0 <= yaw_noise <= math.pi:
        raise _invalid("perturbed", "yaw_noise", "must be within [0, pi] rad", yaw_noise)
    rng = random.Random(seed)  # Python's Mersenne Twister: same course on every platform
    bars = [_bar(0.0, 0.0, height, 0.0, bar_length, bar_diameter)]
    x = 0.0
    for _ in range(1, num_bars):
        x += spacing + rng.uniform(-interval_noise, interval_noise)
        z = height + rng.uniform(-height_noise, height_noise)
        yaw = rng.uniform(-yaw_noise, yaw_noise)
        bars.append(_bar(x, 0.0, z, yaw, bar_length, bar_diameter))
    description = description or (
        f"{num_bars} bars, {spacing:g} m ± {interval_noise:g} m apart, height {height:g} m "
        f"± {height_noise:g} m, yaw ± {yaw_noise:g} rad (seed {seed})"
    )
    return Course(name=name, bars=tuple(bars), description=description)


@_course_generator
def incline(
    *,
    num_bars: int = 30,
    spacing: float = 0.4,
    height: float = 2.0,
    angle_deg: float = 5.0,
    up_bars: int = 15,
    bar_length: float = _MODEL_BAR.length,
    bar_diameter: float = _MODEL_BAR.diameter,
    name: str = "incline",
    description: str = "",
) -> Course:
    """Bars rising at ``angle_deg`` for ``up_bars`` intervals, then falling at the same slope.

    ``spacing`` is measured along the horizontal; bar i sits at
    ``height + spacing * tan(angle) * (up_bars - |i - up_bars|)``, so bar ``up_bars`` is the top.
    """
    _check_common("incline", num_bars, spacing, height)
    if not -45.0 < angle_deg < 45.0:
        raise _invalid("incline", "angle_deg", "must be within (-45, 45) degrees", angle_deg)
    if up_bars < 0:
        raise _invalid("incline", "up_bars", "must not be negative", up_bars)
    rise = spacing * math.tan(math.radians(angle_deg))  # per interval
    bars = tuple(
        _bar(
            i * spacing,
            0.0,
            height + rise * (up_bars - abs(i - up_bars)),
            0.0,
            bar_length,
            bar_diameter,
        )
        for i in range(num_bars)
    )
    description = description or (
        f"{num_bars} bars {spacing:g} m apart, {angle_deg:g}° up for {up_bars} bars then "
        f"{angle_deg:g}° down, from {height:g} m"
    )
    return Course(name=name, bars=bars, description=description)


@_course_generator
def circular(
    *,
    num_bars: int = 36,
    spacing: float = 0.4,
    height: float = 2.0,
    bar_length: float = _MODEL_BAR.length,
    bar_diameter: float = _MODEL_BAR.diameter,
    name: str = "circular",
    description: str = "",
) -> Course:
    """``num_bars`` radial bars on a closed circle, ``spacing`` m apart along the path.

    Radius ``num_bars * spacing / (2 pi)``. The robot starts at the origin heading +x and
    travels counter-clockwise (centre at (0, radius)); each bar's yaw equals the path
    heading at that bar, so its axis points at the centre.
    """
    _check_common("circular", num_bars, spacing, height)
    radius = num_bars * spacing / math.tau
    bars = []
    for i in range(num_bars):
        heading = math.tau * i / num_bars
        x, y = radius * math.sin(heading), radius * (1.0 - math.cos(heading))
        bars.append(_bar(x, y, height, heading, bar_length, bar_diameter))
    description = description or (
        f"{num_bars} radial bars on a circle of radius {radius:.3f} m, {spacing:g} m apart "
        f"along the path, counter-clockwise, at {height:g} m"
    )
    return Course(name=name, bars=tuple(bars), description=description)


@_course_generator
def varied(
    *,
    num_bars: int = 40,
    spacing: float = 0.4,
    height: float = 2.0,
    turn: float = 0.0,
    climb: float = 0.0,
    spacing_noise: float = 0.0,
    height_noise: float = 0.0,
    yaw_noise: float = 0.0,
    bar_diameter: float = _MODEL_BAR.diameter,
    diameter_noise: float = 0.0,
    bar_length: float = _MODEL_BAR.length,
    seed: int = 0,
    name: str = "varied",
    description: str = "",
) -> Course:
    """A path that turns ``turn`` rad per bar (+ left) and climbs at the slope ``climb``
    rad (+ up), its bars perturbed and of drawn diameters: one draw of a training
    distribution over course geometry, seeded by ``seed`` (uniform draws).

    Bar 0, the start bar, is at the origin heading +x at ``height``. Each interval is
    ``spacing ± spacing_noise`` of horizontal path, along which the heading turns by
    ``turn``: without noise the bars lie on a circle of radius ``spacing / turn`` with
    each yaw the path heading there, as in :func:`circular` (``turn`` 2 pi / N). Between
    two bars the path rises ``tan(climb)`` per metre of horizontal travel, as
    :func:`incline`'s slope does. Each bar but the start is then lifted
    ``± height_noise`` and turned ``± yaw_noise`` off the path, as :func:`perturbed`
    does, and every bar is ``bar_diameter ± diameter_noise`` thick.
    """
    _check_common("varied", num_bars, spacing, height)
    if not -math.pi / 2 <= turn <= math.pi / 2:
        raise _invalid("varied", "turn", "must be within [-pi/2, pi/2] rad per bar", turn)
    if not -math.pi / 4 < climb < math.pi / 4:
        raise _invalid("varied", "climb", "must be within (-pi/4, pi/4) rad", climb)
    for key, value in (("spacing_noise", spacing_noise), ("height_noise", height_noise),
                       ("diameter_noise", diameter_noise)):
        if value < 0:
            raise _invalid("varied", key, "must not be negative (m)", value)
    if spacing_noise >= spacing:
        raise _invalid("varied", "spacing_noise", "must be smaller than spacing", spacing_noise)
    if diameter_noise >= bar_diameter:
        raise _invalid("varied", "diameter_noise", "must be smaller than bar_diameter",
                       diameter_noise)
    if not 0 <= yaw_noise <= math.pi:
        raise _invalid("varied", "yaw_noise", "must be within [0, pi] rad", yaw_noise)
    rng = random.Random(seed)  # Python's Mersenne Twister: same course on every platform
    slope = math.tan(climb)
    x = y = heading = 0.0
    z = height
    bars = [_bar(x, y, z, heading, bar_length,
                 bar_diameter + rng.uniform(-diameter_noise, diameter_noise))]
    for _ in range(1, num_bars):
        step = spacing + rng.uniform(-spacing_noise, spacing_noise)  # along the path
        chord = step * _sinc(0.5 * turn)  # the straight line of an arc turning ``turn``
        x += chord * math.cos(heading + 0.5 * turn)
        y += chord * math.sin(heading + 0.5 * turn)
        z += chord * slope
        heading += turn
        lift = rng.uniform(-height_noise, height_noise)
        yaw = heading + rng.uniform(-yaw_noise, yaw_noise)
        diameter = bar_diameter + rng.uniform(-diameter_noise, diameter_noise)
        bars.append(_bar(x, y, z + lift, yaw, bar_length, diameter))
    description = description or (
        f"{num_bars} bars {spacing:g} m ± {spacing_noise:g} m apart on a path turning "
        f"{math.degrees(turn):.3g}° per bar and climbing at {math.degrees(climb):.3g}° from "
        f"{height:g} m; height ± {height_noise:g} m, yaw ± {yaw_noise:g} rad, diameter "
        f"{bar_diameter:g} ± {diameter_noise:g} m (seed {seed})"
    )
    return Course(name=name, bars=tuple(bars), description=description)

