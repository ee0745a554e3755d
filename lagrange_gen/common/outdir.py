"""Safe output paths: lagrange_gen never deletes or overwrites a file it did not write.

A report folder (``fit --out DIR``) carries a marker file, :data:`MARKER`, a JSON document with
the lagrange_gen version, the model and the SHA-256 of every file written.  A folder may receive
a report when it does not exist, is empty, or holds an earlier report (recognised by its marker,
holding only the files the marker lists, none of them changed since) and replacing it was asked
for.  Replacing deletes only the files the marker lists.  Anything else is refused with
:class:`OutputPathError` before any work is done.

:func:`check_output_file` guards a single output file (``simulate --out``): it must not be one
of the command's own input files, nor a folder.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Callable, Iterable

from lagrange_gen.common.errors import LagrangeGenError

__all__ = ["MARKER", "OutputPathError", "ReportDir", "check_report_dir", "write_report_dir", "check_output_file",
           "write_text_atomic"]

#: name of the marker file of a report folder
MARKER = ".lagrange_gen_report"
_TMP = ".lagrange_gen_tmp."
_SHOWN = 5


class OutputPathError(LagrangeGenError, ValueError):
    """An output path would overwrite or delete a file that lagrange_gen did not write."""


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


def check_report_dir(out: str | os.PathLike, replace: bool = False, flag: str = "--force") -> ReportDir:
    """Check that the folder ``out`` may receive a report, without changing anything.

    Parameters
    ----------
    out : str or path-like
        The report folder.
    replace : bool
        Whether an earlier report there may be replaced.
    flag : str
        How the user asks for ``replace`` (named in the message).

    Raises
    ------
    OutputPathError
        ``out`` is a file; or a folder that holds files other than an earlier report's; or an
        earlier report that was changed since, or that ``replace`` does not allow to replace.
    """
    d = Path(os.path.abspath(os.fspath(out)))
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
    if not replace:
        raise OutputPathError(
            f"--out {os.fspath(out)!r} holds an earlier report (model {doc.get('model', '?')!r}); pass {flag} "
            f"to replace it, or give another folder")
    return ReportDir(d, True, {f: h for f, h in listed.items() if f in found}, stale)


def write_report_dir(out: str | os.PathLike, write: Callable[[Path], None], *, model: str, replace: bool = False,
                     version: str = "", flag: str = "--force") -> Path:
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

    Returns
    -------
    Path
        The report folder (absolute).
    """
    rd = check_report_dir(out, replace=replace, flag=flag)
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
    write_text_atomic(d / MARKER, json.dumps(doc, indent=2) + "\n")


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file beside it, so a failure leaves the old file."""
    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", dir=p.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.chmod(tmp, p.stat().st_mode & 0o7777 if p.exists() else 0o666 & ~_umask())
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def check_output_file(out: str | os.PathLike, protected: dict, option: str = "--out") -> Path:
    """Check that the output file ``out`` is none of the ``protected`` files and not a folder.

    Parameters
    ----------
    out : str or path-like
        The output file.
    protected : dict
        ``{what: path}`` of the command's own input files (``{"--inputs": "in.csv", "the model file": "m.py"}``).
    option : str
        The option that names ``out``, for the message.

    Returns
    -------
    Path
        ``out``, absolute.

    Raises
    ------
    OutputPathError
        ``out`` is a folder, its folder does not exist, or it is one of the protected files.
    """
    p = Path(os.path.abspath(os.fspath(out)))
    if p.is_dir():
        raise OutputPathError(f"{option} {os.fspath(out)!r} is a folder; give a file name for the result CSV")
    if not p.parent.is_dir():
        raise OutputPathError(f"{option} {os.fspath(out)!r}: the folder {str(p.parent)!r} does not exist")
    for what, q in protected.items():
        if q is None:
            continue
        qp = Path(os.path.abspath(os.fspath(q)))
        same = qp == p or p.resolve() == qp.resolve()
        if not same and p.exists() and qp.exists():
            same = os.path.samefile(p, qp)
        if same:
            raise OutputPathError(f"{option} {os.fspath(out)!r} is {what} ({os.fspath(q)!r}); writing the result "
                                  f"there would destroy it: give another file name")
    return p
