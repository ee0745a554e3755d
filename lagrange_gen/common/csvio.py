"""The one CSV reader of lagrange_gen: ``fit`` records and ``simulate --inputs`` files.

A table is a text file (UTF-8, with or without the byte-order mark Excel writes) with a header
row of unique column names and rows of numbers.  The separator is detected from the header:
``,`` first, then ``;`` (the European Excel export), then a tab, then runs of blanks.  Numbers use
a decimal point; a file with decimal commas is refused with a message that says so.  Blank lines
are skipped, but every message counts lines as an editor does (the first line is line 1), so the
line it names is the line to look at.

Every problem raises :class:`~lagrange_gen.common.errors.DataError` naming the file, the line and the
column: a missing or unreadable file, a header-only file, a ragged row, an empty, non-numeric,
NaN or infinite cell, a duplicate or empty column name, a missing or non-increasing ``t``.
"""
from __future__ import annotations

import csv
import difflib
import io
import os
import re
from dataclasses import dataclass

import numpy as np

from lagrange_gen.common.errors import DataError

__all__ = ["Table", "read_table", "close_match", "require_inputs"]

#: a cell that is a number written with a decimal comma (``0,5``, ``-1,25e-3``)
_DECIMAL_COMMA = re.compile(r"^\s*[+-]?\d+,\d+([eE][+-]?\d+)?\s*$")
_MAX_NAMED = 6


@dataclass
class Table:
    """A numeric table read from a CSV file.

    Attributes
    ----------
    path : str
        The file, as given.
    header : list of str
        Column names, in file order (surrounding blanks and a byte-order mark removed).
    data : ndarray, shape (rows, columns)
        The values, all finite.
    lines : ndarray of int
        The file's line number (1 = the header) of each data row.
    delimiter : str
        The separator found (``","``, ``";"``, ``"\\t"`` or ``" "`` for runs of blanks).
    """

    path: str
    header: list
    data: np.ndarray
    lines: np.ndarray
    delimiter: str

    def column(self, name: str) -> np.ndarray:
        """A copy of the column ``name``."""
        return self.data[:, self.header.index(name)].copy()

    @property
    def rows(self) -> int:
        """Number of data rows."""
        return int(self.data.shape[0])


def close_match(name: str, choices, cutoff: float = 0.75) -> str | None:
    """The choice ``name`` most probably misspells (same letters in another case first), or None."""
    choices = [str(c) for c in choices]
    for c in choices:
        if c.lower() == name.lower() and c != name:
            return c
    m = difflib.get_close_matches(name, choices, n=1, cutoff=cutoff)
    return m[0] if m else None


def require_inputs(table: Table, input_names) -> None:
    """Refuse ``table`` unless it has a column for every model input (naming a close spelling)."""
    input_names = list(input_names)
    missing = [n for n in input_names if n not in table.header]
    if missing:
        hints = [f"{n!r} (is {m!r} it?)" if (m := close_match(n, table.header)) else repr(n) for n in missing]
        raise DataError(f"CSV file {table.path!r} lacks the input column(s) {', '.join(hints)}: every model input "
                        f"must be given (the model's inputs are {', '.join(input_names)}; the file's columns are "
                        f"{', '.join(table.header)})")


def _names(items) -> str:
    items = list(items)
    shown = ", ".join(repr(x) for x in items[:_MAX_NAMED])
    return shown + (f" and {len(items) - _MAX_NAMED} more" if len(items) > _MAX_NAMED else "")


def _text(path: str, where: str) -> str:
    if not os.path.exists(path):
        raise DataError(f"{where} does not exist")
    if os.path.isdir(path):
        raise DataError(f"{where} is a folder, not a CSV file")
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        raise DataError(f"{where} cannot be read: {exc.strerror or exc}") from None
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise DataError(f"{where} is UTF-16 text (Excel's 'Unicode text'); save it as 'CSV UTF-8' or plain CSV")
    if b"\x00" in raw:
        raise DataError(f"{where} is not a text CSV file (it holds NUL bytes)")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise DataError(f"{where}, line {line}: not UTF-8 text (byte {raw[exc.start]:#04x}); "
                        f"save the file as UTF-8 CSV") from None


