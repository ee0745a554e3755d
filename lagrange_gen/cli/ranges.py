"""One parser for the numbers, counts, ranges and unit-suffixed values of the command line.

Used by ``modes --sweep``, ``sweep --grid/--seeds`` and ``critical-speed --grid/--range``, so that
every option refuses the same bad values with a one-line message that names it:

* a number must be finite (``1e400`` overflows to inf and is refused);
* a range ``LO:HI:STEP`` (``HI`` included when on the step) needs ``LO <= HI`` and a step that
  is a normal float (not denormal, as ``1e-320``) and larger than the spacing of doubles at
  ``HI`` (else the values would repeat); the number of values ``(HI - LO) / STEP + 1`` is computed
  without overflow and capped at :data:`MAX_POINTS`;
* a count is an integer ``1 <= n <= MAX_POINTS`` (``99999999999999999999999`` is refused before
  anything is allocated);
* ``@UNIT`` converts to SI; the unit must measure the same quantity as the parameter's declared
  unit (``V=60:120:30@kN`` is refused for a speed, ``ks=10:20:10@km/h`` for a stiffness).

:data:`MAX_POINTS` (100 000) also caps the product of a sweep's grid axes and seeds
(:data:`lagrange_gen.sweeps.sweep.MAX_CASES`).
"""
from __future__ import annotations

import math
import re
import sys
from typing import Mapping

import numpy as np

from lagrange_gen.common.errors import DataError
from lagrange_gen.common.numbers import finite, parse_finite

__all__ = ["MAX_POINTS", "parse_number", "parse_count", "range_values", "parse_values", "unit_factor",
           "parse_axis"]

#: Most values of one range or count (and most cases of one sweep).
MAX_POINTS = 100_000
_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_NAME = r"[A-Za-z_][A-Za-z_0-9]*"


def parse_number(text: str, option: str, what: str = "value") -> float:
    """A finite float from ``text``; a :class:`DataError` naming ``option`` otherwise
    (:func:`lagrange_gen.common.numbers.parse_finite`)."""
    return parse_finite(text, option, DataError, what=what)


def parse_count(value, option: str, low: int = 1, high: int = MAX_POINTS) -> int:
    """An integer count ``low <= n <= high`` from a string or int; a message naming ``option`` otherwise."""
    if isinstance(value, (bool, np.bool_)):
        raise DataError(f"{option}: give a whole number, got {value!r}")
    if isinstance(value, (int, np.integer)):
        n = int(value)
    else:
        s = str(value).strip()
        if not re.fullmatch(r"[-+]?\d+", s):
            raise DataError(f"{option}: {s!r} is not a whole number")
        if len(s.lstrip("+-")) > 12:  # checked before int(): no huge integers built
            raise DataError(f"{option}: {s} is more than {high}")
        n = int(s)
    if n < low:
        raise DataError(f"{option}: {n} is less than {low}")
    if n > high:
        raise DataError(f"{option}: {n} is more than {high}")
    return n


def range_values(lo: float, hi: float, step: float, option: str, spec: str = "",
                 max_points: int = MAX_POINTS) -> np.ndarray:
    """``lo, lo + step, ...`` up to ``hi`` (included when on the step), checked as the module says."""
    what = f"{option} {spec!r}" if spec else option
    for v, n in ((lo, "LO"), (hi, "HI"), (step, "STEP")):
        finite(v, f"{what}: {n}", DataError)
    if not step > 0:
        raise DataError(f"{what}: STEP must be positive, got {step:g}")
    if hi < lo:
        raise DataError(f"{what}: need LO <= HI, got {lo:g} > {hi:g}")
    if step < sys.float_info.min:
        raise DataError(f"{what}: STEP {step:g} is a denormal number (below {sys.float_info.min:.3g}): give a "
                        f"larger step")
    scale = max(abs(lo), abs(hi))
    if scale > 0 and step < 4 * np.spacing(scale):
        raise DataError(f"{what}: STEP {step:g} is below the resolution of doubles at {scale:g} "
                        f"({np.spacing(scale):.3g}): the values would repeat; give a larger step")
    with np.errstate(over="ignore"):
        ratio = (hi - lo) / step
    if not math.isfinite(ratio) or ratio + 1 > max_points:
        count = "more than 1e308" if not math.isfinite(ratio) else f"{math.floor(ratio) + 1:.6g}"
        raise DataError(f"{what} has {count} values, more than {max_points}: give a larger STEP or a smaller range")
    k = int(math.floor(ratio * (1 + 1e-12) + 1e-9))
    return lo + step * np.arange(k + 1)


