"""The house rules on tot's own source (issue 23): no import cycle among tot's modules, counting
function-level imports; no module over 500 lines."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent / "tot"
MAX_LINES = 500
# known exceptions, each with its reason (to be split by their owners)
LONG: dict[str, str] = {}
# cycles in files other helpers own (issue 23), each with its reason; any other cycle fails
KNOWN_CYCLES: dict[frozenset, str] = {}


def modules() -> dict[str, Path]:
    """Dotted name -> file of every module under tot/ (a package by its __init__.py)."""
    out = {}
    for f in sorted(ROOT.rglob("*.py")):
        parts = list(f.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def imports(name: str, f: Path, known: set[str]) -> set[str]:
    """The tot modules that module ``name`` imports anywhere (module level, functions, methods;
    ``from pkg import mod`` counts as an import of pkg.mod when that is a module)."""
    is_pkg = f.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    out = set()
    for node in ast.walk(ast.parse(f.read_text(), str(f))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                pkg = base[:len(base) - node.level + 1]
                mod = ".".join(pkg + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in known:  # the deepest tot module named
                t = t.rpartition(".")[0]
            if t and t != name and t.startswith("tot"):
                out.add(t)
    return out


def graph() -> dict[str, set[str]]:
    mods = modules()
    known = set(mods)
    g = {name: imports(name, f, known) for name, f in mods.items()}
    # a package's __init__ importing its own submodules is not a cycle with them (the import
    # system runs __init__ first); a submodule importing its package means its __init__
    for name in g:
        g[name] = {t for t in g[name] if not name.startswith(t + ".")}
    return g


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]
    for root in g:
        if root in index:
            continue
        work = [(root, iter(sorted(g[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in g:
                    continue
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(g[w]))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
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
    return out


def test_cycle_detector_finds_a_cycle():
    """The detector itself: a two-module and a three-module cycle are found, a chain is not."""
    g = {"a": {"b"}, "b": {"a"}, "c": {"d"}, "d": {"e"}, "e": {"c"}, "f": {"a"}}
    assert sorted(cycles(g)) == [["a", "b"], ["c", "d", "e"]]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []


def test_imports_resolve_function_level_and_relative():
    g = graph()
    assert "tot.problem" in g["tot.certify"]  # module level, relative
    assert "tot.solvers.base" in g["tot.api"]  # function level


def test_no_import_cycle():
    found = [c for c in cycles(graph()) if not any(set(c) <= k for k in KNOWN_CYCLES)]
    assert not found, "import cycles among tot's modules (function-level imports count): " + "; ".join(
        " <-> ".join(c) for c in found)


@pytest.mark.parametrize("name", sorted(modules()))
def test_module_length(name):
    f = modules()[name]
    rel = f.relative_to(ROOT.parent).as_posix()
    n = len(f.read_text().splitlines())
    if rel in LONG:
        pytest.skip(f"{rel}: {n} lines, known exception: {LONG[rel]}")
    assert n <= MAX_LINES, f"{rel}: {n} lines (at most {MAX_LINES}: split it by theme)"
