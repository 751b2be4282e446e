"""Courses: file format round trip, validation errors, generators, named courses, CLI."""

from __future__ import annotations

import copy
import importlib.util
import math
import sys
import tempfile
from pathlib import Path

import click
import pytest
import yaml
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import brachia_cli
from brachia_cli import COURSES_DIR, plugins
from brachia_cli.builtin import courses as gen
from brachia_cli.course.io import (
    dump_course_text,
    load_course,
    parse_yaml,
    save_course,
    segment_distance,
    validate_course,
    validate_course_dict,
)
from brachia_cli.course.model import Bar, Course, EndCaps
from brachia_cli.course.render import path_distances, render_course_png
from brachia_cli.course.resolve import generate_course, named_courses, resolve_course
from brachia_cli.errors import BrachiaError

FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
TOL = 2e-6  # generators round coordinates to 1 µm


def roundtrip_text(course: Course) -> Course:
    return validate_course_dict(parse_yaml(dump_course_text(course), "mem"), "mem")


def horizontal_steps(course: Course) -> list[float]:
    c = [bar.center for bar in course.bars]
    return [math.dist(a[:2], b[:2]) for a, b in zip(c, c[1:], strict=False)]


# --------------------------------------------------------------------------- round trip

generator_params = st.one_of(
    st.tuples(
        st.just("straight"),
        st.fixed_dictionaries(
            {
                "num_bars": st.integers(1, 50),
                "spacing": st.floats(0.1, 1.0),
                "height": st.floats(0.5, 5.0),
                "name": st.text(min_size=1, max_size=20).filter(str.strip),
            }
        ),
    ),
    st.tuples(
        st.just("perturbed"),
        st.fixed_dictionaries(
            {
                "num_bars": st.integers(1, 50),
                "spacing": st.floats(0.3, 0.8),
                "seed": st.integers(0, 2**32),
            }
        ),
    ),
    st.tuples(
        st.just("incline"),
        st.fixed_dictionaries(
            {
                "num_bars": st.integers(1, 50),
                "angle_deg": st.floats(-10, 10),
                "up_bars": st.integers(0, 30),
                "height": st.floats(10.0, 12.0),
            }
        ),
    ),
    st.tuples(
        st.just("circular"),
        st.fixed_dictionaries({"num_bars": st.integers(12, 60), "spacing": st.floats(0.4, 1.0)}),
    ),
)


@FAST
@given(generator_params)
def test_generated_courses_survive_save_and_load(case):
    name, params = case
    course = generate_course(name, params)
    assert roundtrip_text(course) == course
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "c.yaml"
        save_course(course, path)
        assert load_course(path) == course


@st.composite
def hand_made_courses(draw):
    """Bars along x far enough apart, with per-bar size overrides and odd names."""
    num_bars = draw(st.integers(1, 8))
    bars, x = [], 0.0
    for _ in range(num_bars):
        diameter = draw(st.sampled_from([0.03, 0.03, 0.025, 0.04, 1e-3]))
        caps = EndCaps(
            diameter=draw(st.sampled_from([0.09, 0.1])),
            thickness=draw(st.sampled_from([0.02, 0.005])),
        )
        bars.append(
            Bar(
                center=(x, draw(st.floats(-1, 1)), draw(st.floats(0.5, 3))),
                yaw=draw(st.floats(-0.1, 0.1)),
                length=draw(st.sampled_from([1.2, 1.2, 0.8, 2.0])),
                diameter=diameter,
                end_caps=caps,
            )
        )
        x += draw(st.floats(0.3, 1.0))
    text = st.text(st.characters(codec="utf-8", exclude_categories=["Cs", "Cc"]), max_size=30)
    generator = draw(
        st.none()
        | st.fixed_dictionaries(
            {
                "name": text.filter(str.strip),
                "params": st.dictionaries(
                    text,
                    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | text,
                    max_size=4,
                ),
            }
        )
    )
    return Course(
        name=draw(text.filter(str.strip)),
        bars=tuple(bars),
        description=draw(text),
        generator=generator,
    )


