"""Safe output paths: lagrange_gen never deletes or overwrites a file it did not write.

A report folder (``fit --out DIR``) carries a marker file, :data:`MARKER`, a JSON document with
the lagrange_gen version, the model and the SHA-256 of every file written.  A folder may receive
a report when it does not exist, is empty, or holds an earlier report (recognised by its marker,
holding only the files the marker lists, none of them changed since) and replacing it was asked
for.  Replacing deletes only the files the marker lists.  Anything else is refused with
:class:`OutputPathError` before any work is done.

The files of a report go through the guard of every output file
(:mod:`lagrange_gen.common.safe_write`): none may be, or replace or delete, a protected file (the
model file, a module it imports, the command's input files, or a link to one of them), and the
marker is written atomically with the user's umask.  Single output files (``simulate --out``,
figures, tables, FMUs) use :func:`lagrange_gen.common.safe_write.check_target` directly.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Callable, Iterable, Mapping

from lagrange_gen.common.errors import OutputPathError
from lagrange_gen.common.safe_write import protected_by, write_atomic

__all__ = ["MARKER", "OutputPathError", "ReportDir", "check_report_dir", "write_report_dir"]

#: name of the marker file of a report folder
MARKER = ".lagrange_gen_report"
_TMP = ".lagrange_gen_tmp."
_SHOWN = 5


@dataclass
class ReportDir:
    """A checked report folder.

    Attributes
    ----------
    path : Path
        The folder (absolute).
    exists : bool
        Whether it exists now.
    old_files : dict
        ``{file: [SHA-256, ...]}`` of an earlier report to delete (relative, POSIX separators); empty otherwise.
    stale : list of Path
        Left-over temporary folders of an interrupted earlier write, removed on writing.
    """

    path: Path
    exists: bool
    old_files: dict = field(default_factory=dict)
    stale: list = field(default_factory=list)


def _sha256(p: Path) -> str:
    h = hashlib.sha256()
    with p.open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _listing(d: Path) -> tuple[list[str], list[Path]]:
    """Every file (and empty folder) under ``d`` relative to it, and our stale temporary folders."""
    found, stale = [], []
    for root, dirs, files in os.walk(d):
        r = Path(root)
        for name in list(dirs):
            if r == d and name.startswith(_TMP):
                stale.append(r / name)
                dirs.remove(name)
            elif (r / name).is_symlink():
                found.append((r / name).relative_to(d).as_posix())
                dirs.remove(name)
        found += [(r / f).relative_to(d).as_posix() for f in files]
        if r != d and not dirs and not files:
            found.append(r.relative_to(d).as_posix() + "/")
    return sorted(found), stale


def _names(items: Iterable[str]) -> str:
    items = list(items)
    s = ", ".join(items[:_SHOWN])
    return s + (f" and {len(items) - _SHOWN} more" if len(items) > _SHOWN else "")


def _read_marker(d: Path) -> dict:
    mk = d / MARKER
    try:
        doc = json.loads(mk.read_text(encoding="utf-8"))
        files = doc["files"]
        if not isinstance(files, dict) or not all(isinstance(v, (str, list)) for v in files.values()):
            raise ValueError("'files' is not a mapping of names to SHA-256")
        files = {k: [v] if isinstance(v, str) else [str(x) for x in v] for k, v in files.items()}
        doc["files"] = files
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise OutputPathError(f"{d}: its report marker {MARKER} cannot be read ({exc}); lagrange_gen does not "
                              f"touch this folder: choose another --out, or remove the folder yourself") from None
    for name in files:
        pp = PurePosixPath(name)
        if pp.is_absolute() or ".." in pp.parts or name == MARKER:
            raise OutputPathError(f"{d}: its report marker {MARKER} lists {name!r}, which is not a report file; "
                                  f"lagrange_gen does not touch this folder")
    return doc


def _writable(d: Path, out) -> None:
    if not os.access(d, os.W_OK | os.X_OK):
        raise OutputPathError(f"--out {os.fspath(out)!r}: the folder {str(d)!r} is not writable")


def _refuse_protected(d: Path, out, names: Iterable[str], protected: Mapping[str, object] | None, doing: str) -> None:
    """Refuse to ``doing`` (replace, delete) a file of the report folder that is a protected file."""
    for f in names:
        hit = protected_by(d / f, protected)
        if hit is not None:
            raise OutputPathError(f"--out {os.fspath(out)!r}: the report file {f!r} is {hit[0]} "
                                  f"({os.fspath(hit[1])!r}); writing the report would {doing} it: give another folder")


def check_report_dir(out: str | os.PathLike, replace: bool = False, flag: str = "--force",
                     protected: Mapping[str, object] | None = None) -> ReportDir:
    """Check that the folder ``out`` may receive a report, without changing anything.

    Parameters
    ----------
    out : str or path-like
        The report folder.
    replace : bool
        Whether an earlier report there may be replaced.
    flag : str
        How the user asks for ``replace`` (named in the message).
    protected : dict, optional
        ``{what: path}`` of files that must survive (the model file, its imports, the records):
        ``out`` may not be one, and an earlier report's files (replaced or deleted) may not be one.

    Raises
    ------
    OutputPathError
        ``out`` is a file (a protected one named as such); or a folder that holds files other than
        an earlier report's; or an earlier report that was changed since, that ``replace`` does not
        allow to replace, or one of whose files is a protected file.
    """
    d = Path(os.path.abspath(os.fspath(out)))
    hit = protected_by(d, protected)
    if hit is not None:
        raise OutputPathError(f"--out {os.fspath(out)!r} is {hit[0]} ({os.fspath(hit[1])!r}); writing the report "
                              f"there would destroy it: give a new or empty folder")
    if not d.exists() and not d.is_symlink():
        base = next(a for a in d.parents if a.exists())
        if not base.is_dir():
            raise OutputPathError(f"--out {os.fspath(out)!r}: {str(base)!r} is a file, not a folder")
        _writable(base, out)
        return ReportDir(d, False)
    if not d.is_dir():
        raise OutputPathError(f"--out {os.fspath(out)!r} is an existing file, not a folder: give a new or empty "
                              f"folder for the report")
    _writable(d, out)
    found, stale = _listing(d)
    if not found:
        return ReportDir(d, True, {}, stale)
    if MARKER not in found:
        raise OutputPathError(
            f"--out {os.fspath(out)!r} is a folder that is not empty and is not a lagrange_gen report "
            f"(it holds {_names(found)}); lagrange_gen never deletes files it did not write: give a new or "
            f"empty folder")
    doc = _read_marker(d)
    listed = doc["files"]
    foreign = [f for f in found if f != MARKER and f not in listed]
    if foreign:
        raise OutputPathError(
            f"--out {os.fspath(out)!r} holds an earlier report but also other files ({_names(foreign)}); "
            f"lagrange_gen never deletes files it did not write: move them, or give another folder")
    changed = [f for f, h in listed.items() if f in found and _sha256(d / f) not in h]
    if changed:
        raise OutputPathError(
            f"--out {os.fspath(out)!r} holds an earlier report whose file(s) {_names(changed)} were changed "
            f"since lagrange_gen wrote them; lagrange_gen does not delete them: move them, or give another folder")
    _refuse_protected(d, out, [f for f in listed if f in found], protected, "replace or delete")
    if not replace:
        raise OutputPathError(
            f"--out {os.fspath(out)!r} holds an earlier report (model {doc.get('model', '?')!r}); pass {flag} "
            f"to replace it, or give another folder")
    return ReportDir(d, True, {f: h for f, h in listed.items() if f in found}, stale)


def write_report_dir(out: str | os.PathLike, write: Callable[[Path], None], *, model: str, replace: bool = False,
                     version: str = "", flag: str = "--force", protected: Mapping[str, object] | None = None) -> Path:
    """Write a report folder safely.

    ``write(tmp)`` writes the report's files into a temporary folder inside the target; they are then
    moved into place and the marker written.  On a failure nothing of the user's is touched and the
    temporary folder is removed (and the target too, when this call created it and it is empty).

    Parameters
    ----------
    out : str or path-like
        The report folder (see :func:`check_report_dir` for what it may hold).
    write : callable
        Writes the files into the folder it is given.
    model : str
        The model name, recorded in the marker.
    replace : bool
        Whether an earlier report may be replaced.
    version : str
        The lagrange_gen version, recorded in the marker.
    flag : str
        How the user asks for ``replace``.
    protected : dict, optional
        ``{what: path}`` of files that must survive (see :func:`check_report_dir`); each new
        report file is checked against them too before it is moved into place.

    Returns
    -------
    Path
        The report folder (absolute).
    """
    rd = check_report_dir(out, replace=replace, flag=flag, protected=protected)
    d = rd.path
    created = not rd.exists
    try:
        d.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=_TMP, dir=d))
    except OSError as exc:
        raise OutputPathError(f"cannot create the report folder {str(d)!r}: {exc.strerror or exc}") from None
    try:
        write(tmp)
        new = {p.relative_to(tmp).as_posix(): _sha256(p) for p in sorted(tmp.rglob("*")) if p.is_file()}
        if MARKER in new:
            raise OutputPathError(f"a report file may not be named {MARKER}")
        _refuse_protected(d, out, new, protected, "overwrite")
        # first list every file of ours that can be in the folder, so an interruption leaves a report
        # folder that the next run still recognises
        both = {f: sorted(set(rd.old_files.get(f, [])) | ({new[f]} if f in new else set())) for f in {*rd.old_files, *new}}
        _write_marker(d, both, model, version)
        for f in rd.old_files:
            if f not in new:
                p = d / f
                if p.is_dir() and not p.is_symlink():
                    p.rmdir()
                else:
                    p.unlink(missing_ok=True)
        for f in new:
            (d / f).parent.mkdir(parents=True, exist_ok=True)
            os.replace(tmp / f, d / f)
        _write_marker(d, new, model, version)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        if created:
            try:
                d.rmdir()
            except OSError:
                pass
        raise
    shutil.rmtree(tmp, ignore_errors=True)
    for s in rd.stale:
        shutil.rmtree(s, ignore_errors=True)
    _remove_empty_dirs(d)
    return d


def _remove_empty_dirs(d: Path) -> None:
    for root, dirs, files in os.walk(d, topdown=False):
        r = Path(root)
        if r != d and not any(r.iterdir()):
            r.rmdir()


def _write_marker(d: Path, files: dict, model: str, version: str) -> None:
    doc = {"written_by": "lagrange_gen fit", "version": version, "model": model, "files": files}
    text = json.dumps(doc, indent=2) + "\n"
    write_atomic(d / MARKER, lambda tmp: tmp.write_text(text, encoding="utf-8", newline=""))
