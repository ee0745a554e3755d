"""The import graph of the package is one-way: no cycle, no import of the front door, none upward.

Runs the functions of ``tools/import_graph.py`` (every import statement, at module level or inside
a function, read with ``ast``; nothing is imported) against the floors of
:data:`lagrange_gen._wings.WINGS`.  A small package planted in a temporary folder checks that the
same functions do report a cycle, a front-door import, an upward import and a module in no wing.
"""
from __future__ import annotations

import importlib.util
import textwrap
from pathlib import Path

import pytest

from lagrange_gen._wings import WINGS

ROOT = Path(__file__).resolve().parents[2]


def _tool():
    spec = importlib.util.spec_from_file_location("lg_import_graph_tool", ROOT / "tools" / "import_graph.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def tool():
    return _tool()


def _front_door(tool, graph) -> list[str]:
    """The modules that import the package ``__init__`` (the package itself and ``__main__`` may)."""
    pkg = tool.PKG
    return [m for m in sorted(graph) if pkg in graph[m] and m not in (pkg, f"{pkg}.__main__")]


def test_package_graph_has_no_cycle_front_door_upward_or_unplaced_module(tool):
    mods = tool.modules(ROOT)
    assert len(mods) > 50 and "lagrange_gen.cli.main" in mods and "lagrange_gen.runtime.simulate" in mods
    graph = tool.edges(mods)
    assert sum(len(v) for v in graph.values()) > 100
    assert tool.cycles(graph) == []
    assert _front_door(tool, graph) == []
    up, unplaced = tool.upward(graph, WINGS)
    assert up == [], "imports from a lower floor to a higher one: " + "; ".join(f"{a} -> {b}" for a, _, b, _ in up)
    assert unplaced == [], f"modules in no wing of lagrange_gen/_wings.py: {unplaced}"


def test_tool_main_exits_zero_with_wings(tool, capsys):
    assert tool.main(["--wings"]) == 0
    out = capsys.readouterr().out
    for line in ("cycles: 0", "imports of the front door (lagrange_gen/__init__): 0", "upward imports: 0",
                 "modules in no wing: 0"):
        assert line in out, out


def _write(root: Path, rel: str, text: str) -> None:
    p = root / rel
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(textwrap.dedent(text))


def test_tool_reports_a_planted_cycle_front_door_and_upward_import(tool, tmp_path):
    """A lazy (function-level) cycle, an import of the front door, an upward import, an unplaced module."""
    _write(tmp_path, "lagrange_gen/__init__.py", "")
    _write(tmp_path, "lagrange_gen/definition/__init__.py", "")
    _write(tmp_path, "lagrange_gen/definition/model.py", """\
        def f():
            from lagrange_gen.definition import bodies
            from lagrange_gen.runtime import simulate
        """)
    _write(tmp_path, "lagrange_gen/definition/bodies.py", "from . import model\n")
    _write(tmp_path, "lagrange_gen/runtime/__init__.py", "")
    _write(tmp_path, "lagrange_gen/runtime/simulate.py", "import lagrange_gen\n")
    _write(tmp_path, "lagrange_gen/stray.py", "")
    mods = tool.modules(tmp_path)
    graph = tool.edges(mods)
    assert tool.cycles(graph) == [["lagrange_gen.definition.bodies", "lagrange_gen.definition.model"]]
    assert _front_door(tool, graph) == ["lagrange_gen.runtime.simulate"]
    up, unplaced = tool.upward(graph, WINGS)
    assert [(a, b) for a, _, b, _ in up] == [("lagrange_gen.definition.model", "lagrange_gen.runtime.simulate"),
                                            ("lagrange_gen.runtime.simulate", "lagrange_gen")]
    assert unplaced == ["lagrange_gen.stray"]