@FAST
@given(hand_made_courses())
def test_hand_made_courses_survive_dump_and_parse(course):
    assert roundtrip_text(course) == course


def test_file_is_readable_yaml_with_flow_bars(tmp_path):
    path = tmp_path / "s.yaml"
    save_course(gen.straight(num_bars=3), path)
    text = path.read_text()
    data = yaml.safe_load(text)  # plain PyYAML reads it too
    assert data["format"] == "brachia-course" and data["version"] == 1
    assert "  - {x: 0.4, y: 0.0, z: 2.0, yaw: 0.0}" in text
    assert "# Regenerate with: brachia design-course straight -p num_bars=3" in text


def test_numbers_in_exponent_form_and_merge_keys_are_read():
    text = VALID.replace("diameter: 0.03", "diameter: 3e-2") + "\n"
    assert validate_course_dict(parse_yaml(text, "f"), "f").bars[0].diameter == 0.03


def test_invalid_course_is_never_written(tmp_path):
    bad = Course(name="bad", bars=(Bar((0.0, 0.0, 2.0)), Bar((0.0, 0.0, 2.0))))
    with pytest.raises(BrachiaError, match="bar 0 overlaps bar 1"):
        save_course(bad, tmp_path / "bad.yaml")
    assert not (tmp_path / "bad.yaml").exists()


# --------------------------------------------------------------------------- generators


def test_straight_geometry():
    course = gen.straight(num_bars=10, spacing=0.5, height=2.5)
    assert len(course.bars) == 10
    for i, bar in enumerate(course.bars):
        assert bar.center == pytest.approx((0.5 * i, 0.0, 2.5), abs=TOL)
        assert bar.yaw == 0.0
        assert (bar.length, bar.diameter) == (1.2, 0.03)  # SPEC bar
    assert course.generator == {
        "name": "straight",
        "params": {
            "num_bars": 10,
            "spacing": 0.5,
            "height": 2.5,
            "bar_length": 1.2,
            "bar_diameter": 0.03,
            "name": "straight",
            "description": "",
        },
    }


@FAST
@given(st.integers(0, 2**40), st.integers(2, 60))
def test_perturbed_randomization_stays_in_spec_bounds(seed, num_bars):
    course = gen.perturbed(num_bars=num_bars, seed=seed)
    start = course.bars[0]
    assert start.center == (0.0, 0.0, 2.0) and start.yaw == 0.0
    for step in horizontal_steps(course):
        assert 0.4 - 0.02 - TOL <= step <= 0.4 + 0.02 + TOL
    for bar in course.bars:
        assert abs(bar.center[2] - 2.0) <= 0.04 + TOL
        assert abs(bar.yaw) <= 0.2 + TOL
        assert bar.center[1] == 0.0
    assert gen.perturbed(num_bars=num_bars, seed=seed) == course  # seeded


def test_perturbed_uses_the_whole_range_and_seed_matters():
    course = gen.perturbed(num_bars=200, seed=1)
    steps = horizontal_steps(course)
    yaws = [bar.yaw for bar in course.bars[1:]]
    heights = [bar.center[2] for bar in course.bars[1:]]
    assert max(steps) - min(steps) > 0.035
    assert max(yaws) > 0.18 and min(yaws) < -0.18
    assert max(heights) > 2.035 and min(heights) < 1.965
    assert gen.perturbed(seed=2) != gen.perturbed(seed=3)


def test_incline_rises_then_falls_at_five_degrees():
    course = gen.incline()
    assert len(course.bars) == 30
    heights = [bar.center[2] for bar in course.bars]
    assert heights[0] == 2.0
    assert max(heights) == heights[15]
    for i in range(1, 30):
        dx = course.bars[i].center[0] - course.bars[i - 1].center[0]
        slope = math.degrees(math.atan2(heights[i] - heights[i - 1], dx))
        assert dx == pytest.approx(0.4, abs=TOL)  # spacing along the horizontal
        assert slope == pytest.approx(5.0 if i <= 15 else -5.0, abs=1e-3)
    assert all(bar.yaw == 0.0 for bar in course.bars)


