"""The one finite-number check of the package: numbers, arrays and the numbers inside expressions.

Every place that takes a number from a user (a parameter default or a run-time value, a component
parameter, a matrix entry, a track generator's argument) or an expression (an energy, an element,
a load, a body's mass, a point) checks it here, so that one rule gives one message everywhere:
a NaN or an infinity is refused, naming where it is.  The command line's values come through
:func:`parse_finite` (text), the options that must be > 0 through :func:`positive`, and vectors
through :func:`finite_array`.  A NaN literal inside a sympy expression is
worse than a wrong number: ``nan * z`` and ``k + nan`` are ``nan``, so the terms around it vanish,
and with them matrix rows or whole coordinates.
"""
from __future__ import annotations

import math
import sys
from typing import Any, Sequence

import numpy as np

from lagrange_gen.common.errors import ModelError

__all__ = ["finite", "parse_finite", "positive", "finite_array", "nonfinite_in", "check_finite_expr"]



def _as_float(value: Any, where: str, error: type[Exception], what: str) -> float:
    """``float(value)``; a boolean or what does not convert is refused with ``error`` naming ``where``."""
    if isinstance(value, (bool, np.bool_)):
        raise error(f"{where}: {value!r} is a boolean, not a {what}")
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise error(f"{where}: {value!r} is not a {what}") from None

def finite(value: Any, where: str, error: type[Exception] = ModelError, *, what: str = "number") -> float:
    """``float(value)``, refusing what is not a number and NaN or infinite values.

    Parameters
    ----------
    value : object
        A number (int, float, numpy scalar, sympy number, numeric string).
    where : str
        What the value is, for the message (``"parameter 'ks'"``).
    error : exception class
        Raised on a bad value (:class:`~lagrange_gen.common.errors.ModelError` by default; the track
        generators pass their ``TrackError``, the CLI a ``DataError``).
    what : str
        The noun in "is not a <what>" and "must be a finite <what>" (the default ``number`` says
        "must be finite").

    Returns
    -------
    float

    Raises
    ------
    error
        ``"<where>: <value> is not a number"`` or ``"<where> must be finite, got nan"``.
    """
    v = _as_float(value, where, error, what)
    if not math.isfinite(v):
        raise error(f"{where} must be finite, got {v}" if what == "number" else f"{where} must be a finite {what}, got {v}")
    return v


def parse_finite(text: Any, where: str, error: type[Exception] = ModelError, *, what: str = "value") -> float:
    """A finite float from the text of a value (a command-line option, a field of a range).

    Parameters
    ----------
    text : str
        The text as given (``"1e400"`` overflows to infinity and is refused like ``"inf"``).
    where : str
        The option or argument, for the message (``"--grid 'V=0:1e400:1'"``).
    error : exception class
        Raised on a bad value (the CLI passes its ``DataError``).
    what : str
        The part of the option the text is (``"HI"``, ``"value"``).

    Raises
    ------
    error
        ``"<where>: the <what> '<text>' is not a number"`` or ``"... is not a finite number (a double
        holds at most 1.798e+308)"``.
    """
    s = str(text).strip()
    try:
        v = float(s)
    except ValueError:
        raise error(f"{where}: the {what} {s!r} is not a number") from None
    if not math.isfinite(v):
        raise error(f"{where}: the {what} {s!r} is not a finite number (a double holds at most "
                    f"{sys.float_info.max:.4g})")
    return v


def positive(value: Any, where: str, error: type[Exception] = ModelError, *, what: str = "number") -> float:
    """:func:`finite` ``value`` that is also > 0.

    Raises
    ------
    error
        ``"<where> must be a positive <what>, got <value>"`` for a value <= 0, NaN or infinite (and
        :func:`finite`'s message for what is not a number).
    """
    v = _as_float(value, where, error, what)
    if not (math.isfinite(v) and v > 0):
        raise error(f"{where} must be a positive {what}, got {v:g}")
    return v


def finite_array(values: Any, where: str, error: type[Exception] = ModelError,
                 names: Sequence[str] | None = None) -> np.ndarray:
    """``values`` as a float array, refusing non-numbers and non-finite entries.

    The message names the first bad entry by its index, or, given the entries' ``names`` (a 1-D
    vector), every bad entry by its name (``"<where>: ks, ms are not finite"``).
    """
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise error(f"{where} must be an array of real numbers") from None
    bad = np.flatnonzero(~np.isfinite(arr.reshape(-1)))
    if bad.size and names is not None and arr.ndim == 1 and len(names) == arr.size:
        listed = ", ".join(str(names[i]) for i in bad)
        raise error(f"{where}: {listed} {'is' if bad.size == 1 else 'are'} not finite "
                    f"({', '.join(repr(float(arr[i])) for i in bad[:5])})")
    if bad.size:
        i = int(bad[0])
        at = np.unravel_index(i, arr.shape) if arr.ndim > 1 else (i,)
        idx = ", ".join(map(str, at)) if arr.ndim else ""
        raise error(f"{where} must be finite; {where}[{idx}] = {float(arr.reshape(-1)[i])!r}" if arr.ndim
                    else f"{where} must be finite, got {float(arr)!r}")
    return arr


def _beyond_double(a) -> bool:
    """True for a sympy number that is not finite, or too large for a double (``1e308 * 10``)."""
    if a.is_finite is not True:
        return True
    try:
        return not math.isfinite(float(a))
    except (OverflowError, TypeError, ValueError):
        return True


def nonfinite_in(expr) -> list:
    """The NaN and infinite numbers (``nan``, ``oo``, ``-oo``, ``zoo``) inside a sympy expression, and
    the numbers beyond the range of a double (sympy keeps ``1e308 * 10`` as a finite Float; the
    generated code would compute ``inf``).

    sympy is imported here, not with the module: the command line's light paths (a cached build)
    check their numbers without it.
    """
    import sympy as sp

    if isinstance(expr, sp.Number) or expr in (sp.nan, sp.oo, sp.S.NegativeInfinity, sp.zoo):
        atoms = {expr}
    else:
        atoms = expr.atoms(sp.Number, type(sp.zoo))
    return sorted((a for a in atoms if _beyond_double(a)), key=str)


def check_finite_expr(expr, where: str, error: type[Exception] = ModelError):
    """Refuse a sympy expression that holds a NaN or an infinite number; return it unchanged.

    A NaN absorbs what it multiplies or is added to (``nan*z'**2 + m*y'**2`` is ``nan``), so the
    message says that the whole expression is lost rather than naming a term.
    """
    bad = nonfinite_in(expr)
    if bad:
        import sympy as sp

        whole = (" (a NaN absorbs every term it multiplies or is added to: the whole expression is lost)"
                 if expr is sp.nan else "")
        huge = " (beyond the largest double, 1.8e308)" if any(a.is_finite for a in bad) else ""
        raise error(f"{where} holds the non-finite number {', '.join(map(str, bad))}{whole}{huge}; give a finite value")
    return expr
