"""Measured records: CSV loading and validation against a model.

A record is a CSV file with a header row: ``t`` (seconds, strictly increasing),
one column per model input (all of them) and one column per measured output
(a non-empty subset of the model's outputs).  Channels sampled at different rates leave empty
cells where a channel has no sample (multi-rate: inputs and outputs alike).  Other columns are ignored and
reported (:attr:`Record.ignored`, and a log line), except one that looks like a misspelled input or
output name, which is refused unless asked to be ignored.  The file is read by the one CSV reader,
:func:`lagrange_gen.common.csvio.read_table`.  Every problem raises :class:`~lagrange_gen.common.errors.DataError` with a
message naming the file, the column and, where it helps, the row.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from lagrange_gen.common.csvio import close_match, read_table, require_inputs
from lagrange_gen.common.errors import DataError

__all__ = ["Record", "check_against"]


@dataclass
class Record:
    """One measured record (a trial).

    Attributes
    ----------
    path : str
        Where it came from.
    t : ndarray
        Sample times (s).
    inputs : dict
        ``{input name: samples}``.
    measured : dict
        ``{output name: samples}``.
    ignored : list of str
        Columns that are neither ``t``, an input nor an output.
    """

    path: str
    t: np.ndarray
    inputs: dict
    measured: dict
    ignored: list = field(default_factory=list)

    @property
    def channels(self) -> list[str]:
        """Measured output names, in file order."""
        return list(self.measured)


def _unknown_columns(path: str, header: list[str], input_names: list[str], output_names: list[str],
                     ignore_unknown: bool) -> list[str]:
    """Columns that are neither ``t``, an input nor an output; refuse those that look misspelled."""
    known = ["t"] + list(input_names) + list(output_names)
    extra = [h for h in header if h not in known]
    if ignore_unknown:
        return extra
    missing = [n for n in known if n not in header]
    typos = [(h, m) for h in extra if (m := close_match(h, missing)) is not None]
    if typos:
        said = ", ".join(f"{h!r} (did you mean {m!r}?)" for h, m in typos)
        raise DataError(
            f"CSV file {path!r}: column(s) {said} are not named like a model input or output; rename them, "
            f"or pass --ignore-columns (ignore_unknown=True in Python) to leave them out "
            f"(the model's inputs: {', '.join(input_names) or 'none'}; outputs: {', '.join(output_names) or 'none'})")
    return extra


def check_against(path: str | os.PathLike, input_names: list[str], output_names: list[str],
                  min_samples: int = 10, *, ignore_unknown: bool = False, log=None) -> Record:
    """Load ``path`` (with :func:`lagrange_gen.common.csvio.read_table`) and validate it for a model.

    Multi-rate records: any input or output column may have empty cells (NaN in the record: no
    sample at that time).  An output is compared at its own samples only; an input is
    reconstructed from its own samples (:class:`~lagrange_gen.identify.sim.TrialInputs`).

    Parameters
    ----------
    path : str or path-like
        The CSV record.
    input_names, output_names : list of str
        The model's inputs (every one must have a column) and outputs (at least one must).
    min_samples : int
        Fewest samples accepted.
    ignore_unknown : bool
        Leave out, with a note, a column that looks like a misspelled input or output
        (``acc_Body`` for ``acc_body``) instead of refusing the file.
    log : callable, optional
        Receives a line naming the ignored columns, if any.

    Raises
    ------
    DataError
        Unreadable file, no ``t`` column, missing input column, no measured output, a column
        that looks like a misspelled output, NaN or infinite values, non-increasing or repeated
        time, too few samples, a constant channel.
    """
    path = str(path)
    # multi-rate records: a channel (input or output) may have empty cells (no sample at that time); an
    # input is reconstructed from its own samples, as its intersample mode says (identify.sim.TrialInputs)
    tab = read_table(path, time="t", min_rows=1, missing=set(output_names) | set(input_names))
    header = tab.header
    require_inputs(tab, input_names)
    ignored = _unknown_columns(path, header, input_names, output_names, ignore_unknown)
    outs = [h for h in header if h in output_names]
    if not outs:
        raise DataError(
            f"CSV file {path!r} has no measured output channel: at least one column must be named like a "
            f"model output ({', '.join(output_names) or 'the model declares none'})"
        )
    if tab.rows < min_samples:
        raise DataError(f"CSV file {path!r} has {tab.rows} samples; at least {min_samples} are needed")
    inputs = {n: tab.column(n) for n in input_names}
    few = [f"{n!r} ({int(np.isfinite(y).sum())})" for n, y in inputs.items() if np.isfinite(y).sum() < 2]
    if few:
        raise DataError(f"CSV file {path!r}: input column(s) {', '.join(few)} have fewer than 2 samples; an input "
                        f"sampled slower than t (empty cells between) needs at least 2 to be reconstructed")
    measured = {n: tab.column(n) for n in outs}
    flat = [n for n, y in measured.items() if _constant(y)]
    if flat:
        raise DataError(f"CSV file {path!r}: measured channel(s) {', '.join(flat)} are constant; "
                        f"NRMSE is undefined for a channel without variation")
    if ignored and log is not None:
        log(f"{path}: ignored column(s) {', '.join(ignored)} (neither t, a model input nor a model output)")
    return Record(path, tab.column("t"), inputs, measured, ignored)


def _constant(y: np.ndarray) -> bool:
    """True when the samples of ``y`` (NaN: no sample) do not vary; no overflow on huge values."""
    y = y[~np.isnan(y)]
    return y.size == 0 or bool(np.max(y) == np.min(y))
