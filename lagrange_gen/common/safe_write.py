"""One guard for every file lagrange_gen writes: check the target and the writer before the work,
write atomically with the user's umask, and keep the result safe when a late write fails.

Every output file (``simulate --out``, ``sweep --out``, the ``--plot`` figures of ``modes``,
``critical-speed`` and ``sweep``, ...) goes through :func:`check_target` *before* any work is done
and through :func:`write_atomic` when it is written:

* **Protected files.** The target may not be the model file, a module of the model file's folder
  that it imports (:func:`lagrange_gen.definition.loader.folder_imports`), an input file of the command, nor
  reach one of them through a symbolic link or a hard link (:func:`model_files` lists them).
* **The target.** Not a folder, not a device or pipe; its folder exists and is writable; its
  extension is one the writer knows (a figure without an extension would be written by
  matplotlib under another name than the one given).
* **The writer.** An optional package the format needs (pyarrow for Parquet, xarray and a NetCDF
  engine for ``.nc``) is installed; the message names the extra ``pip install 'lagrange_gen[sweep]'``.
* **Writing.** Through a temporary file beside the target, renamed over it (a symbolic link at the
  target is replaced, never followed); the new file's mode is ``0o666 & ~umask`` (an existing
  file keeps its mode), as any program's output.
* **A late failure** (disk full, the folder made read-only meanwhile): :func:`rescue` writes the
  result (CSV text) to a file in the temporary directory and the error names it.

The FMU export (:func:`lagrange_gen.fmu.export.export_fmu`: ``suffixes={".fmu": "fmu"}``, the
model file of the EOM protected) and the unit store use the same two calls; the report folder of
``fit --out`` (:func:`lagrange_gen.common.outdir.write_report_dir`) keeps its own folder rule, and
each file it replaces or deletes is checked with :func:`protected_by` against the same protected
files.
"""
from __future__ import annotations

import importlib.util
import os
import stat
import tempfile
from pathlib import Path
from typing import Callable, Mapping, Sequence

from lagrange_gen.common.errors import OutputPathError

__all__ = ["OutputPathError", "check_target", "model_files", "protected_by", "write_atomic", "save_figure", "rescue",
           "file_mode",
           "FIGURE_SUFFIXES", "TABLE_SUFFIXES", "missing_writer", "EXTRA", "check_all"]

#: The extra that installs every optional writer: ``pip install 'lagrange_gen[sweep]'``.
EXTRA = "sweep"
#: Figure formats (matplotlib's, by extension).
FIGURE_SUFFIXES = {s: s[1:] for s in (".png", ".pdf", ".svg", ".svgz", ".eps", ".ps", ".jpg", ".jpeg", ".tif",
                                      ".tiff", ".webp", ".pgf")}
#: Sweep table formats, by extension.
TABLE_SUFFIXES = {".parquet": "parquet", ".pq": "parquet", ".nc": "netcdf", ".nc4": "netcdf",
                  ".netcdf": "netcdf", ".csv": "csv"}
#: What each format needs: alternatives of modules (one of each inner tuple must import).
_NEEDS = {"parquet": (("pyarrow",),), "netcdf": (("xarray",), ("netCDF4", "h5netcdf", "scipy"))}
_PREFIX = ".lagrange_gen_tmp."


def missing_writer(kind: str) -> str | None:
    """The optional package the format ``kind`` needs and that is not installed (None: all there)."""
    for alts in _NEEDS.get(kind, ()):
        if not any(_importable(m) for m in alts):
            return alts[0]
    return None


def _importable(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):  # sys.modules[name] = None, a broken install
        return False


def model_files(model) -> dict[str, Path]:
    """``{what: path}`` of the model file and the modules of its folder it imports.

    ``model`` is the model file's path (its imports read statically,
    :func:`~lagrange_gen.common.source_files.folder_imports`), or a model loaded from a file (a
    :class:`~lagrange_gen.definition.model.Model`, or the EOM derived from one): its ``source``
    and the modules it imported as it ran (``local_sources``).  A model built in Python, not
    from a file, has none; None gives none.
    """
    if model is None:
        return {}
    if not isinstance(model, (str, os.PathLike)):
        obj = getattr(model, "model", model)  # an EOM carries its Model
        src = getattr(obj, "source", None)
        if not src:
            return {}
        out = model_files(src)
        for f in getattr(obj, "local_sources", ()) or ():
            out.setdefault(f"the module {Path(f).name!r} that the model file imports", Path(f))
        return out
    from lagrange_gen.common.source_files import folder_imports

    p = Path(model)
    out = {"the model file": p}
    if p.is_file():
        for q in folder_imports(p):
            out[f"the module {q.name!r} that the model file imports"] = q
    return out


def protected_by(p: Path, protected: Mapping[str, object] | None) -> tuple[str, object] | None:
    """``(what, path)`` of the file of ``protected`` that ``p`` is (the same path, a link to it), else None."""
    for what_p, q in (protected or {}).items():
        if q is not None and _same(Path(os.path.abspath(os.fspath(p))), Path(os.fspath(q))):
            return what_p, q
    return None


def _same(p: Path, q: Path) -> bool:
    qa = Path(os.path.abspath(q))
    if qa == p:
        return True
    try:
        if p.resolve() == qa.resolve():
            return True
        return p.exists() and qa.exists() and os.path.samefile(p, qa)
    except OSError:
        return False


