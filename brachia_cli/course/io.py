"""The course file: human-readable, versioned YAML, validated with one-line errors.

Layout (units: metres and radians; frame and yaw convention in :mod:`brachia_cli.course.model`)::

    format: brachia-course
    version: 1
    name: flat400
    description: 40 straight bars, 0.4 m apart
    generator: {name: straight, params: {num_bars: 40, spacing: 0.4}}   # optional
    defaults:                                                           # optional
      length: 1.2
      diameter: 0.03
      end_caps: {diameter: 0.09, thickness: 0.02}
    bars:
      - {x: 0.0, y: 0.0, z: 2.0, yaw: 0.0}
      - {x: 0.4, y: 0.0, z: 2.0, yaw: 0.0, diameter: 0.04}   # per-bar override

Every rule a file must satisfy is checked in :func:`validate_course_dict`; each error is one
line naming the file, the bar (0-based, ``bar 3``), the field and why, e.g.
``courses/bad.yaml: bar 3: field 'diameter': must be a positive number, got -0.03``.
"""

from __future__ import annotations

import difflib
import math
import numbers
import re
import shlex
from collections import Counter
from pathlib import Path
from typing import Any

import yaml

from brachia_cli.course.model import COURSE_FORMAT_VERSION, Bar, Course, EndCaps
from brachia_cli.errors import BrachiaError

FORMAT_NAME = "brachia-course"
#: file format versions this reader understands
SUPPORTED_VERSIONS = (COURSE_FORMAT_VERSION,)

#: two bars overlap when their axis segments come closer than r1 + r2 + this (m)
BAR_CLEARANCE = 0.01
#: |x|, |y|, |z| bound (m): anything larger is a typo, not a monkey-bar course
MAX_COORDINATE = 1000.0
#: bound on bar length, bar diameter and end-cap sizes (m)
MAX_SIZE = 100.0

TOP_FIELDS = ("format", "version", "name", "description", "generator", "defaults", "bars")
GENERATOR_FIELDS = ("name", "params")
DEFAULTS_FIELDS = ("length", "diameter", "end_caps")
END_CAP_FIELDS = ("diameter", "thickness")
BAR_POSE_FIELDS = ("x", "y", "z", "yaw")
BAR_FIELDS = (*BAR_POSE_FIELDS, "length", "diameter", "end_caps")

_MODEL_BAR = Bar(center=(0.0, 0.0, 0.0))  # the model's default sizes


# --------------------------------------------------------------------------- YAML reading


class _CourseLoader(yaml.SafeLoader):
    """Safe YAML with two fixes for hand-written files.

    * ``1e-3`` is a number (PyYAML follows YAML 1.1 and would read it as text);
    * a repeated key is an error instead of silently keeping the last value.
    """

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":  # `<<:` may be overridden
                    continue
                key = self.construct_object(key_node, deep=deep)
                try:
                    duplicate = key in seen
                except TypeError:  # unhashable key: PyYAML reports it below
                    continue
                if duplicate:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {key!r}", key_node.start_mark
                    )
                seen.add(key)
        return super().construct_mapping(node, deep=deep)


