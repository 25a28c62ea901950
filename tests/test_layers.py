"""The house as drawn in docs/ARCHITECTURE.md ("Layers"): no import circle between the modules of
src/mpsshear, and no import from a lower layer up into a higher one.

Every ``import`` and ``from ... import`` of every module is read with ``ast`` (function-level imports
included: a lazy import is still a dependency), resolved to the module it names (``from pkg import
name`` is the submodule ``pkg.name`` when there is one, else ``pkg``). ``mpsshear.study`` may be a module
or a package: the patterns below match both. The reference solver imports nothing of mpsshear.
"""

from __future__ import annotations

import ast
import fnmatch
from functools import lru_cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "mpsshear"

#: the layers from the ground up (docs/ARCHITECTURE.md): a module may import its own layer and those below.
#: Patterns are fnmatch globs on dotted module names; the first layer whose pattern matches a module owns it.
LAYERS = [
    ("data model", ["mpsshear", "mpsshear.errors", "mpsshear.messages", "mpsshear.datamodel", "mpsshear.case", "mpsshear.case_flags",
                    "mpsshear.region", "mpsshear.progress", "mpsshear.analytic", "mpsshear.analytic_bodies",
                    "mpsshear.synthetic", "mpsshear.synthetic.*", "mpsshear.synthetic_bodies",
                    "mpsshear.references", "mpsshear.references.*",
                    "mpsshear.report.atomic"]),
    ("neighbours", ["mpsshear.neighbors", "mpsshear.neighbors.*"]),
    ("io", ["mpsshear.io", "mpsshear.io.*"]),
    ("geometry", ["mpsshear.geometry", "mpsshear.geometry.*", "mpsshear.particle_checks"]),
    ("estimators", ["mpsshear.estimators", "mpsshear.estimators.*"]),
    ("forces", ["mpsshear.forces", "mpsshear.forces.*"]),
    ("report", ["mpsshear.report", "mpsshear.report.*"]),
    ("analysis", ["mpsshear.analysis", "mpsshear.analysis.*"]),
    ("runs", ["mpsshear.study", "mpsshear.study.*", "mpsshear.study_*", "mpsshear.demo", "mpsshear.cli"]),
]


