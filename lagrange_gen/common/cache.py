"""The one rule for where lagrange_gen keeps its caches between runs.

``$LAGRANGE_GEN_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/lagrange_gen``, else
``~/.cache/lagrange_gen``; read at each call, so a changed setting takes effect.  Each user of the
cache has a folder of its own below the root: ``cython/`` (translations, :mod:`lagrange_gen.builder.toolchain`),
``jinja/`` (compiled templates, :mod:`lagrange_gen.codegen.emit`), ``units/`` (parsed unit records,
:mod:`lagrange_gen.definition.units`).
"""
from __future__ import annotations

import os
from pathlib import Path

__all__ = ["cache_root", "cache_dir"]


def cache_root() -> Path | None:
    """The cache root by the rule above, or None when there is no home folder to put it in."""
    env = os.environ.get("LAGRANGE_GEN_CACHE_DIR")
    if env:
        return Path(env)
    try:
        return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "lagrange_gen"
    except (OSError, RuntimeError):  # no home folder
        return None


def cache_dir(name: str, create: bool = True) -> Path | None:
    """The folder ``name`` below :func:`cache_root`, created if asked; None if it cannot be created or written."""
    root = cache_root()
    if root is None:
        return None
    d = root / name
    if not create:
        return d
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return d if os.access(d, os.W_OK) else None
