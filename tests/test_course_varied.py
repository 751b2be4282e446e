"""The ``varied`` course generator: a path turning and climbing, its bars perturbed and
of drawn diameters (issue 31's training distribution, one course a draw)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brachia_cli import plugins
from brachia_cli.builtin import courses as gen
from brachia_cli.course.io import validate_course
from brachia_cli.errors import BrachiaError

FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
TOL = 2e-6  # generators round coordinates to 1 µm
ROOT = Path(__file__).resolve().parents[1]


def _angle(a: float, b: float) -> float:
    """a - b, wrapped to [-pi, pi]."""
    return math.remainder(a - b, math.tau)


def _chords(course):
    """(horizontal length, direction, rise) from each bar to the next."""
    out = []
    for a, b in zip(course.bars, course.bars[1:], strict=False):
        dx, dy = b.center[0] - a.center[0], b.center[1] - a.center[1]
        out.append((math.hypot(dx, dy), math.atan2(dy, dx), b.center[2] - a.center[2]))
    return out


@pytest.mark.parametrize("num_bars, spacing, height, length, diameter", [
    (40, 0.4, 2.0, 1.2, 0.03), (7, 0.55, 2.7, 1.0, 0.0375), (1, 0.3, 1.5, 1.2, 0.03)])
def test_without_variation_it_is_the_straight_course(num_bars, spacing, height, length,
                                                     diameter):
    shared = dict(num_bars=num_bars, spacing=spacing, height=height, bar_length=length,
                  bar_diameter=diameter)
    assert gen.varied(**shared, seed=9).bars == gen.straight(**shared).bars


@pytest.mark.parametrize("num_bars, spacing", [(36, 0.4), (20, 0.6), (50, 0.3)])
def test_a_constant_turn_is_the_circular_course_both_ways(num_bars, spacing):
    circle = gen.circular(num_bars=num_bars, spacing=spacing)
    for sign in (1.0, -1.0):  # left: counter-clockwise as circular; right: its mirror
        course = gen.varied(num_bars=num_bars, spacing=spacing, turn=sign * math.tau / num_bars)
        for bar, ref in zip(course.bars, circle.bars, strict=True):
            x, y, z = ref.center
            assert bar.center == pytest.approx((x, sign * y, z), abs=TOL)
            assert abs(_angle(bar.yaw, sign * ref.yaw)) <= TOL
    assert course.bars[1].center[1] < 0  # turning right


@pytest.mark.parametrize("angle_deg", [5.0, -5.0, 7.1])
def test_a_constant_climb_is_the_incline_up_or_down(angle_deg):
    course = gen.varied(num_bars=20, climb=math.radians(angle_deg), height=3.0)
    ref = gen.incline(num_bars=20, angle_deg=angle_deg, up_bars=20, height=3.0)
    for bar, want in zip(course.bars, ref.bars, strict=True):
        assert bar.center == pytest.approx(want.center, abs=TOL)
        assert bar.yaw == want.yaw == 0.0


def test_turning_while_climbing_keeps_both_per_bar():
    turn, climb = math.radians(-10.0), math.radians(7.0)
    course = gen.varied(num_bars=40, turn=turn, climb=climb)  # a helix down to the right
    radius = 0.4 / abs(turn)
    for i, (length, direction, rise) in enumerate(_chords(course)):
        assert length == pytest.approx(2 * radius * math.sin(abs(turn) / 2), abs=TOL)
        assert abs(_angle(direction, (i + 0.5) * turn)) <= 1e-5
        assert math.atan2(rise, length) == pytest.approx(climb, abs=1e-5)
    for i, bar in enumerate(course.bars):
        assert abs(_angle(bar.yaw, i * turn)) <= TOL
        assert math.hypot(bar.center[0], bar.center[1] + radius) == pytest.approx(radius,
                                                                                  abs=TOL)
    validate_course(course, "varied")  # a second turn passes above the first: no overlap


@st.composite
def training_params(draw):
    """Parameters within the training distribution's bounds (issue 31): turning both
    ways past 10° per bar, slopes up and down past 7°, the paper's noise and past it,
    diameters 25-40 mm; a path that does not close on itself, bars above the floor."""
    num_bars = draw(st.integers(2, 40))
    spacing = draw(st.floats(0.38, 0.5))
    spacing_noise = draw(st.floats(0.0, 0.03))
    turn_bound = min(math.radians(10.5), (math.tau - 0.6) / num_bars)
    climb = draw(st.floats(-math.radians(7.5), math.radians(7.5)))
    low, high = sorted(draw(st.tuples(st.floats(0.025, 0.04), st.floats(0.025, 0.04))))
    height_noise = draw(st.floats(0.0, 0.06))
    return dict(
        num_bars=num_bars, spacing=spacing, spacing_noise=spacing_noise,
        turn=draw(st.floats(-turn_bound, turn_bound)), climb=climb,
        height=1.2 + num_bars * (spacing + spacing_noise) * math.tan(abs(climb)) + height_noise,
        height_noise=height_noise, yaw_noise=draw(st.floats(0.0, 0.15)),
        bar_diameter=0.5 * (low + high), diameter_noise=0.5 * (high - low),
        bar_length=draw(st.floats(1.0, 1.2)), seed=draw(st.integers(0, 2**40)),
    )


@FAST
@given(training_params())
def test_any_course_of_the_training_bounds_keeps_its_bounds_and_is_valid(p):
    course = gen.varied(**p)
    assert len(course.bars) == p["num_bars"]
    start = course.bars[0]
    assert start.center == (0.0, 0.0, pytest.approx(p["height"], abs=TOL)) and start.yaw == 0.0
    sinc = gen._sinc(0.5 * p["turn"])  # an interval's chord over its path length
    low = (p["spacing"] - p["spacing_noise"]) * sinc
    high = (p["spacing"] + p["spacing_noise"]) * sinc
    lift = 2 * p["height_noise"] + TOL
    for i, (length, direction, rise) in enumerate(_chords(course)):
        assert low - TOL <= length <= high + TOL  # spacing within its bounds
        assert abs(_angle(direction, (i + 0.5) * p["turn"])) <= 4 * TOL / length  # path
        assert abs(rise - length * math.tan(p["climb"])) <= lift  # slope, but the lift
    for i, bar in enumerate(course.bars):
        assert abs(_angle(bar.yaw, i * p["turn"])) <= p["yaw_noise"] + TOL  # yaw: the path
        assert abs(bar.diameter - p["bar_diameter"]) <= p["diameter_noise"] + 1e-12
        assert 0.025 - 1e-12 <= bar.diameter <= 0.04 + 1e-12
        assert bar.length == p["bar_length"]
    assert validate_course(course, "varied").bars == course.bars  # valid, and round-trips
    assert gen.varied(**p) == course  # seeded


def test_the_noise_uses_its_whole_range_and_the_seed_matters():
    noise = dict(spacing_noise=0.03, height_noise=0.05, yaw_noise=0.2, bar_diameter=0.0325,
                 diameter_noise=0.0075)
    course = gen.varied(num_bars=300, **noise, seed=1)
    lengths = [length for length, _, _ in _chords(course)]
    assert max(lengths) > 0.428 and min(lengths) < 0.372
    heights = [bar.center[2] for bar in course.bars[1:]]
    assert max(heights) > 2.045 and min(heights) < 1.955
    yaws = [bar.yaw for bar in course.bars[1:]]
    assert max(yaws) > 0.18 and min(yaws) < -0.18
    diameters = [bar.diameter for bar in course.bars]
    assert max(diameters) > 0.0395 and min(diameters) < 0.0255
    assert gen.varied(**noise, seed=2) != gen.varied(**noise, seed=3)
    assert course.generator["name"] == "varied" and course.generator["params"]["seed"] == 1


@pytest.mark.parametrize("params, fragment", [
    ({"turn": 1.6}, "'turn': must be within [-pi/2, pi/2] rad per bar, got 1.6"),
    ({"climb": -0.8}, "'climb': must be within (-pi/4, pi/4) rad, got -0.8"),
    ({"spacing_noise": -0.01}, "'spacing_noise': must not be negative (m)"),
    ({"height_noise": -0.01}, "'height_noise': must not be negative (m)"),
    ({"spacing_noise": 0.4}, "'spacing_noise': must be smaller than spacing, got 0.4"),
    ({"diameter_noise": 0.03}, "'diameter_noise': must be smaller than bar_diameter"),
    ({"yaw_noise": 4.0}, "'yaw_noise': must be within [0, pi] rad, got 4.0"),
    ({"num_bars": 0}, "'num_bars': must be at least 1"),
    ({"turn": "left"}, "'turn' must be a number, got 'left' (str)"),
    ({"curve": 0.1}, "unknown parameter 'curve'; accepted: num_bars, spacing, height, turn"),
])
def test_bad_parameters_are_one_clear_error(params, fragment):
    with pytest.raises(BrachiaError) as err:
        gen.varied(**params)
    assert str(err.value).startswith("course generator 'varied': ")
    assert fragment in str(err.value) and "\n" not in str(err.value)


def test_varied_is_registered_where_the_built_in_generators_are():
    declared = (ROOT / "pyproject.toml").read_text().split(
        '[project.entry-points."brachia.courses"]\n')[1].split("\n\n")[0]
    assert 'varied = "brachia_cli.builtin.courses:varied"' in declared.splitlines()
    if "varied" not in plugins.available("courses"):
        pytest.skip("the installed metadata predates the entry point: pip install -e .")
    assert plugins.load("courses", "varied") is gen.varied
