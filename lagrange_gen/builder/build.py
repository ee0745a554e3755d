"""Build: compile the emitted module of an EOM, with a content-hash cache.

A module is two kinds of source (:func:`lagrange_gen.codegen.generate`): the plain C of the
expression bodies (``lg_setup``, ``lg_rhs``, ``lg_rhs_post``, ``lg_jac``: one translation unit
each, plus ``lg_meta.c`` with the model's names and defaults and the module's init function), and
the Cython module (integrators, LTI recursion, post-processing, Python API), whose text names the
model only through the size macros of ``lg_body.h``.  The compiler processes run side by side
(:func:`build_jobs`, the largest source first); Cython translates the module meanwhile.

The module of model ``<model>`` is named ``<model>_<hash12>`` where the hash covers the equations
themselves (mass matrix, forcing, outputs, element forces, names and order of coordinates, half
DOF, inputs and parameters, the defaults), the generation settings, the code generator and its
templates (:func:`~lagrange_gen.codegen.content_key`), the compiler's name and flags, the Python,
Cython, NumPy, sympy and symengine versions and the lagrange_gen version: the module's *base
key*.  The compiler's version enters on top of it (:func:`module_key`), so that without a C
compiler a cached module is still found by its base key, kept in its record.  The key is
computed without generating code, so a cache hit costs a hash, a checksum and an import; the code
is generated only on a miss.

Shared by every build folder, the *translation cache* (:func:`translation_cache_dir`) keeps
Cython's C of each Cython module text (:func:`translation_key`: the text, Cython's and SciPy's
versions) and the compiled object of each (:func:`wrapper_object_key`: the translation, the
model-independent header ``lg_wrapper.h``, the compile command, the compiler's version), each with
its SHA-256.  The module text is the same for every model of one feature set (inputs or none,
analytic Jacobian or none; the sizes are read at run time from ``lg_sizes`` of the model's
``lg_meta.c``), so a model compiles only its expression bodies and ``lg_meta.c`` and links, once
its feature set was built on the machine; ``python -m lagrange_gen warm``
(:mod:`lagrange_gen.builder.warm`) builds all four ahead of first use.  A damaged entry is ignored and
replaced.

Next to each module a small ``<module>.json`` keeps what generation reported (operation counts,
structure) for the :class:`System` of a cache hit, with the keys and the size and SHA-256 of the
compiled file: a module that does not match them (truncated, emptied, altered) is rebuilt, never
imported.  ``<module>.pyx`` and ``<module>_body.c`` are the sources, for reading.  Builds go to
``$LAGRANGE_GEN_BUILD_DIR`` if set, else to the repository's
``generated/`` folder (a source checkout, if writable), else ``./generated``; a folder that
cannot be written is a :class:`~lagrange_gen.common.errors.BuildError` naming it.  Two processes
building the same module serialise on an ``fcntl`` lock; each compiles in its own
``.build_<module>_<pid>`` folder, removed afterwards (also on Ctrl-C; the leftovers of a killed
build are reaped by the next build, :func:`reap_stale`), and the compiled file is moved into
place by an atomic rename, so a reader never sees a half-written module.

``lagrange_gen.builder.build`` is the function :func:`build` (the package binds it over this module's
name, as for ``derive``); reach this module by ``from lagrange_gen.builder.build import ...``.  Importing
this module imports neither sympy nor Cython nor Jinja2 (they are imported when a module is
generated), so that a cache hit of the command line stays light.

A built module can be imported directly, without lagrange_gen's help::

    import sys; sys.path.insert(0, "generated")
    import half_car_0123456789ab as m          # the name printed by `python -m lagrange_gen`
    xd = m.rhs(0.0, x, p, w, wd, wdd)          # p ordered as m.PARAMS, x as m.STATE_NAMES
"""
from __future__ import annotations

import fcntl
import functools
import glob
import hashlib
import importlib.machinery
import importlib.util
import json
import os
import platform
import shutil
import sys
import sysconfig
import time
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from lagrange_gen._version import __version__
from lagrange_gen.common.errors import BuildError
from lagrange_gen.builder.toolchain import EXTRA_COMPILE_ARGS, HOT_FUNCTIONS, HOT_PARTS, INLINE_RHS_ENV, O0_BODY_LINES, O1_BODY_LINES, O1_FUNCTION_LINES, _atomic_write, _compiler, build_jobs, require_cython, compile_module, compiler_version, inline_rhs_lines, size_optimise, translation_cache_dir, translation_key, wrapper_object_key

