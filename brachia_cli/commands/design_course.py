"""``brachia design-course``: make a course file from a generator, check one, list them."""

from __future__ import annotations

from pathlib import Path

import click
from rich.console import Console
from rich.table import Table

from brachia_cli import plugins
from brachia_cli.course.io import parse_param_value, save_course
from brachia_cli.course.model import Course
from brachia_cli.course.resolve import (
    COURSE_SUFFIXES,
    generate_course,
    named_courses,
    resolve_course,
)
from brachia_cli.errors import BrachiaError


def parse_param(text: str) -> tuple[str, object]:
    """``key=value``, the value read by :func:`parse_param_value` (40, 0.4, true, text)."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key.isidentifier():
        raise BrachiaError(f"-p {text!r}: expected KEY=VALUE, e.g. -p num_bars=40")
    return key, parse_param_value(raw)


def _summary(course: Course, source: str) -> Table:
    heights = [bar.center[2] for bar in course.bars]
    from brachia_cli.course.render import path_distances

    distances = path_distances(course)
    steps = distances[1:] - distances[:-1]
    table = Table(title=f"course {course.name!r}", show_header=False, title_justify="left")
    table.add_column(style="bold")
    table.add_column()
    table.add_row("file", source)
    if course.description:
        table.add_row("description", course.description)
    table.add_row("bars", str(len(course.bars)))
    table.add_row("path length", f"{distances[-1]:.3f} m (horizontal, bar 0 to the last bar)")
    if len(steps):
        table.add_row("bar spacing", f"{steps.min():.3f} – {steps.max():.3f} m")
    table.add_row("height", f"{min(heights):.3f} – {max(heights):.3f} m")
    if course.generator:
        table.add_row("generator", str(course.generator.get("name")))
    return table


def _list(console: Console) -> None:
    generators = Table(title="course generators (entry points 'brachia.courses')")
    generators.add_column("generator", style="bold")
    generators.add_column("what it makes")
    for name in plugins.available("courses"):
        try:
            doc = (plugins.load("courses", name).__doc__ or "").strip().splitlines()
            what = doc[0].replace("``", "") if doc else ""
        except BrachiaError as exc:
            what = f"[red]{exc}[/]"
        generators.add_row(name, what)
    console.print(generators)

    courses = Table(title="named courses (courses/*.yaml; a path to a file also works)")
    courses.add_column("course", style="bold")
    courses.add_column("bars", justify="right")
    courses.add_column("description")
    for name in named_courses():
        try:
            course = resolve_course(name)
            courses.add_row(name, str(len(course.bars)), course.description)
        except BrachiaError as exc:
            courses.add_row(name, "-", f"[red]invalid: {exc}[/]")
    console.print(courses)


@click.command("design-course")
@click.argument("generator", required=False)
@click.option(
    "-p",
    "--param",
    "params",
    multiple=True,
    metavar="KEY=VALUE",
    help="Generator parameter (repeatable); the value is read as YAML: 40, 0.4, true, text.",
)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Course file to write (.yaml).",
)
@click.option(
    "--png",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Preview picture (top and side view); default: the course file with .png.",
)
@click.option("--no-png", is_flag=True, help="Do not write the preview picture.")
@click.option(
    "--check",
    "check",
    metavar="FILE_OR_NAME",
    help="Validate a course file or named course and summarize it (with --png: draw it).",
)
@click.option("--list", "list_", is_flag=True, help="List course generators and named courses.")
def design_course(
    generator: str | None,
    params: tuple[str, ...],
    output: Path | None,
    png: Path | None,
    no_png: bool,
    check: str | None,
    list_: bool,
) -> None:
    """Make a course file from GENERATOR, or check or list courses.

    \b
      brachia design-course straight -p num_bars=40 -p name=flat400 -o courses/flat400.yaml
      brachia design-course --check courses/flat400.yaml
      brachia design-course --check circular36
      brachia design-course --list
    """
    console = Console()
    if list_:
        if generator or check or output or params:
            raise click.UsageError("--list takes no GENERATOR, --check, -o or -p")
        _list(console)
        return
    if check:
        if generator or output or params:
            raise click.UsageError("--check takes no GENERATOR, -o or -p")
        course = resolve_course(check)
        console.print(_summary(course, check))
        if png and not no_png:
            from brachia_cli.course.render import render_course_png

            render_course_png(course, png)
            console.print(f"drew {png}")
        console.print(f"[green]ok[/]: {check} is a valid course")
        return
    if not generator:
        raise click.UsageError("give a GENERATOR (see --list), --check FILE_OR_NAME or --list")
    if output is None:
        raise click.UsageError("-o FILE is required: where to write the course")
    if output.suffix.lower() not in COURSE_SUFFIXES:
        raise BrachiaError(f"-o {output}: a course file name ends in .yaml (or .yml)")
    values: dict[str, object] = {}
    for text in params:
        key, value = parse_param(text)
        if key in values:
            raise BrachiaError(f"-p {key}: given twice")
        values[key] = value

    course = generate_course(generator, values)
    save_course(course, output)
    written = [str(output)]
    if not no_png:
        from brachia_cli.course.render import render_course_png

        picture = png or output.with_suffix(".png")
        render_course_png(course, picture)
        written.append(str(picture))
    console.print(_summary(course, str(output)))
    console.print(f"[green]wrote[/] {' and '.join(written)}")