@pytest.mark.parametrize("num_bars, spacing", [(36, 0.4), (20, 0.6), (50, 0.3)])
def test_circular_radius_spacing_and_bar_yaw_is_heading(num_bars, spacing):
    course = gen.circular(num_bars=num_bars, spacing=spacing)
    radius = num_bars * spacing / (2 * math.pi)
    centre = (0.0, radius)
    assert course.bars[0].center == (0.0, 0.0, 2.0) and course.bars[0].yaw == 0.0
    for bar in course.bars:
        rx, ry = bar.center[0] - centre[0], bar.center[1] - centre[1]
        assert math.hypot(rx, ry) == pytest.approx(radius, abs=TOL)
        tangent = (-ry / radius, rx / radius)  # counter-clockwise travel direction
        assert bar.forward[:2] == pytest.approx(tangent, abs=1e-5)  # yaw = path heading
        assert -math.pi <= bar.yaw <= math.pi
    chord = 2 * radius * math.sin(math.pi / num_bars)  # arc `spacing` between neighbours
    for step in horizontal_steps(course):
        assert step == pytest.approx(chord, abs=TOL)
    assert course.bars[1].center[1] > 0  # turning left: counter-clockwise


@pytest.mark.parametrize("name", ["straight", "perturbed", "incline", "circular"])
def test_generators_are_entry_points_and_reject_bad_params(name):
    fn = plugins.load("courses", name)
    assert fn is getattr(gen, name)
    with pytest.raises(BrachiaError) as err:
        fn(num_bar=3)
    assert f"'{name}'" in str(err.value) and "'num_bar'" in str(err.value)
    assert "accepted: num_bars, spacing" in str(err.value)
    with pytest.raises(BrachiaError, match="'num_bars' must be an integer, got 'many'"):
        fn(num_bars="many")
    with pytest.raises(BrachiaError, match="'spacing' must be a number, got True"):
        fn(spacing=True)
    with pytest.raises(BrachiaError, match="'spacing': must be positive"):
        fn(spacing=-0.4)
    assert fn(num_bars=13, spacing=1).generator["params"]["spacing"] == 1.0  # int -> float


def test_generated_course_that_breaks_the_rules_is_reported():
    with pytest.raises(BrachiaError, match="course generator 'circular': bar 0 overlaps bar 1"):
        generate_course("circular", {"num_bars": 6})
    with pytest.raises(
        BrachiaError, match="'incline': bar 14: field 'z': must be a positive number"
    ):
        generate_course("incline", {"up_bars": 0, "angle_deg": 20})


def test_third_party_generators_are_guarded(monkeypatch):
    def bad(*, size=1):
        return "not a course"

    def crash(**params):
        raise ZeroDivisionError("oops")

    fakes = {"bad": bad, "crash": crash}
    monkeypatch.setattr(plugins, "available", lambda kind: sorted(fakes))
    monkeypatch.setattr(plugins, "load", lambda kind, name: fakes[name])
    with pytest.raises(BrachiaError, match="'bad': unknown parameter 'siz'; accepted: size"):
        generate_course("bad", {"siz": 2})
    with pytest.raises(BrachiaError, match="'bad' returned str, not a Course"):
        generate_course("bad", {})
    with pytest.raises(BrachiaError, match="'crash' failed: ZeroDivisionError: oops"):
        generate_course("crash", {})
    with pytest.raises(BrachiaError, match="unknown course generator 'nope'; available: bad"):
        generate_course("nope", {})


# --------------------------------------------------------------------------- named courses


def test_named_courses_exist():
    assert {"flat400", "perturbed", "incline5", "circular36", "hw4"} <= set(named_courses())


