"""No import cycle among the modules of harness/, reference/ and fmu_src/ (issue 21).

The imports are read with :mod:`ast`: every ``import`` statement, also those inside functions (a
lazy import is still a dependency), not those under ``if TYPE_CHECKING:`` (they never run).
They are resolved to the modules of the three folders (relative imports against the importing
module's package; the flat imports of fmu_src's scripts, which the FMUs ship side by side, to
fmu_src's modules), and the graph is searched for cycles. An import of a package's submodule
counts as an edge to that submodule, not to the package's ``__init__``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("harness", "reference", "fmu_src")


def module_files(root: Path = ROOT) -> dict[str, Path]:
    """Dotted module name -> file, for every .py file of the three packages."""
    found = {}
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            found[name] = path
    return found


def _resolve(target: str, known: dict[str, Path], importer: str) -> str | None:
    """The known module ``target`` names (itself or its longest known prefix), else None."""
    if importer.startswith("fmu_src.") and f"fmu_src.{target}" in known:
        return f"fmu_src.{target}"  # a script's flat import of a module beside it
    while target:
        if target in known:
            return target
        target = target.rpartition(".")[0]
    return None


def _base(node: ast.ImportFrom, importer: str, is_package: bool) -> str:
    if not node.level:
        return node.module or ""
    package = importer if is_package else importer.rpartition(".")[0]
    for _ in range(node.level - 1):
        package = package.rpartition(".")[0]
    return f"{package}.{node.module}" if node.module else package


def _type_checking(node: ast.AST) -> bool:
    test = getattr(node, "test", None)
    return isinstance(node, ast.If) and (
        isinstance(test, ast.Name) and test.id == "TYPE_CHECKING"
        or isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _run_time_nodes(tree: ast.AST):
    """Every node of ``tree`` except the bodies of ``if TYPE_CHECKING:``."""
    todo = [tree]
    while todo:
        node = todo.pop()
        yield node
        children = ast.iter_child_nodes(node)
        if _type_checking(node):
            children = [*node.orelse]
        todo.extend(children)


def imports_of(name: str, path: Path, known: dict[str, Path]) -> set[str]:
    """The known modules that module ``name`` (file ``path``) imports when it runs."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_package = path.name == "__init__.py"
    targets: list[str] = []
    for node in _run_time_nodes(tree):
        if isinstance(node, ast.Import):
            targets += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _base(node, name, is_package)
            targets += [f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base
                        for alias in node.names]
    return {m for t in targets if (m := _resolve(t, known, name)) and m != name}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as ``[a, b, ..., a]``, or None (iterative depth-first search)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    for start in sorted(graph):
        if state.get(start):
            continue
        path, stack = [start], [iter(sorted(graph[start]))]
        state[start] = 1
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            elif not state.get(nxt):
                state[nxt] = 1
                path.append(nxt)
                stack.append(iter(sorted(graph.get(nxt, ()))))
    return None


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    known = module_files(root)
    return {name: imports_of(name, path, known) for name, path in known.items()}


def test_no_import_cycle():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_graph_sees_imports():
    """The parser resolves absolute, lazy, relative and flat imports (else the test is empty)."""
    graph = import_graph()
    assert "harness.sweep.servo_study" in graph["harness.sweep.studies"]
    assert "harness.sweep.coarse" in graph["harness.sweep.servo_study"]  # a lazy import
    assert "fmu_src.mbss_fmu_base" in graph["fmu_src.mbss_plant_core"]  # a flat import
    assert "harness.layers" in graph["harness.scenario"]  # a relative import
    assert any(m.startswith("reference.") for m in graph["harness.layers"])


@pytest.mark.parametrize("edges, cycle", [
    ({"a": {"b"}, "b": {"c"}, "c": {"a"}}, ["a", "b", "c", "a"]),
    ({"a": {"b"}, "b": set(), "c": {"b"}}, None),
])
def test_find_cycle_names_the_cycle(edges, cycle):
    assert find_cycle(edges) == cycle


def test_relative_imports_resolve(tmp_path):
    pkg = tmp_path / "harness"
    (pkg / "sub").mkdir(parents=True)
    for p in ("reference", "fmu_src"):
        (tmp_path / p).mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from . import b\n")
    (pkg / "sub" / "b.py").write_text("def f():\n    from ..a import x\n")
    (pkg / "a.py").write_text("from .sub import b\n")
    (pkg / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                              "    from harness import a\nelse:\n    from . import sub\n")
    graph = import_graph(tmp_path)
    assert graph["harness.sub.b"] == {"harness.a"}
    assert graph["harness.c"] == {"harness.sub"}
    assert find_cycle(graph) == ["harness.a", "harness.sub.b", "harness.a"]
