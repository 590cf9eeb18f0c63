"""The import graph of the ``generator`` package has no cycle, and ``import generator`` stays light.

Every ``import`` and ``from ... import`` statement of every module is read with :mod:`ast` -- at module
level and inside functions alike: a function-level import is how a module reaches another lazily, and a
lazy import that points back up the floors is a cycle just the same, only one that waits for the call
to fail or to tie two modules together.  Relative imports are resolved against the importing module's
package; ``from X import name`` is an edge to ``X.name`` when that is a module of the package, else to
``X``, and to each package above it whose ``__init__`` the import runs.  A module's implicit import of
its own ancestor packages is not an edge (every submodule has it); an explicit one (``from . import
CLASSES``) is.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = "generator"


def modules(root: Path = ROOT, package: str = PACKAGE) -> dict[str, Path]:
    """Dotted module name -> file, for every .py file of the package (a package is its __init__.py)."""
    out = {}
    for path in sorted((root / package).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def imported(name: str, path: Path, known: set[str]) -> set[str]:
    """The package's modules that module ``name`` (file ``path``) imports, anywhere in its body."""
    is_package = path.name == "__init__.py"
    here = name if is_package else name.rpartition(".")[0]  # the package relative imports start from
    edges = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")
                base = base[:len(base) - (node.level - 1)]
                if not base:
                    raise AssertionError(f"{name}: relative import beyond the top of the package")
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            targets = [f"{module}.{alias.name}" if f"{module}.{alias.name}" in known else module
                       for alias in node.names]
        else:
            continue
        for target in targets:
            # "import generator.corpus.run" runs generator.corpus.run and, first, the __init__ of each package
            # above it that the importer does not sit in already (those it has loaded: its own ancestors)
            parts = target.split(".")
            while parts and ".".join(parts) not in known:
                parts.pop()
            if parts and ".".join(parts) != name:
                edges.add(".".join(parts))  # what the statement names, an ancestor package too
            for k in range(len(parts) - 1, 0, -1):  # the packages above it that the import runs
                module = ".".join(parts[:k])
                if not name.startswith(module + "."):
                    edges.add(module)
    return edges


def import_graph(root: Path = ROOT, package: str = PACKAGE) -> dict[str, set[str]]:
    mods = modules(root, package)
    known = set(mods)
    return {name: imported(name, path, known) for name, path in mods.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a list of nodes (first == last), or None (depth-first search)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def tangles(graph: dict[str, set[str]]) -> set[frozenset[str]]:
    """The strongly connected components of more than one module (Tarjan): each holds at least one cycle."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out = set()

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while True:
                w = stack.pop()
                part.append(w)
                if w == v:
                    break
            if len(part) > 1:
                out.add(frozenset(part))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


KNOWN_TANGLES: set[frozenset[str]] = set()
"""Cycles the package is known to have (none): the test below fails on any cycle not listed, and on a listed
one that is gone (so that the list stays true)."""


def test_the_cycle_finder_finds_a_cycle_and_resolves_relative_imports(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .sub import b\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "b.py").write_text("def f():\n    from ..c import g\n")  # function level, two dots up
    (pkg / "c.py").write_text("import pkg.a\n")
    graph = import_graph(tmp_path, "pkg")
    assert graph["pkg.a"] == {"pkg.sub.b", "pkg.sub"} and graph["pkg.sub.b"] == {"pkg.c"} and graph["pkg.c"] == {"pkg.a"}
    assert find_cycle(graph) == ["pkg.a", "pkg.sub.b", "pkg.c", "pkg.a"]
    assert tangles(graph) == {frozenset({"pkg.a", "pkg.sub.b", "pkg.c"})}
    (pkg / "c.py").write_text("from . import sub\n")  # the package, not a module of it: an edge to pkg.sub
    graph = import_graph(tmp_path, "pkg")
    assert graph["pkg.c"] == {"pkg.sub"} and find_cycle(graph) is None and tangles(graph) == set()


def test_the_generator_package_has_no_import_cycle_but_the_known_ones():
    graph = import_graph()
    assert "generator.api" in graph and graph["generator.api"]  # the walk saw the package
    found = tangles(graph)
    for part in found - KNOWN_TANGLES:
        sub = {m: graph[m] & part for m in part}
        raise AssertionError("import cycle: " + " -> ".join(find_cycle(sub)))
    assert found == KNOWN_TANGLES, f"no longer a cycle (take it out of KNOWN_TANGLES): {KNOWN_TANGLES - found}"


def test_import_generator_is_light_and_the_functions_are_plain():
    code = ("import sys, types, generator\n"
            "heavy = [m for m in ('numpy', 'torch', 'h5py', 'scipy', 'numba') if m in sys.modules]\n"
            "assert not heavy, heavy\n"
            "for name in ('simulate', 'sweep', 'train', 'evaluate', 'adapt'):\n"
            "    f = getattr(generator, name)\n"
            "    assert isinstance(f, types.FunctionType), (name, type(f))\n"
            "    assert name in dir(generator), name\n"
            "import generator.simulator, generator.corpus.run\n"  # importing the modules changes nothing
            "assert isinstance(generator.simulate, types.FunctionType) and generator.simulate.__module__ == 'generator.api'\n"
            "assert isinstance(generator.sweep, types.FunctionType)\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


FLOORS = (  # from the ground up (docs/architecture.md); a module may import its own floor and the ones below
    ("ground", ("generator._version", "generator.errors", "generator.validation", "generator.threads", "generator.params",
                "generator.bearing",
                "generator.analysis", "generator.io")),
    ("config", ("generator.config",)),
    ("physics", ("generator.physics",)),
    ("signal chain", ("generator.chain",)),
    ("one record", ("generator.simulator",)),
    ("real records", ("generator.realdata", "generator.realdata.compare", "generator.plots")),
    ("orchestration", ("generator.corpus", "generator.corpus_export", "generator.machine_setup", "generator.ml",
                       "generator.life")),
    ("face", ("generator", "generator.api", "generator.cli", "generator.commands", "generator.__main__")),
)

KNOWN_UPWARD: set[tuple[str, str]] = set()


def floor_of(module: str) -> int:
    best = None
    for level, (_, prefixes) in enumerate(FLOORS):
        for prefix in prefixes:
            below = module.startswith(prefix + ".") and prefix != PACKAGE  # the package's face is its __init__ only
            if (module == prefix or below) and (best is None or len(prefix) > best[1]):
                best = (level, len(prefix))
    assert best is not None, f"{module}: on no floor (add it to FLOORS)"
    return best[0]


def test_imports_flow_down_the_floors():
    graph = import_graph()
    upward = {(m, d) for m, targets in graph.items() for d in targets if floor_of(d) > floor_of(m)}
    for m, d in sorted(upward - KNOWN_UPWARD):
        raise AssertionError(f"{m} ({FLOORS[floor_of(m)][0]}) imports {d} ({FLOORS[floor_of(d)][0]}), a floor above")
    assert upward == KNOWN_UPWARD, f"no longer upward (take it out of KNOWN_UPWARD): {KNOWN_UPWARD - upward}"
    assert floor_of("generator.physics.paper") == 2 and floor_of("generator") == len(FLOORS) - 1
    with pytest.raises(AssertionError, match="on no floor"):
        floor_of("generator.newcomer")
