"""The notebook's scripts, for their tests: where they are, and each imported as a module
(the scripts are not a package). Its own name, not ``conftest``, so that these tests can
run in one session with ``tests/`` (whose conftest has a ``load_script`` of its own)."""

import importlib.util
from pathlib import Path

#: the repository, and the notebook's scripts in it
REPO = Path(__file__).resolve().parents[2]
SCRIPTS = REPO / "lab" / "scripts"
#: the notebook's run records (config, git, metrics.jsonl.gz, checkpoints.json)
LAB_RUNS = REPO / "lab" / "runs"


def load_script(name: str):
    """lab/scripts/NAME.py imported as a module."""
    path = SCRIPTS / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