if TYPE_CHECKING:  # imported on use: a cache hit of the command line needs neither sympy nor Cython nor Jinja2
    from lagrange_gen.derivation.eom import EOM
    from lagrange_gen.builder.system import System

__all__ = ["System", "build", "build_dir", "fingerprint", "compiler_version", "module_key", "reap_stale", "EXTRA_COMPILE_ARGS",
           "source_key", "lookup_source", "record_source", "build_jobs", "translation_cache_dir", "translation_key",
           "wrapper_object_key"]

_loaded: dict[str, ModuleType] = {}


def __getattr__(name: str):
    if name == "System":  # re-exported, imported on first use (it imports sympy)
        from lagrange_gen.builder.system import System

        return System
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def build_dir(out: str | os.PathLike | None = None) -> Path:
    """The directory compiled modules go to (see the module docstring)."""
    if out is not None:
        return Path(out)
    env = os.environ.get("LAGRANGE_GEN_BUILD_DIR")
    if env:
        return Path(env)
    repo = Path(__file__).resolve().parents[2]
    top = repo / "generated"
    if (repo / "pyproject.toml").is_file():  # a source checkout (editable install), not site-packages
        try:
            top.mkdir(parents=True, exist_ok=True)
            if os.access(top, os.W_OK):
                return top
        except OSError:
            pass
    return Path.cwd() / "generated"


def fingerprint() -> str:
    """Everything beside the source and the compiler's version that the compiled module depends on.

    The compiler's name, Python's and the user's compile and link flags, :data:`EXTRA_COMPILE_ARGS`,
    the Python implementation, version and extension suffix, and the Cython, NumPy and
    lagrange_gen versions.  Memoised per process on the environment variables it reads (``CC``,
    ``CFLAGS``, ``CPPFLAGS``, ``LDSHARED``, ``LDFLAGS``).  The compiler's version
    (:func:`compiler_version`) enters the module's key on top of this (:func:`module_key`), so
    that a cached module is found without a compiler.
    """
    env = tuple(os.environ.get(k, "") for k in ("CC", "CFLAGS", "CPPFLAGS", "LDSHARED", "LDFLAGS", INLINE_RHS_ENV))
    return _fingerprint(env, tuple(EXTRA_COMPILE_ARGS))


@functools.lru_cache(maxsize=16)
def _fingerprint(env: tuple, extra: tuple) -> str:
    Cython = require_cython()

    cc = _compiler()
    parts = [
        f"cc={' '.join(cc)}",
        f"cflags={sysconfig.get_config_var('CFLAGS')}|{os.environ.get('CFLAGS', '')}|{os.environ.get('CPPFLAGS', '')}",
        f"ldshared={os.environ.get('LDSHARED') or sysconfig.get_config_var('LDSHARED')}|{os.environ.get('LDFLAGS', '')}",
        f"extra={' '.join(extra)}", f"o1_function_lines={O1_FUNCTION_LINES}:{','.join(HOT_FUNCTIONS)}",
        f"o1_body_lines={O1_BODY_LINES}:{O0_BODY_LINES}:{','.join(HOT_PARTS)};inline_rhs_lines={inline_rhs_lines()}",
        f"python={platform.python_implementation()} {sys.version.split()[0]} {sysconfig.get_config_var('EXT_SUFFIX')}",
        f"cython={Cython.__version__}", f"numpy={np.__version__}", f"lagrange_gen={__version__}",
    ]
    return "\n".join(parts)


def module_key(base: str, ccversion: str) -> str:
    """The content hash of a module: its compiler-independent key ``base`` and the compiler's version."""
    return hashlib.sha256(f"{base}\nccversion={ccversion}".encode()).hexdigest()