@pytest.mark.parametrize("name", named_courses())
def test_named_course_file_is_what_its_generator_makes(name):
    course = resolve_course(name)
    remade = generate_course(course.generator["name"], course.generator["params"])
    assert remade == course
    assert (COURSES_DIR / f"{name}.yaml").read_text(encoding="utf-8") == dump_course_text(remade)
    assert all(bar.length == 1.2 for bar in course.bars)
    if name.startswith("heldout-"):  # robustness courses: bars 25-40 mm (courses/README.md)
        assert all(0.025 <= bar.diameter <= 0.040 for bar in course.bars)
    else:  # the paper's: 30 mm bars
        assert all(bar.diameter == 0.03 for bar in course.bars)


def test_flat400():
    course = resolve_course("flat400")
    assert len(course.bars) >= 40
    assert horizontal_steps(course) == pytest.approx([0.4] * (len(course.bars) - 1), abs=TOL)
    assert {bar.center[2] for bar in course.bars} == {2.0}
    assert all(bar.yaw == 0.0 and bar.center[1] == 0.0 for bar in course.bars)


def test_perturbed_named_course():
    course = resolve_course("perturbed")
    assert len(course.bars) == 40 and course.generator["params"]["seed"] == 0
    assert len({bar.yaw for bar in course.bars}) > 30  # really perturbed


def test_incline5():
    course = resolve_course("incline5")
    heights = [bar.center[2] for bar in course.bars]
    assert len(course.bars) >= 30
    top = heights.index(max(heights))
    assert 0 < top < len(heights) - 1
    rise = 0.4 * math.tan(math.radians(5))
    diffs = [b - a for a, b in zip(heights, heights[1:], strict=False)]
    assert diffs[:top] == pytest.approx([rise] * top, abs=TOL)
    assert diffs[top:] == pytest.approx([-rise] * (len(diffs) - top), abs=TOL)


def test_circular36():
    course = resolve_course("circular36")
    assert len(course.bars) == 36
    radius = 36 * 0.4 / (2 * math.pi)
    # 0.4 m apart along the robot's (circular) path: arc = radius * angle between bars
    for a, b in zip(course.bars, (*course.bars[1:], course.bars[0]), strict=True):
        angle = math.remainder(b.yaw - a.yaw, 2 * math.pi)
        assert radius * angle == pytest.approx(0.4, abs=1e-5)


def test_hw4():
    course = resolve_course("hw4")
    assert len(course.bars) == 4
    assert horizontal_steps(course) == pytest.approx([0.4] * 3, abs=TOL)


def test_resolve_by_path_and_unknown_name(tmp_path, monkeypatch):
    path = tmp_path / "mine.yaml"
    save_course(gen.straight(num_bars=2, name="mine"), path)
    assert resolve_course(str(path)).name == "mine"
    assert resolve_course(path).name == "mine"
    monkeypatch.chdir(tmp_path)
    assert resolve_course("mine.yaml").name == "mine"
    with pytest.raises(BrachiaError) as err:
        resolve_course("flat401")
    message = str(err.value)
    assert "unknown course 'flat401'" in message and "flat400" in message
    assert "circular36" in message and "path" in message
    with pytest.raises(BrachiaError, match="missing.yaml: course file not found"):
        resolve_course("missing.yaml")


def test_render_writes_png(tmp_path):
    for course in (resolve_course("circular36"), resolve_course("hw4")):
        path = tmp_path / f"{course.name}.png"
        render_course_png(course, path)
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path_distances(resolve_course("hw4")).tolist() == pytest.approx([0, 0.4, 0.8, 1.2])


# --------------------------------------------------------------------------- bad input

VALID = """\
format: brachia-course
version: 1
name: test
description: four bars
defaults:
  length: 1.2
  diameter: 0.03
  end_caps: {diameter: 0.09, thickness: 0.02}
bars:
  - {x: 0.0, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 0.4, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 0.8, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 1.2, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 1.6, y: 0.0, z: 2.0, yaw: 0.0}
  - {x: 2.0, y: 0.0, z: 2.0, yaw: 0.0}
"""