_FLOAT_TAG = "tag:yaml.org,2002:float"
_CourseLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != _FLOAT_TAG]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_CourseLoader.add_implicit_resolver(
    _FLOAT_TAG,
    re.compile(
        r"""^(?:[-+]?[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?
            |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
            |[-+]?\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?
            |[-+]?\.(?:inf|Inf|INF)
            |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


class _CourseDumper(yaml.SafeDumper):
    """Writes with the reader's type rules, so text like ``1e3`` gets quoted."""


_CourseDumper.yaml_implicit_resolvers = _CourseLoader.yaml_implicit_resolvers


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def parse_yaml(text: str, source: str) -> Any:
    """Parse YAML text (course files, ``-p key=value`` values); errors name the line."""
    try:
        return yaml.load(text, Loader=_CourseLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = f"line {mark.line + 1}: " if mark is not None else ""
        problem = _one_line(exc.problem or exc.context or "unreadable")
        if problem.startswith("duplicate key"):
            raise BrachiaError(f"{source}: {line}{problem}") from None
        raise BrachiaError(f"{source}: {line}YAML syntax error: {problem}") from None
    except yaml.reader.ReaderError as exc:  # a character YAML does not allow
        line = text.count("\n", 0, max(0, exc.position)) + 1
        code = exc.character if isinstance(exc.character, int) else ord(exc.character)
        raise BrachiaError(
            f"{source}: line {line}: not YAML text: character #x{code:04x} is not allowed"
        ) from None
    except yaml.YAMLError as exc:
        raise BrachiaError(f"{source}: YAML syntax error: {_one_line(exc)}") from None
    except (ValueError, OverflowError) as exc:  # e.g. a 5000-digit int, 2001-02-30
        raise BrachiaError(f"{source}: unreadable YAML value: {_one_line(exc)}") from None
    except RecursionError:
        raise BrachiaError(f"{source}: YAML nested too deeply") from None


# --------------------------------------------------------------------------- validation


def _describe(value: Any) -> str:
    """A value as an error message shows it: short, with its kind where that helps."""
    if isinstance(value, bool):
        return f"{value} (a boolean)"
    if value is None:
        return "nothing (null)"
    if isinstance(value, numbers.Real):
        return repr(float(value)) if isinstance(value, float) else repr(value)
    if isinstance(value, str):
        text = value if len(value) <= 40 else value[:37] + "..."
        return f"{text!r} (text)"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return "a list"
    return f"a {type(value).__name__}"


class _Where:
    """Where in a file a value sits; builds the one-line error for it."""

    def __init__(self, source: str, owner: str = ""):
        self.source = source
        self.owner = owner  # "" for top-level fields, "bar 3" for a bar

    def fail(self, message: str) -> BrachiaError:
        parts = [self.source, self.owner, message]
        return BrachiaError(": ".join(p for p in parts if p))

    def field_fail(self, field: str, message: str) -> BrachiaError:
        return self.fail(f"field {field!r}: {message}")

    def mapping(self, value: Any, field: str | None, expected: str) -> dict:
        if not isinstance(value, dict):
            message = f"must be a mapping ({expected}), got {_describe(value)}"
            raise self.field_fail(field, message) if field else self.fail(message)
        return value

    def check_fields(
        self, mapping: dict, allowed: tuple[str, ...], required: tuple[str, ...], prefix: str = ""
    ) -> None:
        """Unknown fields first (typo protection, with a suggestion), then missing ones."""
        for key in mapping:
            if not isinstance(key, str):
                raise self.fail(f"field names must be text, got {_describe(key)}")
            if key not in allowed:
                close = difflib.get_close_matches(key, allowed, n=1)
                hint = f" (did you mean {prefix + close[0]!r}?)" if close else ""
                raise self.fail(
                    f"unknown field {prefix + key!r}{hint}; allowed: {', '.join(allowed)}"
                )
        for key in required:
            if key not in mapping:
                raise self.fail(f"missing field {prefix + key!r}")

    def number(self, value: Any, field: str) -> float:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise self.field_fail(field, f"must be a number, got {_describe(value)}")
        try:
            number = float(value)
        except (OverflowError, ValueError):
            raise self.field_fail(field, f"number too large, got {_describe(value)}") from None
        if not math.isfinite(number):
            raise self.field_fail(field, f"must be a finite number, got {number!r}")
        return number

    def coordinate(self, value: Any, field: str) -> float:
        number = self.number(value, field)
        if abs(number) > MAX_COORDINATE:
            raise self.field_fail(field, f"must be within ±{MAX_COORDINATE:g} m, got {number!r}")
        return number

    def size(self, value: Any, field: str) -> float:
        number = self.number(value, field)
        if number <= 0.0:
            raise self.field_fail(field, f"must be a positive number, got {number!r}")
        if number > MAX_SIZE:
            raise self.field_fail(field, f"must be at most {MAX_SIZE:g} m, got {number!r}")
        return number

    def text(self, value: Any, field: str, *, allow_empty: bool = False) -> str:
        if not isinstance(value, str) or (not allow_empty and not value.strip()):
            what = "text" if allow_empty else "non-empty text"
            raise self.field_fail(field, f"must be {what}, got {_describe(value)}")
        return value


def _end_caps(value: Any, base: EndCaps, where: _Where, prefix: str) -> EndCaps:
    """An ``end_caps`` mapping; fields it leaves out come from ``base``."""
    caps = where.mapping(value, prefix, "diameter and thickness in m")
    where.check_fields(caps, END_CAP_FIELDS, (), prefix=f"{prefix}.")
    diameter = base.diameter
    thickness = base.thickness
    if "diameter" in caps:
        diameter = where.size(caps["diameter"], f"{prefix}.diameter")
    if "thickness" in caps:
        thickness = where.size(caps["thickness"], f"{prefix}.thickness")
    return EndCaps(diameter=diameter, thickness=thickness)


def _bar(data: Any, index: int, defaults: Bar, source: str) -> Bar:
    where = _Where(source, f"bar {index}")
    bar = where.mapping(data, None, "x, y, z, yaw and optional length, diameter, end_caps")
    where.check_fields(bar, BAR_FIELDS, BAR_POSE_FIELDS)
    x = where.coordinate(bar["x"], "x")
    y = where.coordinate(bar["y"], "y")
    z = where.coordinate(bar["z"], "z")
    if z <= 0.0:
        raise where.field_fail(
            "z", f"must be a positive number (height above the floor), got {z!r}"
        )
    yaw = where.number(bar["yaw"], "yaw")
    if not -math.pi <= yaw <= math.pi:
        raise where.field_fail("yaw", f"must be within [-pi, pi] rad, got {yaw!r}")
    length = where.size(bar["length"], "length") if "length" in bar else defaults.length
    diameter = where.size(bar["diameter"], "diameter") if "diameter" in bar else defaults.diameter
    caps = defaults.end_caps
    if "end_caps" in bar:
        caps = _end_caps(bar["end_caps"], defaults.end_caps, where, "end_caps")
    if caps.diameter <= diameter:
        raise where.field_fail(
            "end_caps.diameter",
            f"must be larger than the bar diameter {diameter!r} m (or the cap stops nothing), "
            f"got {caps.diameter!r}",
        )
    return Bar(center=(x, y, z), yaw=yaw, length=length, diameter=diameter, end_caps=caps)


def _defaults(data: Any, source: str) -> Bar:
    """The ``defaults`` section as a template bar (pose unused)."""
    where = _Where(source)
    defaults = where.mapping(data, "defaults", "length, diameter, end_caps")
    where.check_fields(defaults, DEFAULTS_FIELDS, (), prefix="defaults.")
    length, diameter, caps = _MODEL_BAR.length, _MODEL_BAR.diameter, _MODEL_BAR.end_caps
    if "length" in defaults:
        length = where.size(defaults["length"], "defaults.length")
    if "diameter" in defaults:
        diameter = where.size(defaults["diameter"], "defaults.diameter")
    if "end_caps" in defaults:
        caps = _end_caps(defaults["end_caps"], caps, where, "defaults.end_caps")
    return Bar(center=(0.0, 0.0, 0.0), length=length, diameter=diameter, end_caps=caps)


def _generator(data: Any, source: str) -> dict:
    where = _Where(source)
    generator = where.mapping(data, "generator", "name and params")
    where.check_fields(generator, GENERATOR_FIELDS, ("name",), prefix="generator.")
    name = where.text(generator["name"], "generator.name")
    params = where.mapping(generator.get("params", {}), "generator.params", "parameter: value")
    for key, value in params.items():
        if not isinstance(key, str):
            raise where.field_fail("generator.params", f"names must be text, got {_describe(key)}")
        if value is not None and not isinstance(value, (bool, numbers.Real, str)):
            raise where.field_fail(
                f"generator.params.{key}",
                f"must be a number, text, boolean or null, got {_describe(value)}",
            )
    return {"name": name, "params": dict(params)}


def validate_course_dict(data: Any, source: str) -> Course:
    """Check a parsed course file against every rule and build the :class:`Course`.

    ``source`` names the file (or other origin) in error messages. Raises
    :class:`BrachiaError` with one line on the first problem found.
    """
    where = _Where(source)
    course = where.mapping(data, None, f"a course file: format: {FORMAT_NAME}, version, bars")
    supported = ", ".join(str(v) for v in SUPPORTED_VERSIONS)
    if "format" not in course:
        raise where.fail(f"missing field 'format' (expected 'format: {FORMAT_NAME}')")
    if course["format"] != FORMAT_NAME:
        raise where.field_fail(
            "format",
            f"expected {FORMAT_NAME!r}, got {_describe(course['format'])} "
            "(is this a brachia course file?)",
        )
    if "version" not in course:
        raise where.fail(f"missing field 'version' (supported versions: {supported})")
    version = course["version"]
    if isinstance(version, bool) or not isinstance(version, int):
        raise where.field_fail(
            "version",
            f"must be an integer (supported versions: {supported}), got {_describe(version)}",
        )
    if version not in SUPPORTED_VERSIONS:
        raise where.field_fail(
            "version",
            f"version {version} is not supported by this brachia (supported versions: {supported})",
        )
    where.check_fields(course, TOP_FIELDS, ("format", "version", "name", "bars"))
    name = where.text(course["name"], "name")
    description = where.text(course.get("description", ""), "description", allow_empty=True)
    generator = _generator(course["generator"], source) if "generator" in course else None
    defaults = _defaults(course["defaults"], source) if "defaults" in course else _MODEL_BAR

    bars_data = course["bars"]
    if not isinstance(bars_data, list):
        raise where.field_fail("bars", f"must be a list of bars, got {_describe(bars_data)}")
    if not bars_data:
        raise where.field_fail("bars", "the course has no bars (need at least one)")
    bars = tuple(_bar(bar, i, defaults, source) for i, bar in enumerate(bars_data))
    _check_overlaps(bars, source)
    return Course(
        name=name, bars=bars, description=description, version=version, generator=generator
    )


def validate_course(course: Course, source: str) -> Course:
    """Check an in-memory course (e.g. fresh from a generator) by the file's rules."""
    return validate_course_dict(parse_yaml(dump_course_text(course), source), source)


# --------------------------------------------------------------------------- overlaps


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _point_segment_distance(p, a, d) -> float:
    """Distance from point p to the segment a + t d, t in [0, 1]."""
    dd = _dot(d, d)
    ap = _sub(p, a)
    t = 0.0 if dd == 0.0 else min(1.0, max(0.0, _dot(ap, d) / dd))
    return math.dist(p, (a[0] + t * d[0], a[1] + t * d[1], a[2] + t * d[2]))


def segment_distance(a, u, b, v) -> float:
    """Minimum distance between segments a + s u and b + t v (s, t in [0, 1]).

    The squared distance is convex in (s, t): its minimum is the interior critical point
    of the two lines if that lies in the unit square, else on an edge of the square, i.e.
    an end point of one segment against the other segment.
    """
    w = _sub(a, b)
    uu, vv, uv = _dot(u, u), _dot(v, v), _dot(u, v)
    uw, vw = _dot(u, w), _dot(v, w)
    denom = uu * vv - uv * uv
    if denom > 1e-12 * uu * vv:  # not parallel
        s = (uv * vw - vv * uw) / denom
        t = (uu * vw - uv * uw) / denom
        if 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0:
            return math.dist(
                (a[0] + s * u[0], a[1] + s * u[1], a[2] + s * u[2]),
                (b[0] + t * v[0], b[1] + t * v[1], b[2] + t * v[2]),
            )
    a1 = (a[0] + u[0], a[1] + u[1], a[2] + u[2])
    b1 = (b[0] + v[0], b[1] + v[1], b[2] + v[2])
    return min(
        _point_segment_distance(a, b, v),
        _point_segment_distance(a1, b, v),
        _point_segment_distance(b, a, u),
        _point_segment_distance(b1, a, u),
    )


def _axis_segment(bar: Bar):
    """(start point, start-to-end vector) of the bar's axis."""
    half = 0.5 * bar.length
    ax = bar.axis
    start = tuple(c - half * e for c, e in zip(bar.center, ax, strict=True))
    return start, tuple(bar.length * e for e in ax)


def _check_overlaps(bars: tuple[Bar, ...], source: str) -> None:
    """Rule: axis segments closer than r1 + r2 + BAR_CLEARANCE -> the bars overlap.

    Sweep over x so long courses cost O(n log n) plus the few near pairs.
    """
    reach = [0.5 * b.length + b.radius for b in bars]  # bounding-sphere radius per bar
    max_reach = max(reach)
    order = sorted(range(len(bars)), key=lambda i: bars[i].center[0])
    segments = [_axis_segment(b) for b in bars]
    clashes = []
    for k, i in enumerate(order):
        xi = bars[i].center[0]
        for j in order[k + 1 :]:
            if bars[j].center[0] - xi > reach[i] + max_reach + BAR_CLEARANCE:
                break
            need = bars[i].radius + bars[j].radius + BAR_CLEARANCE
            if math.dist(bars[i].center, bars[j].center) >= reach[i] + reach[j] + BAR_CLEARANCE:
                continue
            gap = segment_distance(*segments[i], *segments[j])
            if gap < need:
                clashes.append((min(i, j), max(i, j), gap, need))
    if clashes:
        clashes.sort()
        first, second, gap, need = clashes[0]
        more = f" (and {len(clashes) - 1} more overlapping pairs)" if len(clashes) > 1 else ""
        raise BrachiaError(
            f"{source}: bar {first} overlaps bar {second}: their axes come {gap:.3f} m apart, "
            f"closer than the two radii plus {BAR_CLEARANCE} m clearance ({need:.3f} m){more}"
        )


# --------------------------------------------------------------------------- writing


def _num(value: float) -> str:
    """A float as YAML text that reads back exactly, in any YAML 1.1 or 1.2 reader."""
    value = float(value)
    if math.isnan(value):
        return ".nan"
    if math.isinf(value):
        return ".inf" if value > 0 else "-.inf"
    text = repr(value)
    if "e" in text and "." not in text:
        text = text.replace("e", ".0e")
    return text


def _caps_text(caps: EndCaps) -> str:
    return f"{{diameter: {_num(caps.diameter)}, thickness: {_num(caps.thickness)}}}"


def _scalar(value: Any) -> str:
    """One YAML scalar on one line, quoted wherever our reader would take it for another type."""
    if isinstance(value, float):
        return _num(value)
    if isinstance(value, str) and not value.isprintable():
        return _double_quoted(value)  # control characters, line separators, BOM...
    text = yaml.dump(value, Dumper=_CourseDumper, allow_unicode=True, width=1 << 30)
    text = text.removesuffix("\n...\n").removesuffix("\n")
    return _double_quoted(value) if "\n" in text else text


def _double_quoted(text: str) -> str:
    """A YAML double-quoted string, non-printable characters escaped (pure one line)."""
    out = []
    for ch in text:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ch.isprintable():
            out.append(ch)
        elif ord(ch) < 0x100:
            out.append(f"\\x{ord(ch):02x}")
        elif ord(ch) < 0x10000:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(f"\\U{ord(ch):08x}")
    return '"' + "".join(out) + '"'


def parse_param_value(raw: str) -> bool | int | float | str:
    """A generator parameter given as text (``-p key=value``), read as a YAML scalar.

    ``40`` -> int, ``0.4`` and ``1e-3`` -> float, ``true`` -> bool, ``'007'`` -> text.
    Anything that is not a plain scalar in YAML (``a: b``, ``[1, 2]``, a date) is kept as
    the text it is, so descriptions need no extra quoting; an empty value is empty text.
    """
    try:
        value = parse_yaml(raw, "parameter value")
    except BrachiaError:
        return raw
    return value if isinstance(value, (bool, int, float, str)) else raw


def regenerate_command(generator: dict) -> str:
    """The ``brachia design-course`` command line that rebuilds a generated course."""
    words = ["brachia", "design-course", _shell_word(str(generator["name"]))]
    for key, value in generator.get("params", {}).items():
        text = _scalar(value)
        if isinstance(value, str) and value.isprintable() and parse_param_value(value) == value:
            text = value  # reads back as this text unquoted
        words += ["-p", _shell_word(f"{key}={text}")]
    command = " ".join([*words, "-o", "FILE"])
    # it goes into a comment line: nothing in it may end the line
    return "".join(ch if ch.isprintable() else f"\\u{ord(ch):04x}" for ch in command)


def _shell_word(word: str) -> str:
    """Quote for a POSIX shell, preferring the readable double quotes where they are safe."""
    if shlex.quote(word) == word:
        return word
    if not any(c in word for c in '"$`\\!\n'):
        return f'"{word}"'
    return shlex.quote(word)


def dump_course_text(course: Course) -> str:
    """The course as course-file text; :func:`validate_course_dict` reads it back exactly."""
    length = Counter(b.length for b in course.bars).most_common(1)
    diameter = Counter(b.diameter for b in course.bars).most_common(1)
    caps = Counter(b.end_caps for b in course.bars).most_common(1)
    default_length = length[0][0] if length else _MODEL_BAR.length
    default_diameter = diameter[0][0] if diameter else _MODEL_BAR.diameter
    default_caps = caps[0][0] if caps else _MODEL_BAR.end_caps

    lines = [
        "# brachia monkey-bar course. Units: m and rad. World frame: x forward at the start,",
        "# y to the left, z up. Each bar: centre (x, y, z) and yaw (axis angle from the world",
        "# y axis, in [-pi, pi]); length, diameter and end_caps default to `defaults`.",
    ]
    if course.generator:
        lines.append(f"# Regenerate with: {regenerate_command(course.generator)}")
    lines += [
        f"format: {FORMAT_NAME}",
        f"version: {course.version}",
        f"name: {_scalar(course.name)}",
        f"description: {_scalar(course.description)}",
    ]
    if course.generator is not None:
        lines.append("generator:")
        lines.append(f"  name: {_scalar(course.generator.get('name'))}")
        params = course.generator.get("params", {})
        lines.append("  params:" + ("" if params else " {}"))
        lines += [f"    {_scalar(key)}: {_scalar(value)}" for key, value in params.items()]
    lines += [
        "defaults:",
        f"  length: {_num(default_length)}",
        f"  diameter: {_num(default_diameter)}",
        f"  end_caps: {_caps_text(default_caps)}",
        "bars:",
    ]
    for bar in course.bars:
        x, y, z = bar.center
        fields = [f"x: {_num(x)}", f"y: {_num(y)}", f"z: {_num(z)}", f"yaw: {_num(bar.yaw)}"]
        if bar.length != default_length:
            fields.append(f"length: {_num(bar.length)}")
        if bar.diameter != default_diameter:
            fields.append(f"diameter: {_num(bar.diameter)}")
        if bar.end_caps != default_caps:
            fields.append(f"end_caps: {_caps_text(bar.end_caps)}")
        lines.append(f"  - {{{', '.join(fields)}}}")
    return "\n".join(lines) + "\n"


def load_course(path: str | Path) -> Course:
    """Read and validate a course file."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise BrachiaError(f"{source}: course file not found") from None
    except IsADirectoryError:
        raise BrachiaError(f"{source}: is a directory, not a course file") from None
    except UnicodeDecodeError:
        raise BrachiaError(f"{source}: not a text (UTF-8) file") from None
    except OSError as exc:
        raise BrachiaError(f"{source}: cannot read: {exc.strerror or exc}") from None
    return validate_course_dict(parse_yaml(text, source), source)


def save_course(course: Course, path: str | Path) -> None:
    """Validate and write a course file (an invalid course never reaches the disk)."""
    source = str(path)
    text = dump_course_text(course)
    validate_course_dict(parse_yaml(text, source), source)
    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise BrachiaError(f"{source}: cannot write: {exc.strerror or exc}") from None
