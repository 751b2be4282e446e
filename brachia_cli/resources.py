"""Where brachia's data lives: the robot, the named courses and the shipped policies.

A checkout (and an editable install) reads the repository's top-level ``robots/``,
``courses/`` and ``policies/``. An installed brachia (``pip install .``) carries copies of
them inside the package, under ``brachia_cli/_data/``: setup.py copies the files
:data:`PACKAGE_DATA` names into the wheel. Each folder is looked for inside the package
first, then in the checkout.

This module imports nothing of brachia's, so setup.py can read :data:`PACKAGE_DATA`
without importing the package.
"""

from __future__ import annotations

from pathlib import Path

#: the ``brachia_cli`` package folder
PACKAGE_DIR = Path(__file__).resolve().parent
#: the data an installed brachia carries (absent in a checkout)
INSTALLED_DATA = PACKAGE_DIR / "_data"
#: the folder the package sits in: the repository in a checkout (site-packages when installed)
PROJECT_ROOT = PACKAGE_DIR.parent
#: the checkout brachia runs from, or None for an installed brachia
CHECKOUT = PROJECT_ROOT if (PROJECT_ROOT / "pyproject.toml").is_file() else None

#: what the wheel carries of each top-level folder: the files the product reads (glob
#: patterns relative to the folder). Not the pictures, the training logs, the code-state
#: diffs or a policy's start checkpoint, which only a checkout's reproduction needs.
PACKAGE_DATA = {
    "robots": ("*/robot.yaml", "*/envelope.yaml", "*/*.urdf", "*/meshes/*"),
    "courses": ("*.yaml",),
    "policies": ("*/README.md", "*/config.yaml", "*/task.yaml", "*/rules.yaml",
                 "*/rewards.yaml", "*/checkpoints/latest.pt", "*/policy.pt", "*/policy.pt.json",
                 "*/policy.onnx", "*/policy.onnx.json"),
}


def data_dir(name: str) -> Path:
    """The data folder ``name`` (robots, courses, policies): the package's copy if it has
    one, else the checkout's."""
    inside = INSTALLED_DATA / name
    return inside if inside.is_dir() else PROJECT_ROOT / name


ROBOTS_DIR = data_dir("robots")
DEFAULT_ROBOT = ROBOTS_DIR / "mevita_dual_arm" / "robot.yaml"
COURSES_DIR = data_dir("courses")
POLICIES_DIR = data_dir("policies")