def _modules(src: Path) -> dict[str, Path]:
    out = {}
    for path in sorted(src.rglob("*.py")):
        parts = list(path.relative_to(src.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(name: str, modules: dict) -> str | None:
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def import_graph(src: Path = SRC, top: str = "mpsshear") -> dict[str, set[str]]:
    """Module -> the modules of the same top package it imports (anywhere in its body)."""
    modules = _modules(src)
    graph = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        found = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in modules else mod for a in node.names]
            else:
                continue
            for target in targets:
                if target == top or target.startswith(top + "."):
                    resolved = _resolve(target, modules) or target  # (a package other than src's: as named)
                    if resolved != name:
                        found.add(resolved)
        graph[name] = found
    return graph


def layer_of(module: str) -> int:
    for rank, (_, patterns) in enumerate(LAYERS):
        if any(fnmatch.fnmatchcase(module, p) for p in patterns):
            return rank
    raise AssertionError(f"{module} is in no layer of tests/test_layers.py LAYERS: add it where "
                         "docs/ARCHITECTURE.md draws it")


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


@lru_cache(maxsize=1)
def _src_graph() -> dict[str, set[str]]:
    return import_graph()


def test_no_import_circle():
    assert cycles(_src_graph()) == []


def test_no_upward_import():
    graph = _src_graph()
    upward = [f"{m} ({LAYERS[layer_of(m)][0]}) imports {t} ({LAYERS[layer_of(t)][0]})"
              for m, targets in sorted(graph.items()) for t in sorted(targets) if layer_of(t) > layer_of(m)]
    assert upward == []


def package_of(module: str, top: str = "mpsshear") -> str:
    """The room ``farm-studio look`` draws a module in: ``mpsshear.X`` for ``mpsshear.X.Y...``."""
    return ".".join(module.split(".")[:2]) if module.startswith(top + ".") else module


def package_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """The module graph collapsed to packages and top-level modules (arrows inside one dropped)."""
    out: dict[str, set[str]] = {}
    for m, targets in graph.items():
        out.setdefault(package_of(m), set()).update(package_of(t) for t in targets if package_of(t) != package_of(m))
    return out


def test_no_circle_between_packages():
    """Not only modules: no two subpackages (or top-level modules) import each other, directly or round
    a loop (analysis -> report only, never back)."""
    assert cycles(package_graph(_src_graph())) == []


#: the house's room size (issue 21): a module over this many lines says in its docstring why it is "one piece"
MAX_LINES = 500


def oversized(src: Path = SRC) -> list[str]:
    """Modules under ``src`` over :data:`MAX_LINES` lines whose docstring does not say why they are one piece."""
    out = []
    for path in sorted(src.rglob("*.py")):
        text = path.read_text()
        if len(text.splitlines()) > MAX_LINES and "one piece" not in (ast.get_docstring(ast.parse(text)) or ""):
            out.append(f"{path.relative_to(src.parent)} ({len(text.splitlines())} lines)")
    return out


def test_no_module_over_500_lines_without_a_reason():
    assert oversized() == []


def test_the_size_check_finds_a_large_module(tmp_path):
    pkg = tmp_path / "mpsshear"
    pkg.mkdir()
    body = "x = 1\n" * MAX_LINES
    (pkg / "large.py").write_text('"""A large module."""\n' + body)
    (pkg / "kept.py").write_text('"""Kept as one piece: its parts share one state."""\n' + body)
    (pkg / "small.py").write_text(body)
    assert oversized(pkg) == [f"mpsshear/large.py ({MAX_LINES + 1} lines)"]


def test_reference_solver_imports_nothing_of_mpsshear():
    graph = import_graph(ROOT / "reference_solver", top="mpsshear")
    assert {m: sorted(t) for m, t in graph.items() if t} == {}


def test_the_checks_find_what_they_look_for(tmp_path):
    """The checks themselves: a planted circle and a planted upward import are found."""
    pkg = tmp_path / "mpsshear"
    (pkg / "geometry").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "errors.py").write_text("def f():\n    from mpsshear.geometry import a\n")  # function-level, upward
    (pkg / "geometry" / "__init__.py").write_text("")
    (pkg / "geometry" / "a.py").write_text("from mpsshear.geometry import b\n")
    (pkg / "geometry" / "b.py").write_text("from . import a\n")
    graph = import_graph(pkg)
    assert cycles(graph) == [["mpsshear.geometry.a", "mpsshear.geometry.b"]]
    assert graph["mpsshear.errors"] == {"mpsshear.geometry.a"}
    assert layer_of("mpsshear.geometry.a") > layer_of("mpsshear.errors")
    assert layer_of("mpsshear.study") == layer_of("mpsshear.study.runs") == LAYERS.index(LAYERS[-1])
    assert layer_of("mpsshear.analysis.tables") > layer_of("mpsshear.report.markdown")
    # a circle between packages that no module circle shows: report.x -> analysis.a -> report.y
    (pkg / "report").mkdir()
    (pkg / "report" / "__init__.py").write_text("")
    (pkg / "report" / "x.py").write_text("from mpsshear.geometry import a\n")
    (pkg / "report" / "y.py").write_text("")
    (pkg / "geometry" / "c.py").write_text("import mpsshear.report.y\n")
    graph = import_graph(pkg)
    assert cycles(graph) == [["mpsshear.geometry.a", "mpsshear.geometry.b"]]  # no module circle through report
    assert cycles(package_graph(graph)) == [["mpsshear.geometry", "mpsshear.report"]]
    solver = tmp_path / "reference_solver"
    solver.mkdir()
    (solver / "__init__.py").write_text("")
    (solver / "run.py").write_text("def f():\n    import mpsshear.io\n")
    assert import_graph(solver, top="mpsshear") == {"reference_solver": set(), "reference_solver.run": {"mpsshear.io"}}