def _import(modname: str, path: Path) -> ModuleType:
    key = str(path)
    mod = _loaded.get(key)
    if mod is not None:
        return mod
    if modname in sys.modules and getattr(sys.modules[modname], "__file__", None) == key:
        mod = sys.modules[modname]
    else:
        loader = importlib.machinery.ExtensionFileLoader(modname, key)
        spec = importlib.util.spec_from_file_location(modname, key, loader=loader)
        if spec is None:
            raise BuildError(f"cannot import the compiled module {key}")
        try:
            mod = importlib.util.module_from_spec(spec)  # loads the shared library
            loader.exec_module(mod)
        except ImportError as exc:
            raise BuildError(f"importing the compiled module {key} failed: {exc}; delete it to rebuild") from None
        sys.modules[modname] = mod
    _loaded[key] = mod
    return mod


# ------------------------------------------------------------------ the cache
#: A private build folder or temporary file is stale (removed by :func:`reap_stale`) when the
#: process that made it is gone and it was last touched longer ago than this many seconds.
STALE_SECONDS = 300.0


class _Paths(NamedTuple):
    """The files of one module in the build folder."""

    modname: str
    so: Path
    pyx: Path
    meta: Path
    lock: Path


def _paths(outdir: Path, name: str, key: str) -> _Paths:
    modname = f"{name}_{key[:12]}"
    return _Paths(modname, outdir / f"{modname}{sysconfig.get_config_var('EXT_SUFFIX')}", outdir / f"{modname}.pyx",
                  outdir / f"{modname}.json", outdir / f".{modname}.lock")


def _unwritable(outdir: Path, exc: OSError) -> BuildError:
    return BuildError(
        f"cannot write to the build folder {outdir} ({exc.strerror or exc}): compiled modules are "
        f"written there. Make it writable, or set LAGRANGE_GEN_BUILD_DIR (or pass out=...) to a writable folder.")


