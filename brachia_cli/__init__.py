"""brachia: waypoint-guided RL brachiation for a life-sized dual-arm robot (WGRL)."""

# where the robot, the courses and the shipped policies are found (brachia_cli/resources.py)
from brachia_cli.resources import (  # noqa: F401 - re-exported
    COURSES_DIR,
    DEFAULT_ROBOT,
    PROJECT_ROOT,
    ROBOTS_DIR,
)

__version__ = "0.1.0"
