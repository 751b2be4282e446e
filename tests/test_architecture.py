"""The house's shape: brachia_cli's own imports form no circle, and each floor imports only
the floors beneath it (docs/architecture.md). Read with ``ast``, so nothing is imported."""

from __future__ import annotations

import ast
from pathlib import Path

import brachia_cli

PACKAGE = Path(brachia_cli.__file__).resolve().parent

#: The floors, lowest first. A module may import its own floor's modules and any floor
#: below it, never one above. Top-level modules and subpackages are named alike.
FLOORS = [
    {"errors", "plugins", "threads", "timing", "progress", "provenance", "resources"},
    {"robot", "course", "envelope"},
    {"builtin"},
    {"engines"},
    {"task"},
    {"deploy", "policy"},
    {"evaluation"},
    {"train"},
    {"analysis"},
    {"release"},
    {"commands"},
    {"cli"},
]


def _module_name(path: Path) -> str:
    parts = ["brachia_cli", *path.relative_to(PACKAGE).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in PACKAGE.rglob("*.py")}


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The brachia_cli modules ``name`` imports, at any depth of its code."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = ".".join(package[: len(package) - node.level + 1]) if node.level else ""
            module = ".".join(x for x in (base, node.module) if x)
            targets = [module] + [f"{module}.{a.name}" for a in node.names]
        else:
            continue
        out.update(t for t in targets if t in modules and t != name)
    return out


def import_graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One circle of the graph, or None (depth-first, white/grey/black)."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def _room(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_the_package_imports_form_no_circle():
    assert _cycle(import_graph()) is None


def test_the_cycle_finder_finds_a_circle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_every_room_sits_on_a_floor():
    rooms = {_room(m) for m in _modules()} - {""}
    placed = set().union(*FLOORS)
    assert rooms <= placed, f"not on any floor: {sorted(rooms - placed)}"


def test_each_floor_imports_only_the_floors_beneath_it():
    level = {room: i for i, floor in enumerate(FLOORS) for room in floor}
    upward = []
    for module, targets in import_graph().items():
        for target in targets:
            src, dst = _room(module), _room(target)
            if src and dst and src != dst and level[dst] > level[src]:
                upward.append(f"{module} -> {target}")
    assert not upward, "imports from a floor above:\n" + "\n".join(sorted(upward))


def test_the_package_never_imports_a_plugin_package_by_name():
    """Built-in plugins live in brachia_cli.builtin; anything else arrives by entry point."""
    offenders = []
    for name, path in _modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and not node.level:
                root = node.module.split(".")[0]
                if root.startswith("brachia") and root != "brachia_cli":
                    offenders.append(f"{name}: {node.module}")
            elif isinstance(node, ast.Import):
                offenders += [f"{name}: {a.name}" for a in node.names
                              if a.name.startswith("brachia") and
                              not a.name.startswith("brachia_cli")]
    assert not offenders