def check_target(out: str | os.PathLike, *, option: str = "--out", protected: Mapping[str, object] | None = None,
                 suffixes: Mapping[str, str] | None = None, what: str = "the result") -> Path:
    """Check that ``out`` may be written, before any work is done.

    Parameters
    ----------
    out : str or path-like
        The file to write.
    option : str
        The option or argument that names it (``--plot``, ``out=``), for the messages.
    protected : dict, optional
        ``{what: path}`` of files that must survive: the model file and its imports
        (:func:`model_files`), the command's input files; None values are skipped.
    suffixes : dict, optional
        ``{extension: format}`` the writer knows (:data:`FIGURE_SUFFIXES`, :data:`TABLE_SUFFIXES`);
        the format's optional packages must be installed (:func:`missing_writer`).
    what : str
        What is written, for the messages.

    Returns
    -------
    Path
        ``out``, absolute (a symbolic link not resolved: it is replaced, not followed).

    Raises
    ------
    OutputPathError
        One line naming ``option`` and what is wrong.
    """
    given = os.fspath(out)
    if not given.strip():
        raise OutputPathError(f"{option} is empty: give a file name")
    p = Path(os.path.abspath(given))
    if p.is_dir():
        raise OutputPathError(f"{option} {given!r} is a folder; give a file name for {what}")
    hit = protected_by(p, protected)
    if hit is not None:
        raise OutputPathError(f"{option} {given!r} is {hit[0]} ({os.fspath(hit[1])!r}); writing {what} there would "
                              f"destroy it: give another file name")
    if suffixes is not None:
        kind = suffixes.get(p.suffix.lower())
        if kind is None:
            known = ", ".join(sorted(suffixes))
            raise OutputPathError(f"{option} {given!r}: " + (f"no file extension" if not p.suffix else
                                  f"unknown extension {p.suffix!r}") + f"; give one of {known}")
        lack = missing_writer(kind)
        if lack is not None:
            raise OutputPathError(
                f"{option} {given!r}: writing {kind} needs the package {lack}, which is not installed: "
                f"pip install 'lagrange_gen[{EXTRA}]' (or pip install {lack}), or write a .csv file")
    if not p.parent.is_dir():
        raise OutputPathError(f"{option} {given!r}: the folder {str(p.parent)!r} does not exist")
    if not os.access(p.parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"{option} {given!r}: the folder {str(p.parent)!r} is not writable")
    if p.exists() and not p.is_symlink() and not stat.S_ISREG(p.stat().st_mode):
        raise OutputPathError(f"{option} {given!r} exists and is not a regular file")
    return p


def _umask() -> int:
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode(existing: Path | None = None) -> int:
    """The mode of a new output file: an existing regular file's own, else ``0o666 & ~umask``."""
    if existing is not None and existing.is_file() and not existing.is_symlink():
        return existing.stat().st_mode & 0o7777
    return 0o666 & ~_umask()


def write_atomic(out: str | os.PathLike, write: Callable[[Path], None]) -> Path:
    """Write a file through a temporary file beside it, then rename it over ``out``.

    ``write(tmp)`` writes the content to the path it is given (which ends with ``out``'s
    extension, so matplotlib and pandas pick the format from it).  A failure leaves ``out`` as it
    was and removes the temporary file.  The file gets :func:`file_mode`.

    Returns
    -------
    Path
        ``out``, absolute.
    """
    p = Path(os.path.abspath(os.fspath(out)))
    fd, tmp = tempfile.mkstemp(prefix=_PREFIX, suffix=p.suffix, dir=p.parent)
    os.close(fd)
    t = Path(tmp)
    try:
        write(t)
        os.chmod(t, file_mode(p))
        os.replace(t, p)
    except BaseException:
        t.unlink(missing_ok=True)
        raise
    return p


def save_figure(fig, path: str | os.PathLike, *, option: str = "path", protected: Mapping[str, object] | None = None,
                dpi: int = 110) -> Path:
    """Save a matplotlib figure through the guard: :func:`check_target` (a figure extension), then
    :func:`write_atomic`.

    Returns
    -------
    Path
        ``path``, absolute.

    Raises
    ------
    OutputPathError
        ``path`` is a folder, a protected file, has no figure extension, or cannot be written.
    """
    check_target(path, option=option, protected=protected, suffixes=FIGURE_SUFFIXES, what="the figure")
    return write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=dpi))


def rescue(text: str, name: str) -> Path:
    """Keep ``text`` (a result whose own target could not be written) in the temporary directory.

    Returns the file's path (``$TMPDIR/lagrange_gen_rescued_<name>_XXXX.csv``), for the message.
    """
    stem = "".join(c if c.isalnum() or c in "-_." else "_" for c in Path(name).stem)[:60] or "result"
    fd, tmp = tempfile.mkstemp(prefix=f"lagrange_gen_rescued_{stem}_", suffix=".csv")
    with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
    os.chmod(tmp, file_mode())
    return Path(tmp)


def check_all(targets: Sequence[tuple[object, str, Mapping[str, str] | None]],
              protected: Mapping[str, object]) -> list[Path]:
    """:func:`check_target` for several ``(out, option, suffixes)`` of one command; two may not be one file."""
    seen: dict[Path, str] = {}
    out = []
    for target, option, suffixes in targets:
        if target is None:
            continue
        what = "the figure" if suffixes is FIGURE_SUFFIXES else "the table" if suffixes is TABLE_SUFFIXES else "the result"
        p = check_target(target, option=option, protected=protected, suffixes=suffixes, what=what)
        for q, opt in seen.items():
            if _same(p, q):
                raise OutputPathError(f"{option} {os.fspath(target)!r} is also {opt}: give two different files")
        seen[p] = option
        out.append(p)
    return out
