"""The package's structure: no import cycles among its modules, no module over 500 lines.

Every module under ``shakerctl/`` is parsed with :mod:`ast` and every import is read, those
inside functions and ``if TYPE_CHECKING:`` blocks included (an import deferred into a function
still ties the two modules together).  ``from package import name`` counts as an import of
``package.name`` when that is a module, else of ``package``.  The cycles are the strongly
connected components of that graph with more than one module (or a module importing itself).

The cycles and long modules still present in code this test does not cover are listed in
:data:`KNOWN_CYCLES` and :data:`KNOWN_LONG` with a reason; the test checks both lists are
exactly current, so it fails when one is fixed (remove it from the list) or a new one appears.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "shakerctl"
PACKAGE = ROOT / "shakerctl"
MAX_LINES = 500

#: cycles still present, each with its reason
KNOWN_CYCLES: dict[frozenset[str], str] = {}
#: modules over MAX_LINES lines, each with its reason
KNOWN_LONG: dict[str, str] = {}


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_pkg = path.name == "__init__.py"
    here = name.split(".") if is_pkg else name.split(".")[:-1]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                found.add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[:len(here) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            for alias in node.names:
                sub = f"{mod}.{alias.name}"
                found.add(sub if sub in modules else mod)
    return {m for m in found if m in modules and m != name} | (
        {name} if name in found and not is_pkg else set())


def import_graph() -> dict[str, set[str]]:
    """Every ``shakerctl`` module and the ``shakerctl`` modules it imports."""
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def cycles(graph: dict[str, set[str]]) -> set[frozenset[str]]:
    """The strongly connected components with a cycle (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: set[frozenset[str]] = set()

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph[v]:
                out.add(frozenset(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_cycle_finder_finds_a_known_cycle() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": {"e"}}
    assert cycles(graph) == {frozenset("abc"), frozenset("e")}


def test_function_level_imports_are_read() -> None:
    graph = import_graph()
    # shakerctl.report.sections imports the linear model; a lazily imported CLI command
    # module still shows its edges
    assert "shakerctl.model.linear" in graph["shakerctl.report.sections"]
    assert len(graph) > 50


def test_no_import_cycles() -> None:
    found = cycles(import_graph())
    new = found - set(KNOWN_CYCLES)
    assert not new, "import cycles: " + "; ".join(" <-> ".join(sorted(c)) for c in new)
    fixed = set(KNOWN_CYCLES) - found
    assert not fixed, "no longer cycles (remove from KNOWN_CYCLES): " + "; ".join(
        " <-> ".join(sorted(c)) for c in fixed)


def test_no_module_over_500_lines() -> None:
    lengths = {name: len(path.read_text(encoding="utf-8").splitlines())
               for name, path in _modules().items()}
    long = {n for n, k in lengths.items() if k > MAX_LINES}
    assert long == set(KNOWN_LONG), {n: lengths[n] for n in long ^ set(KNOWN_LONG)}


#: the types of a machine and of one of its configurations
MACHINE_TYPES = {"NetworkMachine", "Configuration", "Network", "Assembly"}


def _type_tests(tree: ast.AST) -> list[tuple[int, str]]:
    """Every ``isinstance(x, T)`` of the tree whose ``T`` names a machine or configuration
    type (alone, in a tuple or a union)."""
    found = []
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                and node.func.id == "isinstance" and len(node.args) == 2):
            names = {n.id if isinstance(n, ast.Name) else n.attr
                     for n in ast.walk(node.args[1]) if isinstance(n, ast.Name | ast.Attribute)}
            hit = names & MACHINE_TYPES
            if hit:
                found.append((node.lineno, ", ".join(sorted(hit))))
    return found


def test_the_type_counter_finds_a_type_test() -> None:
    tree = ast.parse("if isinstance(m, NetworkMachine | Plant):\n    pass\n"
                     "ok = isinstance(x, tuple)\n")
    assert _type_tests(tree) == [(1, "NetworkMachine")]


def test_no_type_test_on_machines_or_configurations() -> None:
    """One machine type: no code chooses a path by testing whether it holds a machine or a
    configuration of some kind (an assembly is the one other input the linear model takes)."""
    allowed = {("model/linear.py", "Assembly")}
    found = []
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG).as_posix()
        for line, names in _type_tests(ast.parse(path.read_text(encoding="utf-8"))):
            if (rel, names) not in allowed:
                found.append(f"{rel}:{line} isinstance(..., {names})")
    assert not found, "\n".join(found)
