"""The files a model file imports from its own folder, read from its ``import`` statements.

These are the model's own sources: they travel with it to sweep workers, and no output of
lagrange_gen may overwrite them (:mod:`lagrange_gen.common.safe_write`).  Nothing is run.
"""
from __future__ import annotations

import ast
import os
from pathlib import Path

__all__ = ["folder_imports"]


def _direct_imports(path: Path, folder: Path) -> list[Path]:
    """Files of ``folder`` that ``path`` imports directly (modules ``name.py`` and packages ``name/``)."""
    try:
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    except (SyntaxError, UnicodeDecodeError, OSError, ValueError):
        return []
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    found = []
    for nm in sorted(names):
        if (folder / f"{nm}.py").is_file():
            found.append(folder / f"{nm}.py")
        elif (folder / nm / "__init__.py").is_file():
            found.extend(sorted((folder / nm).rglob("*.py")))
    return found


def folder_imports(path: str | os.PathLike) -> list[Path]:
    """The ``.py`` files of the model file's folder that it imports, transitively, read from its
    ``import`` statements without running it (the model file itself excluded).

    These are the model's own sources: they travel with it to sweep workers, and no output of
    lagrange_gen may overwrite them (:mod:`lagrange_gen.common.safe_write`).
    """
    main = Path(path).resolve()
    folder = main.parent
    todo, seen = [main], {main}
    while todo:
        p = todo.pop()
        for q in _direct_imports(p, p.parent if p.name != "__init__.py" else folder):
            q = q.resolve()
            if q not in seen and q.is_relative_to(folder):
                seen.add(q)
                todo.append(q)
    return sorted(seen - {main})