def _delimiter(header_line: str) -> str:
    for d in (",", ";", "\t"):
        if d in header_line:
            return d
    return " "


def _rows(text: str, delim: str) -> list[tuple[int, list[str]]]:
    """``(line number, fields)`` of every non-blank line."""
    out = []
    if delim == " ":
        for n, line in enumerate(text.splitlines(), start=1):
            if line.strip():
                out.append((n, line.split()))
        return out
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=delim)
    start = 1
    for fields in reader:
        if any(f.strip() for f in fields):
            out.append((start, fields))
        start = reader.line_num + 1
    return out


def _drop_trailing_empty_column(rows: list[tuple[int, list[str]]]) -> list[tuple[int, list[str]]]:
    """Drop the empty last field of every line when all lines end in a separator (an Excel habit)."""
    if all(len(f) > 1 and not f[-1].strip() for _, f in rows):
        return [(n, f[:-1]) for n, f in rows]
    return rows


def _header(fields: list[str], where: str) -> list[str]:
    """The column names; ``where`` names the file and the header's line."""
    header = [h.strip().lstrip("\ufeff").strip() for h in fields]
    empty = [k + 1 for k, h in enumerate(header) if not h]
    if empty:
        raise DataError(f"{where}: column(s) {', '.join(map(str, empty))} of the header have no name")
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise DataError(f"{where}: column name(s) {_names(dup)} appear more than once in the header")
    return header


def _cell(c: str, where: str, line: int, col: str, delim: str) -> float:
    s = c.strip()
    if not s:
        raise DataError(f"{where}, line {line}, column {col!r}: empty cell; fill it or remove the row")
    try:
        if "_" in s:
            raise ValueError
        v = float(s)
    except ValueError:
        if delim == ";" and _DECIMAL_COMMA.match(s):
            raise DataError(f"{where}, line {line}, column {col!r}: {s!r} has a decimal comma; lagrange_gen reads "
                            f"numbers with a decimal point (save the file with '.' as the decimal separator)") from None
        raise DataError(f"{where}, line {line}, column {col!r}: {s!r} is not a number") from None
    return v


def read_table(path: str | os.PathLike, *, time: str | None = "t", min_rows: int = 2,
               missing: tuple | list | frozenset | set = ()) -> Table:
    """Read and check a numeric CSV file with a header row.

    Multi-rate mode: a column named in ``missing`` may have empty cells, which mean "no sample at
    this row's time" (a channel sampled slower than ``t``) and are NaN in :attr:`Table.data`; a
    ``NaN`` written out, or a column with no sample at all, is still refused.  Every other column
    (the time and, for ``fit``, the inputs; every column of ``simulate --inputs``) must be complete.

    Parameters
    ----------
    path : str or path-like
        The file.
    time : str or None
        Name of the time column, which must exist and be strictly increasing; None for no time
        column.
    min_rows : int
        Fewest data rows accepted.

    Returns
    -------
    Table

    missing : collection of str
        Columns whose empty cells are allowed (no sample there).

    Raises
    ------
    DataError
        With the file, line and column of the first problem found.
    """
    path = str(path)
    missing = set(missing)
    where = f"CSV file {path!r}"
    text = _text(path, where)
    if not text.strip():
        raise DataError(f"{where} is empty: it needs a header row and rows of numbers")
    first = next(line for line in text.splitlines() if line.strip())
    delim = _delimiter(first)
    fast = _fast_rows(text, delim)
    if fast is not None:  # every row complete and numeric: read in numpy's parser
        (hline, hfields), data, lines = fast
        header = _header(hfields, f"{where}, line {hline}")
        gap = np.zeros(data.shape, dtype=bool)
        return _finish(path, where, header, data, lines, gap, delim, time, min_rows)
    rows = _drop_trailing_empty_column(_rows(text, delim))
    header = _header(rows[0][1], f"{where}, line {rows[0][0]}")
    if len(rows) == 1:
        raise DataError(f"{where} has a header row ({', '.join(header)}) but no data rows")
    ncol = len(header)
    data = np.empty((len(rows) - 1, ncol))
    lines = np.empty(len(rows) - 1, dtype=int)
    gap = np.zeros(data.shape, dtype=bool)
    may = [h in missing for h in header]
    for i, (n, fields) in enumerate(rows[1:]):
        if len(fields) != ncol:
            hint = ""
            if delim == "," and len(fields) > ncol and any(";" in f for f in fields):
                hint = " (are there decimal commas in a ';'-separated file?)"
            raise DataError(f"{where}, line {n}: {len(fields)} fields, but the header has {ncol} "
                            f"({', '.join(header)}){hint}")
        lines[i] = n
        for j, c in enumerate(fields):
            if may[j] and not c.strip():
                data[i, j], gap[i, j] = np.nan, True
                continue
            data[i, j] = _cell(c, where, n, header[j], delim)
    empty = [h for j, h in enumerate(header) if may[j] and gap[:, j].all()]
    if empty:
        raise DataError(f"{where}: column(s) {_names(empty)} have no sample at all (every cell is empty)")
    return _finish(path, where, header, data, lines, gap, delim, time, min_rows)