def bar_line(i: int) -> str:
    return f"  - {{x: {round(0.4 * i, 1)}, y: 0.0, z: 2.0, yaw: 0.0}}"


def with_bar(i: int, fields: str) -> str:
    """VALID with bar i's line replaced by the given flow-mapping body."""
    return VALID.replace(bar_line(i), f"  - {{{fields}}}")


BAD_FILES = [
    # (id, text, fragments the one-line error must contain)
    ("yaml-syntax", VALID.replace("name: test", "name: [test"), ["line ", "YAML syntax error"]),
    ("yaml-tab", VALID.replace("  - {x: 0.8", "\t- {x: 0.8"), ["line 12", "YAML syntax error"]),
    ("duplicate-key", with_bar(1, "x: 0.4, x: 0.5, y: 0, z: 2, yaw: 0"), ["line 11", "'x'"]),
    ("missing-x", with_bar(2, "y: 0.0, z: 2.0, yaw: 0.0"), ["bar 2", "missing field 'x'"]),
    ("missing-yaw", with_bar(0, "x: 0, y: 0, z: 2"), ["bar 0", "missing field 'yaw'"]),
    ("x-text", with_bar(1, "x: abc, y: 0, z: 2, yaw: 0"), ["bar 1", "field 'x'", "'abc'"]),
    ("x-quoted", with_bar(1, "x: '0.4', y: 0, z: 2, yaw: 0"), ["bar 1", "field 'x'", "number"]),
    ("x-bool", with_bar(1, "x: true, y: 0, z: 2, yaw: 0"), ["bar 1", "field 'x'", "number"]),
    ("x-list", with_bar(1, "x: [1], y: 0, z: 2, yaw: 0"), ["bar 1", "field 'x'", "a list"]),
    ("y-nan", with_bar(4, "x: 1.6, y: .nan, z: 2, yaw: 0"), ["bar 4", "field 'y'", "nan"]),
    ("x-inf", with_bar(5, "x: .inf, y: 0, z: 2, yaw: 0"), ["bar 5", "field 'x'", "finite"]),
    ("x-huge", with_bar(5, "x: 1e9, y: 0, z: 2, yaw: 0"), ["bar 5", "field 'x'", "1000"]),
    ("z-negative", with_bar(1, "x: 0.4, y: 0, z: -2.0, yaw: 0"), ["bar 1", "field 'z'", "-2.0"]),
    ("z-zero", with_bar(1, "x: 0.4, y: 0, z: 0, yaw: 0"), ["bar 1", "field 'z'", "positive"]),
    ("yaw-big", with_bar(2, "x: 0.8, y: 0, z: 2, yaw: 4.0"), ["bar 2", "'yaw'", "[-pi, pi]"]),
    ("yaw-inf", with_bar(2, "x: 0.8, y: 0, z: 2, yaw: -.inf"), ["bar 2", "'yaw'", "finite"]),
    (
        "diameter-negative",
        with_bar(3, "x: 1.2, y: 0, z: 2, yaw: 0, diameter: -0.03"),
        ["bar 3: field 'diameter': must be a positive number, got -0.03"],
    ),
    ("length-zero", with_bar(3, "x: 1.2, y: 0, z: 2, yaw: 0, length: 0"), ["bar 3", "'length'"]),
    (
        "length-nan",
        with_bar(3, "x: 1.2, y: 0, z: 2, yaw: 0, length: .nan"),
        ["bar 3", "'length'", "finite"],
    ),
    (
        "caps-thickness",
        with_bar(1, "x: 0.4, y: 0, z: 2, yaw: 0, end_caps: {thickness: -1}"),
        ["bar 1", "field 'end_caps.thickness'", "positive"],
    ),
    (
        "caps-narrow",
        with_bar(1, "x: 0.4, y: 0, z: 2, yaw: 0, end_caps: {diameter: 0.02}"),
        ["bar 1", "field 'end_caps.diameter'", "larger than the bar diameter"],
    ),
    (
        "caps-unknown",
        with_bar(1, "x: 0.4, y: 0, z: 2, yaw: 0, end_caps: {width: 1}"),
        ["bar 1", "unknown field 'end_caps.width'"],
    ),
    ("caps-scalar", with_bar(1, "x: 0.4, y: 0, z: 2, yaw: 0, end_caps: 3"), ["'end_caps'"]),
    (
        "unknown-bar-field",
        with_bar(4, "x: 1.6, y: 0, z: 2, yaw: 0, diamter: 0.03"),
        ["bar 4", "unknown field 'diamter'", "did you mean 'diameter'"],
    ),
    ("bar-not-mapping", VALID.replace(bar_line(2), "  - 0.8"), ["bar 2", "must be a mapping"]),
    ("unknown-top", VALID.replace("name: test", "name: test\nbar: []"), ["unknown field 'bar'"]),
    (
        "defaults-length",
        VALID.replace("  length: 1.2", "  length: -1.2"),
        ["field 'defaults.length'", "positive"],
    ),
    (
        "defaults-unknown",
        VALID.replace("  length: 1.2", "  lenght: 1.2"),
        ["unknown field 'defaults.lenght'", "did you mean 'defaults.length'"],
    ),
    (
        "overlap-same-place",
        with_bar(5, "x: 1.6, y: 0, z: 2, yaw: 0"),
        ["bar 4 overlaps bar 5"],
    ),
    (
        "overlap-parallel-close",
        with_bar(5, "x: 1.635, y: 0.3, z: 2, yaw: 0"),
        ["bar 4 overlaps bar 5", "0.035 m apart"],
    ),
    (
        "overlap-crossing",
        with_bar(2, "x: 0.8, y: 0, z: 2.0, yaw: 1.5707963"),
        ["bar 1 overlaps bar 2", "(and 1 more"],
    ),
    (
        "version-2",
        VALID.replace("version: 1", "version: 2"),
        ["version 2", "supported versions: 1"],
    ),
    ("version-text", VALID.replace("version: 1", "version: one"), ["'version'", "integer"]),
    ("version-missing", VALID.replace("version: 1\n", ""), ["missing field 'version'", "1"]),
    ("format-wrong", VALID.replace("brachia-course", "robot"), ["'format'", "brachia-course"]),
    ("format-missing", VALID.replace("format: brachia-course\n", ""), ["missing field 'format'"]),
    ("name-missing", VALID.replace("name: test\n", ""), ["missing field 'name'"]),
    ("name-number", VALID.replace("name: test", "name: 3"), ["field 'name'", "text"]),
    ("bars-empty", VALID.split("bars:")[0] + "bars: []\n", ["field 'bars'", "no bars"]),
    ("bars-missing", VALID.split("bars:")[0], ["missing field 'bars'"]),
    ("bars-mapping", VALID.split("bars:")[0] + "bars: {x: 1}\n", ["field 'bars'", "list"]),
    ("not-a-mapping", "- 1\n- 2\n", ["must be a mapping"]),
    ("empty-file", "", ["must be a mapping", "nothing"]),
    (
        "generator-params",
        VALID.replace("description: four bars", "generator: {name: g, params: {a: [1]}}"),
        ["field 'generator.params.a'"],
    ),
    (
        "generator-unknown",
        VALID.replace("description: four bars", "generator: {name: g, seed: 1}"),
        ["unknown field 'generator.seed'"],
    ),
]


