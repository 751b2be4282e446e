"""Course data model.

World frame: x is the robot's forward direction at the start, y to its left, z up.
A bar is a horizontal cylinder; ``yaw`` rotates its axis about z, measured from the
world y axis (yaw 0: the bar is perpendicular to forward travel). Each bar carries its
supports — end caps at both ends — so a hook sliding along the bar stops at the cap
instead of dropping off the end (SPEC: real monkey bars are held by side rails).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

COURSE_FORMAT_VERSION = 1


@dataclass(frozen=True)
class EndCaps:
    """Discs at both ends of a bar; wider than the hook's 60 mm opening."""

    diameter: float = 0.09  # m
    thickness: float = 0.02  # m


@dataclass(frozen=True)
class Bar:
    center: tuple[float, float, float]  # m, world frame
    yaw: float = 0.0  # rad, bar axis measured from the world y axis
    length: float = 1.2  # m
    diameter: float = 0.03  # m
    end_caps: EndCaps = field(default_factory=EndCaps)

    @property
    def radius(self) -> float:
        return 0.5 * self.diameter

    @property
    def axis(self) -> tuple[float, float, float]:
        """Unit vector along the bar (yaw 0 -> +y)."""
        return (-math.sin(self.yaw), math.cos(self.yaw), 0.0)

    @property
    def forward(self) -> tuple[float, float, float]:
        """Horizontal unit normal of the bar pointing in the travel direction."""
        return (math.cos(self.yaw), math.sin(self.yaw), 0.0)


@dataclass(frozen=True)
class Course:
    name: str
    bars: tuple[Bar, ...]
    description: str = ""
    version: int = COURSE_FORMAT_VERSION
    #: generator name and parameters that produced it (for reproducibility), if any
    generator: dict | None = None