#: files with fewer data rows than this are read by the careful path only (its messages are the reference)
FAST_ROWS = 2000


def _fast_rows(text: str, delim: str):
    """``((header line, header fields), data, lines)`` when every data row is complete and numeric, else None.

    The fast path of :func:`read_table` for long files: ``numpy.loadtxt`` (its C parser) on the
    data lines.  Anything it does not read exactly as the careful path would (a blank line, an
    empty cell, a quoted or otherwise non-numeric cell, a ragged row, a trailing separator) makes it
    give up, and the careful path reads the file and says what is wrong where.
    """
    all_lines = text.splitlines()
    if len(all_lines) < FAST_ROWS:
        return None
    k0 = next(i for i, line in enumerate(all_lines) if line.strip())
    body = all_lines[k0 + 1:]
    while body and not body[-1].strip():
        body.pop()
    if not body or any(not line.strip() for line in body):
        return None
    head = all_lines[k0].split() if delim == " " else next(csv.reader([all_lines[k0]], delimiter=delim))
    try:
        data = np.loadtxt(body, delimiter=None if delim == " " else delim, ndmin=2, dtype=float, comments=None)
    except (ValueError, TypeError):
        return None
    if data.shape != (len(body), len(head)):
        return None
    return (k0 + 1, head), data, np.arange(k0 + 2, k0 + 2 + len(body))


def _finish(path: str, where: str, header: list, data: np.ndarray, lines: np.ndarray, gap: np.ndarray, delim: str,
            time: str | None, min_rows: int) -> Table:
    """The checks common to both paths of :func:`read_table`: finite values, the time column, the row count."""
    bad = ~np.isfinite(data) & ~gap
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise DataError(f"{where}, line {lines[r]}, column {header[c]!r}: NaN or infinite value "
                        f"({int(bad.sum())} such value(s) in the file); remove or fill them first")
    if time is not None:
        _check_time(header, data, lines, where, time)
    if data.shape[0] < min_rows:
        raise DataError(f"{where} has {data.shape[0]} data row(s); at least {min_rows} are needed")
    return Table(path, header, data, lines, delim)


def _check_time(header, data, lines, where: str, time: str) -> None:
    if time not in header:
        guess = close_match(time, header, cutoff=0.6) or next(
            (h for h in header if h.lower() in ("time", "t [s]", "t(s)", "time [s]", "time_s", "t_s")), None)
        hint = f"; is {guess!r} the time? rename it {time!r}" if guess else ""
        raise DataError(f"{where} has no time column {time!r} (columns: {', '.join(header)}){hint}")
    t = data[:, header.index(time)]
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0))
        what = "repeated" if dt[k] == 0 else "decreasing"
        raise DataError(f"{where}, line {lines[k + 1]}: time is {what} ({time} = {float(t[k + 1])!r} after "
                        f"{float(t[k])!r} on line {lines[k]}); {time!r} must be strictly increasing")