def test_valid_base_file_is_accepted(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text(VALID)
    assert len(load_course(path).bars) == 6


@pytest.mark.parametrize(
    "text, fragments", [c[1:] for c in BAD_FILES], ids=[c[0] for c in BAD_FILES]
)
def test_bad_course_file_is_rejected_with_one_clear_line(tmp_path, text, fragments):
    assert text != VALID
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(BrachiaError) as err:
        load_course(path)
    message = str(err.value)
    assert message.startswith(f"{path}: ")
    assert "\n" not in message
    for fragment in fragments:
        assert fragment in message


def test_bars_that_almost_touch_are_accepted():
    # parallel 0.045 m apart (> 0.015 + 0.015 + 0.01); crossing but 0.1 m higher
    text = with_bar(5, "x: 1.645, y: 0, z: 2, yaw: 0")
    text = text.replace(bar_line(2), "  - {x: 0.8, y: 0.0, z: 2.1, yaw: 1.5707963}")
    assert len(validate_course_dict(parse_yaml(text, "f"), "f").bars) == 6


def test_segment_distance():
    assert segment_distance((0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 0, 0)) == pytest.approx(1)
    assert segment_distance((0, 0, 0), (1, 0, 0), (2, 0, 0), (1, 0, 0)) == pytest.approx(1)
    assert segment_distance((0, 0, 0), (2, 0, 0), (1, -1, 1), (0, 2, 0)) == pytest.approx(1)
    assert segment_distance((0, 0, 0), (1, 0, 0), (3, -1, 0), (0, 2, 0)) == pytest.approx(2)
    assert segment_distance((0, 0, 0), (0, 0, 0), (0, 3, 4), (0, 0, 0)) == pytest.approx(5)


def test_unreadable_files_are_reported(tmp_path):
    with pytest.raises(BrachiaError, match="is a directory"):
        load_course(tmp_path)
    binary = tmp_path / "b.yaml"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(BrachiaError, match="b.yaml"):
        load_course(binary)


# --------------------------------------------------------------------------- fuzzing

scalars = (
    st.none()
    | st.booleans()
    | st.integers(-(10**30), 10**30)
    | st.floats()
    | st.text(max_size=8)
    | st.sampled_from(["x", "y", "z", "yaw", "length", "diameter", "end_caps", "bars", "1e3"])
)
garbage = st.recursive(
    scalars,
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(scalars.filter(lambda v: v == v), inner, max_size=4)
    ),
    max_leaves=12,
)
BASE = yaml.safe_load(dump_course_text(gen.perturbed(num_bars=4)))


