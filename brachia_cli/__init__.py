"""brachia: waypoint-guided RL brachiation for a life-sized dual-arm robot (WGRL)."""

from pathlib import Path

__version__ = "0.1.0"

#: Repository root; shipped data (``robots/``, ``courses/``) lives beside the package.
PROJECT_ROOT = Path(__file__).resolve().parent.parent
ROBOTS_DIR = PROJECT_ROOT / "robots"
DEFAULT_ROBOT = ROBOTS_DIR / "mevita_dual_arm" / "robot.yaml"
COURSES_DIR = PROJECT_ROOT / "courses"