def _open_lock(path: Path):
    """Open a lock file without truncating it and without following a symbolic link: a link planted at
    its name (to the model file, say) is refused, never written through."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o666)
    return os.fdopen(fd, "w")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists, owned by someone else
        return True
    return True


def reap_stale(outdir: Path, min_age: float = STALE_SECONDS) -> list[Path]:
    """Remove the leftovers of builds whose process is gone: ``.build_<module>_<pid>`` folders that
    hold lagrange_gen's marker, and the ``<file>.<pid>.tmp`` files of the marked folder
    ``.lagrange_gen_tmp``, last modified more than ``min_age`` seconds ago.

    A build that was killed (SIGKILL, a crash) cannot clean up after itself; the next build in
    the same folder does it here.  The age keeps away from folders of processes on other hosts
    sharing the folder.  Only what a marker shows lagrange_gen wrote is deleted: a user's
    ``.build_x_123`` folder or ``.notes.123.tmp`` file stays.  Returns what was removed.
    """
    from lagrange_gen.builder.toolchain import TMP_DIR, TMP_MARKER, is_marked

    removed: list[Path] = []
    now = time.time()
    try:
        entries = list(outdir.iterdir())
    except OSError:
        return removed
    candidates = []
    for p in entries:
        if p.name.startswith(".build_") and p.is_dir() and not p.is_symlink() and is_marked(p):
            candidates.append((p, p.name.rsplit("_", 1)[-1]))
        elif p.name == TMP_DIR and p.is_dir() and not p.is_symlink() and is_marked(p):
            try:
                inner = list(p.iterdir())
            except OSError:
                continue
            candidates += [(f, f.name[:-4].rsplit(".", 1)[-1]) for f in inner
                           if f.name.endswith(".tmp") and f.name != TMP_MARKER]
    for p, pid in candidates:
        try:
            if not pid.isdigit() or _pid_alive(int(pid)) or now - p.lstat().st_mtime < min_age:
                continue
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
        except OSError:
            continue
        removed.append(p)
    return removed


def _digest(path: Path) -> tuple[int, str]:
    """Size and SHA-256 of a file."""
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
            size += len(chunk)
    return size, h.hexdigest()


def _read_meta(paths: _Paths, key: str) -> dict | None:
    """The generation record of a cached module, or None (not built, incomplete, corrupt or foreign).

    The module file must have the size and SHA-256 recorded when it was built: a truncated or
    altered file is never imported (it would crash the process), it is rebuilt.
    """
    if not (paths.so.is_file() and paths.pyx.is_file()):
        return None
    try:
        meta = json.loads(paths.meta.read_text())
    except (OSError, ValueError):
        return None
    if (not isinstance(meta, dict) or meta.get("hash") != key
            or not {"ops_before", "ops_after", "info", "so_size", "so_sha256"} <= set(meta)):
        return None
    if str(paths.so) not in _loaded:  # a module already imported by this process was checked then
        try:
            if paths.so.stat().st_size != meta["so_size"] or _digest(paths.so) != (meta["so_size"], meta["so_sha256"]):
                return None
        except OSError:
            return None
    return meta


def _find_cached(outdir: Path, name: str, base: str) -> tuple[str, dict] | None:
    """The newest intact cached module of model ``name`` with the compiler-independent key ``base``."""
    found = []
    for mp in outdir.glob(glob.escape(name) + "_*.json"):
        try:
            meta = json.loads(mp.read_text())
        except (OSError, ValueError):
            continue
        key = meta.get("hash") if isinstance(meta, dict) else None
        if not isinstance(key, str) or meta.get("base_key") != base or _paths(outdir, name, key).meta != mp:
            continue
        meta = _read_meta(_paths(outdir, name, key), key)
        if meta is not None:
            found.append((mp.stat().st_mtime, key, meta))
    if not found:
        return None
    _, key, meta = max(found, key=lambda f: f[0])
    return key, meta


def _build_locked(eom: EOM, paths: _Paths, key: str, base: str, cse: bool, jacobian: bool,
                  force: bool) -> tuple[dict, bool, float, float, dict]:
    """Generate and compile under the module's lock (unless another process just did).

    Returns ``(meta, cache_hit, generation seconds, compile seconds, compile statistics)``.
    """
    outdir = paths.so.parent
    try:
        lock = _open_lock(paths.lock)
    except OSError as exc:
        raise _unwritable(outdir, exc) from None
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            meta = None if force else _read_meta(paths, key)
            if meta is not None:  # built meanwhile by another process
                return meta, True, 0.0, 0.0, {}
            reap_stale(outdir)
            from lagrange_gen.codegen import generate

            tg0 = time.perf_counter()
            gen = generate(eom, cse=cse, jacobian=jacobian, key=key)
            tg = time.perf_counter() - tg0
            tc0 = time.perf_counter()
            cstats = compile_module(gen, outdir, paths.so, paths.pyx)
            tc = time.perf_counter() - tc0
            size, sha = _digest(paths.so)
            meta = {"hash": gen.hash, "base_key": base, "module_name": gen.module_name, "ops_before": gen.ops_before,
                    "ops_after": gen.ops_after, "info": gen.info, "so_size": size, "so_sha256": sha}
            _atomic_write(paths.meta, json.dumps(meta, indent=1, sort_keys=True) + "\n")
        except OSError as exc:
            raise _unwritable(outdir, exc) from None
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return meta, False, tg, tc, cstats


def _module_key(eom: EOM, outdir: Path, base: str, force: bool) -> str:
    """The module's key: from the compiler's version, or without a compiler, that of a cached module."""
    ccv = compiler_version()
    if ccv is not None:
        return module_key(base, ccv)
    found = None if force else _find_cached(outdir, eom.name, base)
    if found is None:
        raise BuildError(
            f"model {eom.name!r} is not compiled yet{' (force=True)' if force else ''}, and compiling it needs a C "
            f"compiler: {' '.join(_compiler())!r} was not found on PATH. Install a C compiler (gcc or clang) or set "
            f"CC to one.")
    return found[0]


def build(eom: EOM, *, out: str | os.PathLike | None = None, cse: bool = True, jacobian: bool = True,
          force: bool = False) -> System:
    """Emit, compile (content-hash cache) and import the module of ``eom``.

    Parameters
    ----------
    eom : EOM
        Equations ``M(q) q'' = f(q, q', u, u', u'', t)`` (half-DOF rows ``A(q) q'_h = b``).
    out : path, optional
        Build directory (default: see :func:`build_dir`).
    cse : bool
        Eliminate common subexpressions.
    jacobian : bool
        Emit the analytic Jacobian (the stiff integrator otherwise uses finite differences).
    force : bool
        Recompile even if the module is cached.

    Returns
    -------
    System

    Raises
    ------
    BuildError
        If Cython or the C compiler fails (the message carries the compiler's own output and
        the file paths), if there is no C compiler and the module is not cached, or if the
        build folder cannot be written.
    """
    from lagrange_gen.codegen import StateLayout, content_key
    from lagrange_gen.derivation.eom import EOM
    from lagrange_gen.builder.system import System

    if not isinstance(eom, EOM):
        raise BuildError(f"build() takes the EOM from lagrange_gen.derivation.derive, got {type(eom).__name__}")
    t0 = time.perf_counter()
    outdir = build_dir(out)
    try:
        outdir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BuildError(f"cannot create the build folder {outdir} ({exc.strerror or exc}); set "
                         f"LAGRANGE_GEN_BUILD_DIR (or pass out=...) to a writable folder") from None
    base = content_key(eom, cse=cse, jacobian=jacobian, fingerprint=fingerprint())
    key = _module_key(eom, outdir, base, force)
    paths = _paths(outdir, eom.name, key)
    meta = None if force else _read_meta(paths, key)
    hit, tg, tc, cstats = meta is not None, 0.0, 0.0, {}
    if not hit:
        meta, hit, tg, tc, cstats = _build_locked(eom, paths, key, base, cse, jacobian, force)
    t2 = time.perf_counter()
    if force and str(paths.so) in _loaded:
        del _loaded[str(paths.so)]
    mod = _import(paths.modname, paths.so)
    t3 = time.perf_counter()
    lay = StateLayout.from_eom(eom)
    if (tuple(mod.COORDINATES), tuple(mod.HALF_DOF), tuple(mod.FULL_INDEX), tuple(mod.STATE_NAMES)) != (
            lay.coordinates, lay.half_dof, lay.full_index, lay.state_names):
        raise BuildError(f"the compiled module {paths.so} does not have the state of model {eom.name!r}; delete it to rebuild")
    return System(
        eom=eom, module=mod, name=eom.name, module_name=paths.modname, hash=key,
        source_path=paths.pyx, module_path=paths.so, cache_hit=hit,
        coordinates=lay.coordinates, half_dof=lay.half_dof, params=tuple(mod.PARAMS),
        param_index=dict(mod.PARAM_INDEX), defaults=np.array(mod.DEFAULTS, dtype=float),
        inputs=tuple(mod.INPUTS), outputs=tuple(mod.OUTPUTS), elements=tuple(mod.ELEMENTS),
        state_names=lay.state_names, full_index=lay.full_index, half_index=lay.half_index,
        n=lay.n, nf=lay.nf, nh=lay.nh, nx=lay.nx, ops_before=int(meta["ops_before"]), ops_after=int(meta["ops_after"]),
        timings={"generate": tg, "compile": tc, "import": t3 - t2, "total": t3 - t0,
                 **{k: v for k, v in cstats.items() if k in ("cython", "cc_cpu", "wrapper_cc_cpu")}},
        settings={"cse": cse, "jacobian": jacobian}, info=dict(meta["info"]),
    )


# ------------------------------------------------------------------ the source-key index
#: In the build folder: which files each model file imported (``deps``) and, per source key,
#: the module it was built into (``modules``).  A small JSON file; losing it costs one derivation.
SOURCE_INDEX = "source_index.json"
_INDEX_MAX = 512  # entries kept per table (the oldest are dropped)


@functools.lru_cache(maxsize=1)
def _package_digest() -> str:
    """SHA-256 of every source file of lagrange_gen and every template (derivation and generation)."""
    pkg = Path(__file__).resolve().parents[1]
    TEMPLATE_DIR = pkg.parent / "templates"  # as lagrange_gen.codegen.key.TEMPLATE_DIR, without importing sympy
    if not TEMPLATE_DIR.is_dir():
        TEMPLATE_DIR = pkg / "templates"
    h = hashlib.sha256()
    files = sorted(pkg.rglob("*.py")) + sorted(TEMPLATE_DIR.rglob("*.j2"))
    for f in files:
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def source_key(model_file: str | os.PathLike, files: list[str] | tuple[str, ...], settings: dict) -> str | None:
    """The key of a model *file* before derivation: its content, the content of the files it imported
    from its folder (``files``), the settings (``cse``, ``jacobian``, ``check_mass`` ...), every source
    file of lagrange_gen and its templates, :func:`fingerprint` and the compiler's version.

    Two equal source keys give the same equations and the same module, as long as the model file
    reads nothing but Python modules of its folder (a data file it opens is not covered: build
    with ``force=True`` / ``--force`` after editing one).  None if a file cannot be read.
    """
    h = hashlib.sha256()
    main = Path(model_file).resolve()
    try:
        for f in [str(main), *sorted(set(files) - {str(main)})]:
            h.update(f.encode() + b"\0" + Path(f).read_bytes() + b"\0")
    except OSError:
        return None
    h.update(json.dumps(settings, sort_keys=True, default=str).encode())
    h.update(f"{_package_digest()}\n{fingerprint()}\nccversion={compiler_version()}".encode())
    return h.hexdigest()


def _read_index(outdir: Path) -> dict:
    try:
        idx = json.loads((outdir / SOURCE_INDEX).read_text())
    except (OSError, ValueError):
        idx = {}
    if not isinstance(idx, dict):
        idx = {}
    for k in ("deps", "modules"):
        if not isinstance(idx.get(k), dict):
            idx[k] = {}
    return idx


def lookup_source(model_file: str | os.PathLike, settings: dict, out: str | os.PathLike | None = None) -> dict | None:
    """The record of the module built from ``model_file`` with ``settings``, found without deriving.

    The files the model imported at its last build are read from the index; their content (and
    the model file's) gives the :func:`source_key`, which the index maps to a module key.  Returns
    the module's generation record (with ``module_name`` and ``module_path``) if that module is
    intact in the build folder, else None (derive and build as usual, then :func:`record_source`).
    """
    outdir = build_dir(out)
    idx = _read_index(outdir)
    main = str(Path(model_file).resolve())
    deps = idx["deps"].get(main)
    if not isinstance(deps, list):
        return None
    sk = source_key(main, deps, settings)
    ent = idx["modules"].get(sk) if sk else None
    if not isinstance(ent, dict) or not isinstance(ent.get("name"), str) or not isinstance(ent.get("key"), str):
        return None
    paths = _paths(outdir, ent["name"], ent["key"])
    meta = _read_meta(paths, ent["key"])
    if meta is None:
        return None
    return dict(meta, module_name=paths.modname, module_path=str(paths.so), source_key=sk)


def record_source(model_file: str | os.PathLike, files: list[str] | tuple[str, ...], settings: dict,
                  system: System, out: str | os.PathLike | None = None) -> str | None:
    """Enter ``model_file`` (which imported ``files``) with ``settings``, built into ``system``, in the index.

    Returns the source key, or None when the index cannot be written (it is only a shortcut).
    """
    outdir = build_dir(out)
    main = str(Path(model_file).resolve())
    sk = source_key(main, files, settings)
    if sk is None:
        return None
    try:
        with _open_lock(outdir / f".{SOURCE_INDEX}.lock") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            idx = _read_index(outdir)
            idx["deps"].pop(main, None)
            idx["deps"][main] = sorted(set(files) - {main})
            idx["modules"].pop(sk, None)
            idx["modules"][sk] = {"name": system.name, "key": system.hash}
            for k in ("deps", "modules"):
                while len(idx[k]) > _INDEX_MAX:
                    idx[k].pop(next(iter(idx[k])))
            _atomic_write(outdir / SOURCE_INDEX, json.dumps(idx, indent=0) + "\n")
    except OSError:
        return None
    return sk


def cached_summary(meta: dict) -> str:
    """The lines of :meth:`System.summary` for a module found by :func:`lookup_source` (no derivation)."""
    info = meta.get("info", {})
    return "\n".join([
        f"model {meta['module_name'].rsplit('_', 1)[0]}: {info.get('nf')} DOF + {info.get('nh')} half DOF "
        f"(state of {info.get('nx')})",
        f"  mass matrix: {info.get('mass_kind')}; operations {meta['ops_before']} -> {meta['ops_after']} after CSE"
        f"{'' if info.get('cse', True) else ' (CSE off)'}",
        f"  module {meta['module_name']}: {meta['module_path']}",
        "  cache hit on the model's source (not derived, not recompiled)",
    ])
