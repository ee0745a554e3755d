"""The import graph of the package: every import, at module level or inside a function.

Usage: ``python tools/import_graph.py [--edges] [--wings]``.  Prints the modules, the import
edges, the cycles (strongly connected components) and, with ``--wings``, the imports that run from
a lower stage to a higher one according to :data:`lagrange_gen._wings.WINGS`.
"""
from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = "lagrange_gen"


def modules(root: Path = ROOT) -> dict[str, Path]:
    """Every module of the package by dotted name (a package by its ``__init__``)."""
    out = {}
    for path in sorted((root / PKG).rglob("*.py")):
        rel = path.relative_to(root).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(name: str, mods: dict[str, Path]) -> str | None:
    """The longest module name that ``name`` starts with."""
    parts = name.split(".")
    while parts:
        cand = ".".join(parts)
        if cand in mods:
            return cand
        parts.pop()
    return None


def edges(mods: dict[str, Path]) -> dict[str, set[str]]:
    """``{module: {imported module, ...}}`` over every import statement in the package."""
    out: dict[str, set[str]] = {m: set() for m in mods}
    for mod, path in mods.items():
        is_pkg = path.name == "__init__.py"
        base = mod.split(".") if is_pkg else mod.split(".")[:-1]
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    anchor = base[: len(base) - (node.level - 1)] if node.level > 1 else base
                    head = ".".join(anchor + ([node.module] if node.module else []))
                else:
                    head = node.module or ""
                targets = [f"{head}.{a.name}" for a in node.names] + [head]
                # ``from x import name``: the submodule ``x.name`` if it is one, else ``x``
                targets = [t for t in targets if t]
                resolved = {f"{head}.{a.name}" for a in node.names if f"{head}.{a.name}" in mods}
                if resolved:
                    targets = sorted(resolved)
                else:
                    targets = [head]
            elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module":
                if node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str):
                    name = node.args[0].value
                    if name.startswith("."):
                        pkg = ".".join(base)
                        lvl = len(name) - len(name.lstrip("."))
                        anchor = base[: len(base) - (lvl - 1)] if lvl > 1 else base
                        name = ".".join(anchor + [name.lstrip(".")])
                    targets = [name]
            for t in targets:
                if not t.startswith(PKG):
                    continue
                r = _resolve(t, mods)
                if r and r != mod:
                    out[mod].add(r)
    return out


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    comps: list[list[str]] = []
    counter = [0]
    sys.setrecursionlimit(10000)

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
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
                comps.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return comps


def wing_of(mod: str, wings: list[tuple[str, tuple[str, ...]]]) -> tuple[int, str]:
    """``(floor, wing)`` of a module: the longest prefix listed in ``wings``.

    The package itself (``lagrange_gen``) names only its ``__init__``, never its submodules: a
    module at the top level that no wing lists is in no wing (``(-1, "")``).
    """
    best = (-1, "", "")
    for floor, (wing, prefixes) in enumerate(wings):
        for p in prefixes:
            if mod == p or (p != PKG and mod.startswith(p + ".")):
                if len(p) > len(best[2]):
                    best = (floor, wing, p)
    return best[0], best[1]


def upward(graph, wings):
    """The imports from a module to a module of a higher floor, and modules in no wing."""
    up, unplaced = [], []
    for a, targets in sorted(graph.items()):
        fa, wa = wing_of(a, wings)
        if fa < 0:
            unplaced.append(a)
            continue
        for b in sorted(targets):
            fb, wb = wing_of(b, wings)
            if fb > fa:
                up.append((a, wa, b, wb))
    return up, unplaced


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--edges", action="store_true", help="print every edge")
    ap.add_argument("--wings", action="store_true", help="check the imports against the wings' floors")
    a = ap.parse_args(argv)
    mods = modules()
    g = edges(mods)
    n_edges = sum(len(v) for v in g.values())
    if a.edges:
        for m in sorted(g):
            for t in sorted(g[m]):
                print(f"{m} -> {t}")
    cyc = cycles(g)
    print(f"modules: {len(mods)}  import edges (module and function level): {n_edges}")
    print(f"cycles: {len(cyc)}")
    for c in cyc:
        print("  " + " <-> ".join(c))
    front = [m for m in sorted(g) if PKG in g[m] and m != PKG and m != f"{PKG}.__main__"]
    print(f"imports of the front door ({PKG}/__init__): {len(front)}")
    for m in front:
        print("  " + m)
    bad = 0
    if a.wings:
        sys.path.insert(0, str(ROOT))
        from lagrange_gen._wings import WINGS

        up, unplaced = upward(g, WINGS)
        print(f"upward imports: {len(up)}")
        for a_, wa, b, wb in up:
            print(f"  {a_} [{wa}] -> {b} [{wb}]")
        print(f"modules in no wing: {len(unplaced)}")
        for m in unplaced:
            print("  " + m)
        bad = len(up) + len(unplaced)
    return 1 if (cyc or front or bad) else 0


if __name__ == "__main__":
    raise SystemExit(main())
