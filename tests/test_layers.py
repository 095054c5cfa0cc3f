"""The package keeps its layering: no import cycles, and every import points down a layer.

The import graph is read from the source with ``ast`` (every ``import`` statement, at module
level, inside functions and under ``TYPE_CHECKING`` alike), so a lazy import cannot hide
an upward dependency.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "mj_manipulator"

#: Subpackages from the bottom layer up. A module may import its own subpackage and the
#: ones listed before it, never one listed after it.
LAYERS = [
    "core",
    "world",
    "grippers",
    "tsr",
    "collision",
    "trajectory",
    "planning",
    "model",
    "arms",
    "execution",
    "control",
    "scenarios",
    "skills",
    "datasets",
    "bt",
    "demos",
    "batch",
    "apps",
]
RANK = {name: i for i, name in enumerate(LAYERS)}
#: Top-level modules that only re-export names under the paths the documentation uses.
FACADES = {"__init__", "__main__", "arm", "config", "teleop", "primitives"}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__" and len(parts) > 1:
        parts = parts[:-1]
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in (SRC / PACKAGE).rglob("*.py")}


def _imports(path: Path, module: str, known: set[str]) -> set[str]:
    """Package-internal modules imported anywhere in ``path``."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_package = path.name == "__init__.py"
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base if is_package else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                stem = ".".join([*base, node.module] if node.module else base)
            else:
                stem = node.module or ""
            names = [f"{stem}.{alias.name}" for alias in node.names] + [stem]
        else:
            continue
        for name in names:
            while name and name not in known:  # "pkg.mod.Name" -> "pkg.mod"
                name = name.rpartition(".")[0]
            if name and name != module:
                out.add(name)
    return out


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    known = set(modules)
    return {m: _imports(p, m, known) for m, p in modules.items()}


def _layer(module: str) -> str:
    parts = module.split(".")
    return "__init__" if len(parts) == 1 else parts[1]


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_every_subpackage_has_a_layer():
    layers = {_layer(m) for m in _modules()} - FACADES
    assert layers <= set(LAYERS), f"subpackages without a layer: {sorted(layers - set(LAYERS))}"


def test_no_import_cycles():
    assert _cycles(_graph()) == []


def test_imports_point_down():
    upward = defaultdict(list)
    for module, targets in _graph().items():
        source = _layer(module)
        if source in FACADES:
            continue
        for target in targets:
            layer = _layer(target)
            if layer in FACADES:
                upward[module].append(f"{target} (a re-export module; import the real one)")
            elif layer != source and RANK[layer] > RANK[source]:
                upward[module].append(target)
    assert not upward, "imports from a higher layer:\n" + "\n".join(
        f"  {m} -> {', '.join(sorted(t))}" for m, t in sorted(upward.items())
    )


def test_subpackages_say_what_they_own():
    for layer in LAYERS:
        init = SRC / PACKAGE / layer / "__init__.py"
        doc = ast.get_docstring(ast.parse(init.read_text())) or ""
        assert len(doc.split()) >= 15, f"{layer}/__init__.py needs a paragraph on what it owns"


@pytest.mark.parametrize(
    "graph, expected",
    [
        ({"a": {"b"}, "b": {"a"}}, [["a", "b"]]),
        ({"a": {"b"}, "b": {"c"}, "c": set()}, []),
        ({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}, [["a", "b", "c"]]),
    ],
)
def test_cycle_finder_finds_cycles(graph, expected):
    assert _cycles(graph) == expected


def test_import_reader_sees_lazy_and_type_checking_imports(tmp_path):
    source = tmp_path / "mod.py"
    source.write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from pkg.b import Thing\n"
        "def f():\n    import pkg.c\n    from pkg import d\n"
    )
    found = _imports(source, "pkg.a", {"pkg", "pkg.a", "pkg.b", "pkg.c", "pkg.d"})
    assert found == {"pkg", "pkg.b", "pkg.c", "pkg.d"}
