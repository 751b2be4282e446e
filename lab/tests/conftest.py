"""Fixtures of the notebook's script tests (``python -m pytest -q lab/tests``; not in the
default suite, whose testpaths are ``tests/``). The scripts are loaded with
``lab_scripts.load_script``."""

from pathlib import Path

import pytest

from brachia_cli.robot.model import load_robot


@pytest.fixture(scope="session")
def robot():
    return load_robot()


@pytest.fixture(scope="session")
def default_checkpoint() -> Path:
    """The shipped default policy's checkpoint: the trained policy the probes read (the
    notebook keeps no checkpoint of its own)."""
    from brachia_cli.policy.runs import resolve_checkpoint

    return resolve_checkpoint(None)