def _mutate(data, path, new, delete):
    node = data
    for key in path[:-1]:
        node = node[key]
    if delete and isinstance(node, dict):
        node.pop(path[-1], None)
    else:
        node[path[-1]] = new


def _paths(data, prefix=()):
    yield prefix
    if isinstance(data, dict):
        for key, value in data.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            yield from _paths(value, (*prefix, i))


ALL_PATHS = [p for p in _paths(BASE) if p]


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.tuples(st.sampled_from(ALL_PATHS), garbage, st.booleans()),
        min_size=1,
        max_size=4,
    )
)
def test_mutated_course_dicts_raise_only_brachia_error(mutations):
    data = copy.deepcopy(BASE)
    for path, new, delete in mutations:
        try:
            _mutate(data, path, new, delete)
        except (KeyError, IndexError, TypeError):
            pass  # the path no longer exists after an earlier mutation
    try:
        course = validate_course_dict(data, "fuzz.yaml")
    except BrachiaError as exc:
        assert str(exc).startswith("fuzz.yaml: ") and "\n" not in str(exc)
    else:
        assert isinstance(course, Course)
        assert validate_course(course, "again") == course


@settings(max_examples=150, deadline=None)
@given(garbage)
def test_random_structures_raise_only_brachia_error(data):
    with pytest.raises(BrachiaError):
        validate_course_dict(data, "fuzz.yaml")


@settings(max_examples=150, deadline=None)
@given(st.text(max_size=60) | st.sampled_from([VALID[:n] for n in range(0, len(VALID), 7)]))
def test_random_text_raises_only_brachia_error(text):
    try:
        validate_course_dict(parse_yaml(text, "fuzz.yaml"), "fuzz.yaml")
    except BrachiaError as exc:
        assert "\n" not in str(exc)


# --------------------------------------------------------------------------- CLI


