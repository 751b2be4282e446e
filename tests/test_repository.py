"""The repository as a product: the tracked tree keeps its size budget, the user docs
describe the product (no diary of work periods), and every path they name exists."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: The README's stated budget for the tracked tree.
SIZE_BUDGET_MB = 40

#: Phrases that narrate the work instead of describing the product.
NARRATION = re.compile(
    r"\b(first|second|third|fourth|fifth|sixth|seventh|eighth|ninth|tenth|eleventh|"
    r"twelfth|\d+(st|nd|rd|th))\s+(session|work period|period)\b|\bthis session\b|"
    r"\bissue[- ]\d+\b",
    re.IGNORECASE,
)


def _tracked() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                             check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [ROOT / p for p in out.decode().split("\0") if p]


def _user_docs() -> list[Path]:
    return [ROOT / "README.md", ROOT / "courses" / "README.md",
            ROOT / "policies" / "default" / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def test_the_tracked_tree_keeps_the_readme_s_size_budget():
    size = sum(p.stat().st_size for p in _tracked() if p.is_file())
    assert size <= SIZE_BUDGET_MB * 1e6, f"tracked tree {size / 1e6:.1f} MB"
    assert f"{SIZE_BUDGET_MB} MB" in (ROOT / "README.md").read_text()


def test_no_notebook_inside_the_user_docs():
    assert not (ROOT / "docs" / "results").exists()
    assert (ROOT / "lab" / "README.md").is_file()


@pytest.mark.parametrize("doc", _user_docs(), ids=lambda p: str(p.relative_to(ROOT)))
def test_user_docs_describe_the_product_not_the_work(doc):
    hits = [line.strip() for line in doc.read_text().splitlines() if NARRATION.search(line)]
    assert not hits, hits


def test_the_narration_pattern_catches_a_diary():
    assert NARRATION.search("measured in the tenth session")
    assert NARRATION.search("the issue-14 run")
    assert not NARRATION.search("a session of 60 s trials on flat400")


@pytest.mark.parametrize("doc", _user_docs(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_repository_path_a_user_doc_names_exists(doc):
    """Backquoted or linked paths under the repository's own folders must exist."""
    roots = ("docs/", "lab/", "policies/", "courses/", "robots/", "scripts/", "brachia_cli/",
             "plugins/", "tests/")
    text = doc.read_text()
    candidates = re.findall(r"`([^`\s]+)`", text) + re.findall(r"\]\(([^)\s]+)\)", text)
    missing = []
    for raw in candidates:
        path = raw.split("#")[0].split("::")[0].rstrip(".,:;")
        placeholder = re.search(r"[A-Z]{3,}", path)  # policies/NAME/, runs/RUN
        built = "/_data" in path  # made when a wheel is built
        if (not path.startswith(roots) or placeholder or built
                or any(c in path for c in "*<>{}|")):
            continue
        base = doc.parent if raw.startswith((".", "img/")) else ROOT
        if not (base / path).exists() and not (doc.parent / path).exists():
            missing.append(path)
    assert not missing, missing


def test_ci_runs_exactly_the_readme_s_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    command = ("python3 -m venv .venv && . .venv/bin/activate && "
               "pip install -q -e '.[test]' && pytest -q")
    assert command in readme.splitlines() and command in ci.splitlines()


def test_the_readme_s_quick_start_is_the_quick_preset():
    lines = (ROOT / "README.md").read_text().splitlines()
    quick = [line for line in lines
             if line.startswith("python3 -m venv") and "brachia train" in line]
    assert quick == ["python3 -m venv .venv && . .venv/bin/activate && pip install -e . && "
                     "brachia train --quick"]
