"""The toolchain of :mod:`lagrange_gen.builder.build`: the compiler commands, the compiler processes run side
by side, Cython's translation, and the translation cache shared by every build folder.

:func:`compile_module` compiles a :class:`~lagrange_gen.codegen.Generated` in a private folder:
the expression bodies (plain C, one translation unit each) are compiled by separate processes
(:func:`build_jobs` at once, the largest source first), started before Cython translates the
module (or its translation is taken from the cache, :func:`translation_key`); the module's own
object is also cached (:func:`wrapper_object_key`), so that the models of one feature set, whatever
their sizes, compile only their bodies.  Entries of the cache carry their SHA-256 and a damaged one is ignored.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import io
import json
import os
import shutil
import subprocess
import tempfile
import sys
import sysconfig
import time
from pathlib import Path
from typing import TYPE_CHECKING

from lagrange_gen._version import __version__
from lagrange_gen.common.errors import BuildError

if TYPE_CHECKING:
    from lagrange_gen.codegen import Generated

__all__ = ["EXTRA_COMPILE_ARGS", "O1_FUNCTION_LINES", "HOT_FUNCTIONS", "O1_BODY_LINES", "O0_BODY_LINES", "HOT_PARTS", "size_optimise",
           "compiler_version", "build_jobs", "translation_cache_dir", "translation_key", "wrapper_object_key",
           "compile_module", "wrapper_object", "inline_rhs_lines", "INLINE_RHS_ENV"]

#: Flags added to Python's own compile flags (they come last, so -O2 overrides its -O3: gcc is 20-30 %
#: faster on the large generated files and the right-hand side is as fast; no -ffast-math:
#: results stay IEEE).
EXTRA_COMPILE_ARGS = ["-O2", "-fno-math-errno", "-fno-trapping-math", "-Wno-unused-variable",
                      "-Wno-unused-but-set-variable", "-Wno-unused-function", "-Wno-maybe-uninitialized"]


def _compiler() -> list[str]:
    cc = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    return cc.split()


def compiler_version() -> str | None:
    """The first line of ``<cc> --version`` ("" if it prints none), or None if the C compiler is not found."""
    return _compiler_version(tuple(_compiler()), os.environ.get("PATH", ""))


@functools.lru_cache(maxsize=16)
def _compiler_version(cc: tuple, path: str) -> str | None:
    if not cc or shutil.which(cc[0], path=path or None) is None:
        return None
    try:
        r = subprocess.run(list(cc) + ["--version"], capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.SubprocessError):
        return ""
    return "".join(r.stdout.splitlines()[:1])


#: The marker file of every folder of lagrange_gen's temporary files (a build's ``.build_<module>_<pid>``,
#: a folder's :data:`TMP_DIR`); :func:`lagrange_gen.builder.build.reap_stale` deletes only what a marked folder holds,
#: never a user's file that happens to match a name pattern.
TMP_MARKER = ".lagrange_gen_marker"
#: The folder (in a build folder or the translation cache) of the temporary files of atomic writes.
TMP_DIR = ".lagrange_gen_tmp"
#: The record field that marks a translation-cache record as lagrange_gen's (pruned only with it).
RECORD_MARK = {"written_by": "lagrange_gen"}


def mark_dir(d: Path, what: str) -> None:
    """Write the marker file :data:`TMP_MARKER` into ``d`` (a folder of lagrange_gen's temporary files)."""
    m = d / TMP_MARKER
    if not m.is_file():
        m.write_text(json.dumps({**RECORD_MARK, "what": what, "pid": os.getpid()}) + "\n")


def is_marked(d: Path) -> bool:
    """Whether the folder ``d`` holds lagrange_gen's marker (:func:`mark_dir`)."""
    try:
        doc = json.loads((d / TMP_MARKER).read_text())
    except (OSError, ValueError):
        return False
    return isinstance(doc, dict) and doc.get("written_by") == RECORD_MARK["written_by"]


def _atomic_write(path: Path, text: str | bytes) -> None:
    """Write ``path`` through ``<its folder>/.lagrange_gen_tmp/<name>.<pid>.tmp`` (a marked folder), then rename."""
    tmpdir = path.parent / TMP_DIR
    tmpdir.mkdir(exist_ok=True)
    mark_dir(tmpdir, "temporary files of atomic writes")
    tmp = tmpdir / f"{path.name}.{os.getpid()}.tmp"
    try:
        if isinstance(text, bytes):
            tmp.write_bytes(text)
        else:
            tmp.write_text(text)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


#: A C function of the Cython output longer than this many lines is compiled at ``-O1`` (its
#: straight-line expression body costs gcc's ``-O2`` passes superlinear time);
#: the rest of the module keeps :data:`EXTRA_COMPILE_ARGS`' level.
O1_FUNCTION_LINES = 6000

#: Functions kept at the module's level whatever their size: the right-hand side (measured on the
#: 20-link pendulum, -O1 makes its call 10-20 % slower); the rule serves ``_setup`` (once per
#: parameter set) and ``_jac`` (the largest function, used by the stiff method only).
HOT_FUNCTIONS = ("__rhs", "__rhs_post")

_PRAGMA_PUSH = ('#if defined(__GNUC__) && !defined(__clang__)\n#pragma GCC push_options\n'
                '#pragma GCC optimize ("O1")\n#endif\n')
_PRAGMA_POP = '#if defined(__GNUC__) && !defined(__clang__)\n#pragma GCC pop_options\n#endif\n'


def size_optimise(ctext: str, max_lines: int = O1_FUNCTION_LINES) -> tuple[str, list[str]]:
    """Wrap each top-level function of the Cython C text ``ctext`` longer than ``max_lines`` lines
    (except :data:`HOT_FUNCTIONS`) in
    ``#pragma GCC optimize ("O1")`` (GCC only; other compilers see nothing), and drop Cython's
    source-line comments inside it.  Returns the new text and the names of the functions wrapped.

    A function is a line at column 0 that starts with ``static `` and ends with ``{``, up to the
    next line that is ``}``: the form Cython writes its functions in.
    """
    lines = ctext.splitlines(keepends=True)
    out: list[str] = []
    names: list[str] = []
    i, n = 0, len(lines)
    while i < n:
        ln = lines[i]
        if ln.startswith("static ") and ln.rstrip().endswith("{") and "(" in ln:
            j = i + 1
            while j < n and lines[j].rstrip("\r\n") != "}":
                j += 1
            name = ln.split("(", 1)[0].split()[-1].lstrip("*")
            if j < n and j - i > max_lines and not name.endswith(HOT_FUNCTIONS):
                names.append(name)
                out.append(_PRAGMA_PUSH)
                body, in_comment = [], False
                for b in lines[i:j + 1]:
                    st = b.lstrip()
                    if in_comment:
                        in_comment = "*/" not in b
                        continue
                    if st.startswith('/* "') and b.startswith("  "):  # Cython's quotation of the .pyx
                        in_comment = "*/" not in b
                        continue
                    body.append(b)
                out.extend(body)
                out.append(_PRAGMA_POP)
                i = j + 1
                continue
        out.append(ln)
        i += 1
    return "".join(out), names


def compile_module(gen: Generated, out: Path, so_path: Path, pyx_path: Path) -> dict:
    """Cythonize and compile into a private directory ``.build_<module>_<random>_<pid>``, then rename into ``out``.

    The private directory is removed when done, and when the build is interrupted (Ctrl-C or
    any other exception); after a :class:`BuildError` it is kept for inspection (the message
    names it) until :func:`reap_stale` removes it.  A killed build leaves it to :func:`reap_stale`.
    """
    out.mkdir(parents=True, exist_ok=True)
    # a new folder of its own (never one of the user's that matches the name), marked as lagrange_gen's
    tmp = Path(tempfile.mkdtemp(prefix=f".build_{gen.module_name}_", suffix=f"_{os.getpid()}", dir=out))
    mark_dir(tmp, f"build of {gen.module_name}")
    try:
        stats = _compile_in(gen, tmp, so_path, pyx_path)
    except BuildError:
        raise
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    shutil.rmtree(tmp, ignore_errors=True)
    return stats


#: A translation unit of the expression bodies longer than this many lines (statements) is
#: compiled at ``-O1`` (gcc's ``-O2`` passes cost superlinear time on long straight-line code),
#: except :data:`HOT_PARTS`.
O1_BODY_LINES = 2000

#: A body (not :data:`HOT_PARTS`) longer than this is compiled at ``-O0``: the Jacobian of the
#: 20-link pendulum (9 500 lines) took 62 s of gcc at ``-O1``, that of the 10-link one (2 100 lines)
#: 6.0 s at ``-O1`` against 0.7 s at ``-O0`` (its call 12 us against 23 us); it serves the stiff
#: method only.  (Was 6000 lines: ``-O1`` between 2000 and 6000; docs/benchmarks.md, issue 16.)
O0_BODY_LINES = 2000

#: The expression bodies kept at the module's level whatever their size: the right-hand side
#: (``lg_rhs``, and ``lg_rhs_post`` which repeats it for the outputs); ``lg_setup`` runs once per
#: parameter set and ``lg_jac`` serves the stiff method only.
HOT_PARTS = ("rhs", "post")

#: ``$LAGRANGE_GEN_INLINE_RHS_LINES``: a right-hand side of at most this many lines is compiled into
#: the Cython module's unit (with ``lg_rhs_post``), where the integrators can inline it; the module's
#: object is then specific to the model (its gcc, about 3.3 s CPU, is paid by every such model's first
#: build).  Default :data:`INLINE_RHS_LINES`; ``0``: never, the object is shared by every model of the
#: feature set (the fastest first builds of small models, their explicit runs up to ~18 % slower).
INLINE_RHS_ENV = "LAGRANGE_GEN_INLINE_RHS_LINES"
#: The default limit: the runtime of small models comes first (quiet A/B, 2026-12-22: the 22-DOF rail
#: model's 10 s DOPRI5 run 120-123 ms inlined against 143-148 ms shared); a larger right-hand side is
#: not inlined by gcc anyway, so its models share the module.
INLINE_RHS_LINES = 1000


def inline_rhs_lines() -> int:
    """The limit of :data:`INLINE_RHS_ENV` (:data:`INLINE_RHS_LINES` if unset or empty).

    Raises
    ------
    BuildError
        If it is set to anything but a non-negative integer (the setting keys the compiled module,
        so a mistyped value is not silently replaced by the default).
    """
    env = os.environ.get(INLINE_RHS_ENV, "").strip()
    if not env:
        return INLINE_RHS_LINES
    if not (env.isascii() and env.isdigit()):
        raise BuildError(f"${INLINE_RHS_ENV} = {env!r} is not a non-negative integer (a number of lines; "
                         f"0: never inline; unset: {INLINE_RHS_LINES})")
    return int(env)


def build_jobs() -> int:
    """Compiler processes run at once: ``$LAGRANGE_GEN_BUILD_JOBS`` if set, else the number of CPUs (at most 8)."""
    env = os.environ.get("LAGRANGE_GEN_BUILD_JOBS", "")
    if env.strip().isdigit() and int(env) > 0:
        return int(env)
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n = os.cpu_count() or 1
    return max(1, min(8, n))


def _compile_command() -> tuple[list[str], list[str]]:
    """The compiler and linker commands of an extension module, as setuptools would run them."""
    import shlex

    cfg = sysconfig.get_config_var
    cc = _compiler()
    cflags = shlex.split(cfg("CFLAGS") or "") + shlex.split(os.environ.get("CFLAGS", ""))
    cflags += shlex.split(os.environ.get("CPPFLAGS", ""))
    cflags = [f for f in cflags if f != "-g"]
    paths = sysconfig.get_paths()
    inc = [f"-I{d}" for d in dict.fromkeys([paths["include"], paths["platinclude"]])]
    comp = cc + cflags + shlex.split(cfg("CCSHARED") or "") + inc + list(EXTRA_COMPILE_ARGS)
    ld = os.environ.get("LDSHARED")
    if ld:
        link = shlex.split(ld)
    else:
        link = shlex.split(cfg("LDSHARED") or "cc -shared")
        default_cc = shlex.split(cfg("CC") or "cc")
        if os.environ.get("CC") and link[:len(default_cc)] == default_cc:
            link = cc + link[len(default_cc):]
    link = [f for f in link if f != "-g"] + shlex.split(os.environ.get("LDFLAGS", ""))
    if sys.platform.startswith("linux"):
        link.append("-Wl,-Bsymbolic")  # PyInit_lg_wrapper of each module binds to its own definition
    return comp, link


class _Jobs:
    """Compiler processes run side by side (at most ``limit``), the largest source first."""

    def __init__(self, limit: int, tmp: Path) -> None:
        self.limit, self.tmp = limit, tmp
        self.pending: list[tuple[int, str, list[str]]] = []
        self.running: list[tuple[str, list[str], subprocess.Popen, object]] = []
        self.failed: list[str] = []
        self.messages: list[str] = []
        self.cpu: dict[str, float] = {}  # CPU seconds of each finished job

    def submit(self, cost: int, name: str, cmd: list[str]) -> None:
        self.pending.append((cost, name, cmd))
        self.pending.sort(key=lambda j: -j[0])

    def start(self, limit: int | None = None) -> None:
        """Start pending jobs while fewer than ``limit`` (default: the pool's limit) run."""
        limit = self.limit if limit is None else limit
        while self.pending and len(self.running) < limit:
            _, name, cmd = self.pending.pop(0)
            log = open(self.tmp / f".{name}.log", "w+b")
            try:
                proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
            except OSError as exc:
                log.close()
                self.failed.append(f"{name}: cannot run {cmd[0]!r}: {exc}")
                continue
            self.running.append((name, cmd, proc, log))

    def wait(self) -> None:
        """Run every job to its end (stops at the first failure)."""
        while self.running or (self.pending and not self.failed):
            self.start()
            for job in list(self.running):
                name, cmd, proc, log = job
                try:
                    pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
                except ChildProcessError:
                    pid, status, usage = proc.pid, 0, None
                    proc.poll()
                if pid == 0:
                    continue
                if usage is not None:
                    proc.returncode = os.waitstatus_to_exitcode(status)
                    self.cpu[name] = usage.ru_utime + usage.ru_stime
                self.running.remove(job)
                log.seek(0)
                text = log.read().decode(errors="replace").strip()
                log.close()
                if text:
                    self.messages.append(text)
                if proc.returncode != 0:
                    self.failed.append(f"{name}: command {cmd[0]!r} failed with exit code {proc.returncode}:\n{text}")
            if self.failed:
                self.kill()
                return
            if self.running:
                time.sleep(0.005)

    def kill(self) -> None:
        """Stop the jobs still running (an interrupted or failed build)."""
        for name, cmd, proc, log in self.running:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
            log.close()
        self.running.clear()
        self.pending.clear()


def require_cython(compiler: bool = False):
    """The ``Cython`` package (with ``compiler``: its compiler imported too, which a cache hit never
    needs), or a :class:`BuildError` naming it and how to install it."""
    try:
        import Cython
        if compiler:
            from Cython.Compiler import Main  # noqa: F401
    except ImportError as exc:
        raise BuildError(
            f"building a compiled module needs Cython, which could not be imported here ({exc}); "
            "install it with `python -m pip install cython` (it is a dependency of lagrange_gen)") from None
    return Cython


def _cythonize(src: Path, cfile: Path) -> None:
    """Translate the Cython module ``src`` into ``cfile`` (in this process)."""
    require_cython(compiler=True)
    from Cython.Compiler.Main import CompilationOptions, compile_single, default_options

    opts = CompilationOptions(default_options, language_level=3, output_file=str(cfile))
    res = compile_single(str(src), opts, full_module_name=src.stem)
    if res is None or getattr(res, "num_errors", 0):
        raise RuntimeError("Cython reported errors")


#: Translations kept in the translation cache (the oldest are removed beyond this).
TRANSLATION_CACHE_MAX = 64


def translation_cache_dir() -> Path | None:
    """Where Cython's translations of module texts are kept, shared by every build folder.

    ``cython/`` below the cache root (:func:`lagrange_gen.common.cache.cache_root`);
    None if it cannot be created or written (then Cython runs on every build).
    """
    from lagrange_gen.common.cache import cache_dir

    return cache_dir("cython")


def translation_key(pyx_text: str, header_lines: int) -> str:
    """The key of Cython's translation of a module text: the text after its ``header_lines`` comment lines
    (the model's name and hash, which the translation does not contain), the Cython and SciPy versions
    (the module cimports SciPy's BLAS declarations) and this lagrange_gen version."""
    Cython = require_cython()

    try:
        from importlib.metadata import version

        scipy_version = version("scipy")
    except Exception:  # noqa: BLE001 - no SciPy metadata: the key just does not carry it
        scipy_version = "?"
    body = pyx_text.split("\n", header_lines)[-1]
    head = (f"cython={Cython.__version__};scipy={scipy_version};lagrange_gen={__version__};"
            f"o1={O1_FUNCTION_LINES}:{','.join(HOT_FUNCTIONS)};build={hashlib.sha256(Path(__file__).read_bytes()).hexdigest()}\n")
    return hashlib.sha256((head + body).encode()).hexdigest()


def _cached_translation(cache: Path | None, key: str) -> str | None:
    """The cached C text of ``key``, if present and intact (its SHA-256 is in its record)."""
    data = _cached_file(cache, f"{key}.c")
    return None if data is None else data.decode()


def _store_translation(cache: Path | None, key: str, ctext: str) -> None:
    """Keep ``ctext`` as the translation of ``key``."""
    _store_file(cache, f"{key}.c", ctext.encode())


def _cached_file(cache: Path | None, name: str) -> bytes | None:
    """The bytes of ``name`` in the translation cache, if present and intact (SHA-256 in ``<name>.json``)."""
    if cache is None:
        return None
    try:
        rec = json.loads((cache / f"{name}.json").read_text())
        data = (cache / name).read_bytes()
    except (OSError, ValueError):
        return None
    if not isinstance(rec, dict) or rec.get("sha256") != hashlib.sha256(data).hexdigest():
        return None
    try:
        os.utime(cache / f"{name}.json")  # recently used: kept by the pruning
    except OSError:
        pass
    return data


def _store_file(cache: Path | None, name: str, data: bytes) -> None:
    """Keep ``data`` as ``name`` in the translation cache (atomic renames; a failure only costs a later rebuild)."""
    if cache is None:
        return
    try:
        _atomic_write(cache / name, data)
        _atomic_write(cache / f"{name}.json",
                      json.dumps({**RECORD_MARK, "sha256": hashlib.sha256(data).hexdigest()}) + "\n")
        prune_cache(cache)
    except OSError:
        pass


def _our_record(p: Path) -> str | None:
    """The SHA-256 of the file a lagrange_gen record ``<name>.json`` describes; None if not ours."""
    try:
        doc = json.loads(p.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("written_by") != RECORD_MARK["written_by"]:
        return None
    sha = doc.get("sha256")
    return sha if isinstance(sha, str) else None


def prune_cache(cache: Path, keep: int | None = None) -> list[Path]:
    """Keep the ``keep`` (:data:`TRANSLATION_CACHE_MAX`) most recently used entries of the translation cache.

    Only records that carry lagrange_gen's mark are pruned, and a record's data file only when its
    content is the one the record describes: a user's file in the folder is never deleted.
    Returns the files removed.
    """
    keep = TRANSLATION_CACHE_MAX if keep is None else keep
    recs = []
    for p in cache.glob("*.json"):
        sha = _our_record(p)
        if sha is not None:
            recs.append((p.stat().st_mtime, p, sha))
    recs.sort()
    removed = []
    for _, rec, sha in recs[:max(0, len(recs) - keep)]:
        data = rec.with_suffix("")
        try:
            if data.is_file() and not data.is_symlink() and hashlib.sha256(data.read_bytes()).hexdigest() == sha:
                data.unlink()
                removed.append(data)
            rec.unlink()
            removed.append(rec)
        except OSError:
            continue
    return removed


def wrapper_object_key(tkey: str, texts: list[str], header_lines: int, command: list[str]) -> str:
    """The key of the compiled Cython module (its object file): its translation ``tkey``, the C
    ``texts`` it includes (:data:`~lagrange_gen.codegen.emit.WRAPPER_HEADER`, the same for every
    model), each after its ``header_lines`` comment lines, the compile command and the compiler's
    version."""
    h = hashlib.sha256(f"{tkey}\n{' '.join(command)}\nccversion={compiler_version()}\n".encode())
    for text in texts:
        body = text.split("\n", header_lines)[-1].encode()
        h.update(f"{len(body)}:".encode() + body)
    return h.hexdigest()


def _translate(source: str, src: Path, cfile: Path, header_lines: int, jobs: _Jobs, stats: dict) -> tuple[str, str]:
    """Cython's C of the module text ``source`` (written at ``src``): from the translation cache, or
    translated into ``cfile`` here (and kept).  Returns ``(translation key, C text)``."""
    cache = translation_cache_dir()
    tkey = translation_key(source, header_lines)
    ctext = _cached_translation(cache, tkey)
    if ctext is None:
        tcy = time.perf_counter()
        jobs.start(max(1, jobs.limit - 1))  # one CPU for Cython meanwhile
        log = io.StringIO()
        try:
            with contextlib.redirect_stderr(log), contextlib.redirect_stdout(log):
                _cythonize(src, cfile)
            ctext, _ = size_optimise(cfile.read_text())
        except Exception as exc:  # Cython reports errors on stderr, then raises
            jobs.kill()
            raise BuildError(f"Cython failed on {src}:\n{log.getvalue().strip() or exc}\n"
                             f"(source kept in {src.parent})") from None
        _store_translation(cache, tkey, ctext)
        stats["cython"] = time.perf_counter() - tcy
    return tkey, ctext


def wrapper_object(source: str, header: str, header_lines: int, header_lines_c: int, tmp: Path, jobs: _Jobs,
                   stats: dict, job: str | None = None, inline: dict | None = None) -> tuple[Path, str | None]:
    """The compiled object of the Cython module text ``source`` (its first ``header_lines`` lines name
    the model) with the header text ``header`` (:data:`~lagrange_gen.codegen.emit.WRAPPER_HEADER`,
    model-independent after its first ``header_lines_c`` lines), in ``tmp``.

    Taken from the translation cache (:func:`wrapper_object_key`) if there, else its compile is
    submitted to ``jobs`` (Cython's translation first, also cached).  Returns the object's path and,
    when it is being compiled, the key to keep it under once ``jobs`` has finished (:func:`_keep_object`).
    The compile is the job ``job`` of ``jobs`` (default: the C file's name).  ``inline``: file name ->
    text of :data:`~lagrange_gen.codegen.emit.BODY_HEADER` and the bodies to compile into the module's
    unit (:func:`inline_rhs_lines`; they enter the key, so that object is the model's own).
    """
    from lagrange_gen.codegen.emit import WRAPPER_HEADER, WRAPPER_NAME

    src, cfile, obj = tmp / f"{WRAPPER_NAME}.pyx", tmp / f"{WRAPPER_NAME}.c", tmp / f"{WRAPPER_NAME}.o"
    src.write_text(source)
    (tmp / WRAPPER_HEADER).write_text(header)
    base_comp, _ = _compile_command()
    cache = translation_cache_dir()
    tkey = translation_key(source, header_lines)
    okey = wrapper_object_key(tkey, [header, *(inline or {}).values()], header_lines_c, base_comp)
    odata = _cached_file(cache, f"{okey}.o")
    stats["wrapper_object_cached"] = odata is not None
    if odata is not None:
        obj.write_bytes(odata)
        return obj, None
    _, ctext = _translate(source, src, cfile, header_lines, jobs, stats)
    if inline:
        from lagrange_gen.codegen.emit import BODY_HEADER

        # Python.h comes first (before any standard header), with the define Cython's C puts at its top
        ctext = (f'#define PY_SSIZE_T_CLEAN\n#include <Python.h>\n#include "{BODY_HEADER}"\n' + ctext
                 + "".join(f'\n#include "{f}"\n' for f in inline if f != BODY_HEADER))
    cfile.write_text(ctext)
    jobs.submit(len(ctext), job or cfile.name, base_comp + [f"-I{tmp}", "-c", str(cfile), "-o", str(obj)])
    return obj, okey


def _keep_object(obj: Path, okey: str | None, jobs: _Jobs) -> None:
    """Keep the object compiled by :func:`wrapper_object` in the translation cache (after ``jobs.wait()``)."""
    if okey is not None and not jobs.failed and obj.is_file():
        _store_file(translation_cache_dir(), f"{okey}.o", obj.read_bytes())


def _compile_in(gen: Generated, tmp: Path, so_path: Path, pyx_path: Path) -> dict:
    """Compile ``gen`` in the private directory ``tmp``; move the results into place.

    The expression bodies (plain C, :attr:`Generated.c_sources`) are compiled by separate compiler
    processes, started before Cython translates the module (if its object is not cached), and the
    module's object joins them; at most :func:`build_jobs` processes run at once, the largest
    first.  A body longer than :data:`O1_BODY_LINES` lines is compiled at ``-O1`` (except
    :data:`HOT_PARTS`).
    """
    from lagrange_gen.codegen.emit import BODY_HEADER, WRAPPER_HEADER, WRAPPER_NAME

    modname = gen.module_name
    for fname, text in gen.c_sources.items():
        (tmp / fname).write_text(text)
    limit = inline_rhs_lines()
    inline = [f for f in (f"lg_{p}.c" for p in HOT_PARTS) if f in gen.c_sources] if (
        limit and gen.c_sources.get("lg_rhs.c", "").count("\n") <= limit) else []
    base_comp, link = _compile_command()
    comp = base_comp + [f"-I{tmp}"]
    jobs = _Jobs(build_jobs(), tmp)
    stats: dict = {"cython": 0.0, "wrapper_object_cached": False}
    built = tmp / so_path.name
    objs = []
    for fname, text in gen.c_sources.items():
        if not fname.endswith(".c") or fname in inline:
            continue
        part = fname[3:-2]
        lines = text.count("\n")
        level = [] if part in HOT_PARTS else ["-O0"] if lines > O0_BODY_LINES else ["-O1"] if lines > O1_BODY_LINES else []
        obj = tmp / f"{fname[:-2]}.o"
        objs.append(obj)
        jobs.submit(len(text), fname, comp + level + ["-c", str(tmp / fname), "-o", str(obj)])
    src, cfile = tmp / f"{WRAPPER_NAME}.pyx", tmp / f"{WRAPPER_NAME}.c"
    files = f"files: {src} (Cython source), {cfile} (C source), {', '.join(gen.c_sources)} (C of the expression bodies); kept in {tmp}"
    try:
        try:
            wobj, okey = wrapper_object(gen.source, gen.c_sources[WRAPPER_HEADER],
                                        len(gen.spec.header) if gen.spec is not None else 0,
                                        len(gen.spec.cheader) if gen.spec is not None else 0, tmp, jobs, stats,
                                        inline={f: gen.c_sources[f] for f in ([BODY_HEADER] + inline if inline else [])})
        except BuildError as exc:
            raise BuildError(f"model {modname}: {exc}") from None
        jobs.wait()
        _keep_object(wobj, okey, jobs)
        if not jobs.failed:
            jobs.submit(0, "link", link + [str(wobj)] + [str(o) for o in objs] + ["-o", str(built)])
            jobs.wait()
    except BaseException:
        jobs.kill()
        raise
    if jobs.failed or not built.is_file():
        detail = "\n".join(jobs.failed).strip() or "the compiler produced no module"
        raise BuildError(f"compiling model {modname} failed.\ncompiler output:\n{detail}\n{files}")
    body = pyx_path.with_name(f"{modname}_body.c")
    with open(tmp / body.name, "w") as f:
        f.write(gen.body_source)
    os.replace(tmp / body.name, body)
    os.replace(built, so_path)
    os.replace(src, pyx_path)
    stats["cc_cpu"] = sum(jobs.cpu.values())
    stats["wrapper_cc_cpu"] = jobs.cpu.get(cfile.name, 0.0)
    stats["cc_cpu_parts"] = dict(jobs.cpu)
    return stats