def _cli_and_prefix():
    """The real ``brachia`` group if it imports; else the command alone, wrapped the same way."""
    try:
        from brachia_cli.cli import cli

        return cli, ["design-course"]
    except ImportError:  # sibling commands not written yet: load this module by itself
        path = Path(brachia_cli.__file__).parent / "commands" / "design_course.py"
        spec = importlib.util.spec_from_file_location("_design_course_under_test", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)

        class Group(click.Group):
            def invoke(self, ctx):
                try:
                    return super().invoke(ctx)
                except BrachiaError as exc:
                    click.echo(f"error: {exc}", err=True)
                    sys.exit(2)

        group = Group("brachia")
        group.add_command(module.design_course)
        return group, ["design-course"]


CLI, PREFIX = _cli_and_prefix()


def run(*args):
    return CliRunner().invoke(CLI, [*PREFIX, *args], catch_exceptions=False)


def error_lines(result) -> list[str]:
    return [line for line in result.stderr.splitlines() if line.strip()]


def test_cli_check_bad_file_exits_2_with_one_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(with_bar(3, "x: 1.2, y: 0, z: 2, yaw: 0, diameter: -0.03"))
    result = run("--check", str(path))
    assert result.exit_code == 2
    lines = error_lines(result)
    assert len(lines) == 1, result.output
    assert "bad.yaml" in lines[0] and "bar 3" in lines[0] and "'diameter'" in lines[0]
    assert "Traceback" not in result.output


def test_cli_check_named_course():
    result = run("--check", "circular36")
    assert result.exit_code == 0, result.output
    assert "circular36" in result.output and "36" in result.output
    assert "13.98" in result.output  # path length: 35 chords of 0.3995 m


def test_cli_list():
    result = run("--list")
    assert result.exit_code == 0, result.output
    for name in ("straight", "perturbed", "incline", "circular", "flat400", "hw4"):
        assert name in result.output


def test_cli_generates_course_and_png(tmp_path):
    out = tmp_path / "sub" / "five.yaml"
    result = run("straight", "-p", "num_bars=5", "-p", "spacing=5e-1", "-p", "name=five", "-o", out)
    assert result.exit_code == 0, result.output
    course = load_course(out)
    assert (course.name, len(course.bars)) == ("five", 5)
    assert course.bars[1].center[0] == 0.5
    assert out.with_suffix(".png").read_bytes()[:4] == b"\x89PNG"
    result = run("perturbed", "-p", "num_bars=3", "-o", tmp_path / "p.yaml", "--no-png")
    assert result.exit_code == 0 and not (tmp_path / "p.png").exists()


@pytest.mark.parametrize(
    "args, fragments",
    [
        (["nope", "-o", "x.yaml"], ["unknown course generator 'nope'", "straight"]),
        (["straight", "-p", "num_bar=3", "-o", "x.yaml"], ["'num_bar'", "accepted: num_bars"]),
        (["straight", "-p", "num_bars=abc", "-o", "x.yaml"], ["'num_bars'", "integer"]),
        (["straight", "-p", "num_bars", "-o", "x.yaml"], ["KEY=VALUE"]),
        (["straight", "-o", "x.txt"], [".yaml"]),
        (["--check", "flat401"], ["unknown course 'flat401'", "flat400"]),
        (["circular", "-p", "num_bars=5", "-o", "x.yaml"], ["bar 0 overlaps bar 1"]),
    ],
)
def test_cli_errors_exit_2_with_one_line(tmp_path, monkeypatch, args, fragments):
    monkeypatch.chdir(tmp_path)
    result = run(*args)
    assert result.exit_code == 2
    lines = error_lines(result)
    assert len(lines) == 1, result.output
    for fragment in fragments:
        assert fragment in lines[0]
    assert not list(tmp_path.iterdir())  # nothing written


def test_cli_usage_errors_exit_2(tmp_path):
    assert run().exit_code == 2
    assert run("straight").exit_code == 2  # no -o
    assert run("--list", "--check", "hw4").exit_code == 2
