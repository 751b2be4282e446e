"""Monkey-bar courses: data model, file format, generators, previews."""

from brachia_cli.course.model import Bar, Course, EndCaps

__all__ = ["Bar", "Course", "EndCaps"]
