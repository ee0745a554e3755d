"""Loading model files: run a plain-Python file and take its module-level ``model``.

Each model file runs with its own folder first on ``sys.path``, and the modules it imports
from that folder (``import vehicle_params``) are its own: a module of the same name that an
earlier model file (or anything else) imported from another folder is set aside while the
file runs and put back afterwards, and the modules the file imported from its folder are
removed from ``sys.modules`` again, so two model files in different folders never share them.
"""
from __future__ import annotations

import ast
import importlib.machinery
import importlib.util
import os
import sys
import traceback
from pathlib import Path

from lagrange_gen.common.errors import LagrangeGenError, ModelError
from lagrange_gen.common.source_files import folder_imports
from lagrange_gen.definition.model import Model

__all__ = ["load_model", "folder_imports"]


def load_model(path: str | os.PathLike) -> Model:
    """Run the model file at ``path`` and return its module-level ``model``.

    Parameters
    ----------
    path : str or PathLike
        A Python file that binds a :class:`lagrange_gen.Model` to the name ``model``.

    Raises
    ------
    ModelError
        If the file is missing, raises while it runs (the message gives the file and
        line), or does not define ``model``.
    """
    p = Path(path)
    if not p.is_file():
        raise ModelError(f"model file {str(p)!r} does not exist")
    modname = f"_lagrange_gen_model_{abs(hash(str(p.resolve())))}"
    spec = importlib.util.spec_from_file_location(modname, p)
    if spec is None or spec.loader is None:
        raise ModelError(f"cannot load {str(p)!r} as a Python file")
    module = importlib.util.module_from_spec(spec)
    folder = p.resolve().parent
    sys.path.insert(0, str(folder))
    isolation = _LocalModules(folder)
    try:
        spec.loader.exec_module(module)
    except LagrangeGenError as exc:
        where = _user_frame(exc, p)
        raise type(exc)(f"{p}{where}: {exc}") from None
    except SyntaxError as exc:
        raise ModelError(f"{p}:{exc.lineno}: syntax error: {exc.msg}") from None
    except Exception as exc:  # the user's code failed
        where = _user_frame(exc, p)
        raise ModelError(f"{p}{where}: running the model file raised {type(exc).__name__}: {exc}") from None
    finally:
        isolation.restore()
        try:
            sys.path.remove(str(folder))
        except ValueError:
            pass
    model = getattr(module, "model", None)
    if not isinstance(model, Model):
        raise ModelError(f"{p}: the file must bind a lagrange_gen.Model to the module-level name 'model'")
    model.source = str(p.resolve())
    model.local_sources = isolation.files  # read by the build's source-key cache (lagrange_gen.builder.build)
    return model


def _module_folder_names(folder: Path) -> set[str]:
    """Top-level module and package names that ``folder`` provides on ``sys.path``."""
    names: set[str] = set()
    try:
        entries = list(folder.iterdir())
    except OSError:
        return names
    suffixes = tuple(importlib.machinery.all_suffixes())
    for e in entries:
        if e.is_dir() and (e / "__init__.py").is_file():
            names.add(e.name)
        elif e.is_file() and e.name.endswith(suffixes):
            names.add(e.name.split(".", 1)[0])
    names.discard("lagrange_gen")  # the package itself is never re-imported
    return names


def _in_folder(module, folder: Path) -> bool:
    """True when ``module`` was loaded from a file inside ``folder``."""
    f = getattr(module, "__file__", None)
    try:
        return bool(f) and Path(f).resolve().is_relative_to(folder)
    except (OSError, ValueError):
        return False


def _installed(module) -> bool:
    """True for built-in, standard-library and installed (site-packages) modules."""
    top = module.__name__.split(".", 1)[0]
    if top in getattr(sys, "stdlib_module_names", ()) or not getattr(module, "__file__", None):
        return True
    roots = {sys.prefix, sys.base_prefix, sys.exec_prefix}
    try:
        f = Path(module.__file__).resolve()
        return "site-packages" in f.parts or "dist-packages" in f.parts or any(
            f.is_relative_to(Path(r).resolve()) for r in roots)
    except (OSError, ValueError):
        return True


class _LocalModules:
    """Give a model file its own copies of the modules in its folder, for the time it runs.

    A user module of the same name as one in the model's folder, imported earlier from another
    folder, is set aside while the file runs (built-in, standard-library and installed modules
    never are); the modules the file imported from its folder are dropped afterwards.
    """

    def __init__(self, folder: Path) -> None:
        self.local = _module_folder_names(folder)
        self.folder = folder
        self.files: tuple[str, ...] = ()  # the files of the folder's modules the model file imported
        self.before = set(sys.modules)
        self.saved = {n: m for n, m in sys.modules.items()
                      if self._ours(n) and m is not None and not _installed(m)}
        for n in self.saved:
            del sys.modules[n]
        importlib.invalidate_caches()

    def _ours(self, name: str) -> bool:
        return name.split(".", 1)[0] in self.local

    def restore(self) -> None:
        """Drop the modules the model file imported from its folder; put back what was set aside."""
        mine = [n for n, m in sys.modules.items()
                if self._ours(n) and (n in self.saved or n not in self.before) and _in_folder(m, self.folder)]
        # every user file the run imported: the folder's modules, and any other non-installed module
        # first imported now (a sys.path the model file extended itself), lagrange_gen's own excluded
        pkg = Path(__file__).resolve().parents[1]
        files = {str(Path(sys.modules[n].__file__).resolve()) for n in mine}
        for n, m in list(sys.modules.items()):
            if n not in self.before and m is not None and getattr(m, "__file__", None) and not _installed(m):
                f = Path(m.__file__).resolve()
                if not f.is_relative_to(pkg):
                    files.add(str(f))
        self.files = tuple(sorted(files))
        for n in mine:
            del sys.modules[n]
        for n, m in self.saved.items():
            sys.modules.setdefault(n, m)


def _user_frame(exc: BaseException, path: Path) -> str:
    """':LINE' of the deepest traceback frame inside the model file, or ''."""
    line = None
    target = str(path.resolve())
    for fr in traceback.extract_tb(exc.__traceback__):
        try:
            if str(Path(fr.filename).resolve()) == target:
                line = fr.lineno
        except OSError:
            continue
    return f":{line}" if line else ""