def parse_values(spec: str, option: str, text: str | None = None) -> list[float]:
    """``LO:HI:STEP`` or ``a,b,c`` (finite numbers) to a list of floats."""
    text = spec if text is None else text
    spec = spec.strip()
    parts = spec.split(":")
    if len(parts) == 3:
        lo, hi, step = (parse_number(p, f"{option} {text!r}", n) for p, n in zip(parts, ("LO", "HI", "STEP")))
        return range_values(lo, hi, step, option, text).tolist()
    if ":" in spec or not spec:
        raise DataError(f"{option} {text!r}: write LO:HI:STEP or a,b,c")
    vals = [parse_number(p, f"{option} {text!r}") for p in spec.split(",")]
    if len(vals) > MAX_POINTS:
        raise DataError(f"{option} {text!r} has {len(vals)} values, more than {MAX_POINTS}")
    if len(set(vals)) != len(vals):
        raise DataError(f"{option} {text!r} holds a value more than once")
    return vals


def unit_factor(unit: str, option: str, text: str, name: str, param_unit: str | None = None,
                quantity: str | None = None) -> float:
    """The SI factor of ``unit``, refused unless it measures what ``param_unit`` (or ``quantity``) does.

    ``quantity`` is a unit of the expected quantity (``"m/s"`` for the running speed) when the
    parameter has no declared unit.
    """
    from lagrange_gen.definition.units import same_dimension, si_factor

    try:
        factor = si_factor(unit)
    except Exception as exc:  # noqa: BLE001 - a bad unit is the user's
        raise DataError(f"{option} {text!r}: unknown unit {unit!r} ({' '.join(str(exc).split())})") from None
    ref = param_unit or quantity
    if ref is not None:
        try:
            same = same_dimension(unit, ref)
        except Exception:  # noqa: BLE001 - the model's own unit was checked when it loaded
            same = True
        if not same:
            whose = f"the unit of {name!r}, {ref!r}" if param_unit else f"a {quantity!r}"
            raise DataError(f"{option} {text!r}: the unit {unit!r} does not measure the same quantity as {whose}: "
                            f"give a unit of that quantity")
    return factor


def parse_axis(text: str, option: str, units: Mapping[str, str | None] | None = None,
               quantities: Mapping[str, str] | None = None) -> tuple[str, list[float]]:
    """``NAME=LO:HI:STEP``, ``NAME=a,b,c``, optionally ``@UNIT``, to ``(name, SI values)``.

    ``units`` maps parameter names to their declared units (None: no unit declared); ``quantities``
    maps other names (the running speed) to a unit of their quantity; ``@UNIT`` must fit either.
    """
    if "=" not in text:
        raise DataError(f"{option} {text!r}: write NAME=LO:HI:STEP or NAME=a,b,c (optionally @UNIT, e.g. "
                        f"V=60:150:10@km/h)")
    name, spec = (s.strip() for s in text.split("=", 1))
    if not re.fullmatch(_NAME, name):
        raise DataError(f"{option} {text!r}: {name!r} is not a parameter name")
    factor = 1.0
    if "@" in spec:
        spec, unit = (s.strip() for s in spec.split("@", 1))
        factor = unit_factor(unit, option, text, name, (units or {}).get(name),
                             (quantities or {}).get(name) if not (units or {}).get(name) else None)
    vals = parse_values(spec, option, text)
    with np.errstate(over="ignore"):
        out = [v * factor for v in vals]
    if not all(math.isfinite(v) for v in out):
        raise DataError(f"{option} {text!r}: a value overflows in SI")
    return name, out
