"""Get a course: by name (a file in ``courses/``), by path, or from a generator plugin."""

from __future__ import annotations

import dataclasses
import inspect
from pathlib import Path

from brachia_cli import COURSES_DIR, plugins
from brachia_cli.course.io import load_course, validate_course
from brachia_cli.course.model import Course
from brachia_cli.errors import BrachiaError

COURSE_SUFFIXES = (".yaml", ".yml")


def named_courses() -> list[str]:
    """Names of the shipped courses: ``courses/<name>.yaml``, sorted."""
    if not COURSES_DIR.is_dir():
        return []
    return sorted(p.stem for p in COURSES_DIR.glob("*.yaml") if p.is_file())


def _looks_like_path(text: str) -> bool:
    return text.lower().endswith(COURSE_SUFFIXES) or "/" in text or "\\" in text


def resolve_course(name_or_path: str | Path) -> Course:
    """Load ``name_or_path``: an existing file or ``*.yaml`` path, else a named course."""
    if isinstance(name_or_path, Path):
        return load_course(name_or_path)
    text = str(name_or_path)
    if Path(text).is_file() or _looks_like_path(text):
        return load_course(text)
    named = COURSES_DIR / f"{text}.yaml"
    if text and named.is_file():
        return load_course(named)
    names = ", ".join(named_courses()) or f"(none in {COURSES_DIR})"
    raise BrachiaError(
        f"unknown course {text!r}; named courses: {names}; "
        "a path to a course file (.yaml) is also accepted"
    )


def generate_course(generator: str, params: dict | None = None) -> Course:
    """Run the course generator plugin ``generator`` with ``params`` and validate the result.

    Works for any plugin in the ``brachia.courses`` group: unknown parameter names are
    caught from the function's signature, a plugin that crashes or returns something else
    than a :class:`Course` becomes a :class:`BrachiaError`.
    """
    params = dict(params or {})
    if generator not in plugins.available("courses"):
        names = ", ".join(plugins.available("courses")) or "(none installed)"
        raise BrachiaError(f"unknown course generator {generator!r}; available: {names}")
    fn = plugins.load("courses", generator)
    accepted = _keyword_parameters(fn)
    if accepted is not None:
        for key in params:
            if key not in accepted:
                raise BrachiaError(
                    f"course generator {generator!r}: unknown parameter {key!r}; "
                    f"accepted: {', '.join(accepted) or '(none)'}"
                )
    try:
        course = fn(**params)
    except BrachiaError:
        raise
    except Exception as exc:  # a broken third-party generator must not print a traceback
        raise BrachiaError(
            f"course generator {generator!r} failed: {type(exc).__name__}: {exc}"
        ) from exc
    if not isinstance(course, Course):
        raise BrachiaError(
            f"course generator {generator!r} returned {type(course).__name__}, not a Course"
        )
    if course.generator is None:
        course = dataclasses.replace(course, generator={"name": generator, "params": params})
    return validate_course(course, f"course generator {generator!r}")


def _keyword_parameters(fn) -> list[str] | None:
    """Names ``fn`` accepts as keywords, or None if it takes ``**kwargs`` / is opaque."""
    try:
        parameters = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return None
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters):
        return None
    keyword_kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    return [p.name for p in parameters if p.kind in keyword_kinds]
