"""Unit strings to SI factors.

Unit strings are those of :mod:`sympy.physics.units` (``"N/mm"``,
``"kN*s/m"``, ``"kg*m**2"``, ``"mm"``, ``"deg"``), with SI prefixes accepted
on any unit (``kN``, ``MN``, ``mrad``).  Angles are dimensionless in SI:
``deg`` converts to ``pi/180`` (radians).
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import warnings
import re
from pathlib import Path

import sympy as sp

from lagrange_gen.common.errors import ModelError
from lagrange_gen.common.safe_write import write_atomic

_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z_0-9]*")

#: Version of the stored unit records (bump when the record layout changes; 2: records carry a check).
_STORE_FORMAT = 2


@functools.cache
def _u():
    """:mod:`sympy.physics.units`, imported on the first unit that is not in the store (~0.5 s)."""
    from sympy.physics import units
    return units


def _unit_namespace(names: set[str]) -> dict[str, sp.Expr]:
    """Map every identifier in a unit string to a sympy quantity or prefixed quantity."""
    u = _u()
    from sympy.physics.units.prefixes import PREFIXES
    ns: dict[str, sp.Expr] = {}
    for name in names:
        obj = getattr(u, name, None)
        if isinstance(obj, (u.Quantity,)) or (isinstance(obj, sp.Expr) and obj.free_symbols == set() and obj != 0):
            ns[name] = obj
            continue
        found = None
        for pre in sorted(PREFIXES, key=len, reverse=True):
            if name.startswith(pre) and len(name) > len(pre):
                base = getattr(u, name[len(pre):], None)
                if isinstance(base, u.Quantity):
                    found = PREFIXES[pre].scale_factor * base
                    break
        if found is None:
            raise ModelError(
                f"unknown unit {name!r}: use a unit of sympy.physics.units "
                f"(e.g. 'N/mm', 'kN*s/m', 'kg*m**2', 'mm', 'deg'), optionally with an SI prefix"
            )
        ns[name] = found
    return ns


def _parse(unit: str) -> dict:
    """The record of a (syntactically checked) unit string, computed with sympy.physics.units.

    ``{"factor": SI factor, "powers": [[base unit, exponent], ...], "dimension": {base dimension:
    exponent}}``; exponents are rationals written as strings, angles count as dimensionless.
    """
    u = _u()
    from sympy.physics.units.systems.si import dimsys_SI
    base = [u.kilogram, u.meter, u.second, u.ampere, u.kelvin, u.mole, u.candela]
    ns = _unit_namespace(set(_NAME_RE.findall(unit)))
    try:
        expr = sp.sympify(unit, locals=ns)
    except (sp.SympifyError, SyntaxError, TypeError) as exc:
        raise ModelError(f"cannot parse unit {unit!r}: {exc}") from None
    raw = expr
    expr = expr.subs({u.radian: 1, u.degree: sp.pi / 180})
    with_units = u.convert_to(expr, base).subs({u.radian: 1})
    # dimensionless quantities (percent, permille, ...) stay symbolic in convert_to: use their scale
    with_units = with_units.subs({q: u.si.SI.get_quantity_scale_factor(q) for q in with_units.atoms(u.Quantity)
                                  if dimsys_SI.is_dimensionless(u.si.SI.get_quantity_dimension(q))})
    powers = [[str(b), str(sp.sympify(with_units).as_powers_dict().get(b, 0))] for b in base if with_units.has(b)]
    si = with_units.subs({b: 1 for b in base})
    try:
        factor = float(si)
    except TypeError:
        raise ModelError(f"unit {unit!r} does not reduce to an SI factor (got {si})") from None
    deps = dimsys_SI.get_dimensional_dependencies(u.si.SI.get_dimensional_expr(raw))
    dimension = {str(getattr(k, "name", k)): str(sp.nsimplify(e)) for k, e in deps.items() if e != 0}
    return {"factor": factor, "powers": sorted(powers), "dimension": dimension}


@functools.cache
def _source_hash() -> str | None:
    """A hash of this module's source (None if it cannot be read)."""
    try:
        return hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]
    except OSError:
        return None


def _store_path() -> Path | None:
    """The file that keeps parsed unit records between runs, or None if there is no cache folder.

    ``units/`` below the cache root (:func:`lagrange_gen.common.cache.cache_root`),
    read at each call (a changed setting takes effect); the file name holds the sympy version and
    a hash of this module's source, so a record is never read by code that would compute it
    differently.
    """
    from lagrange_gen.common.cache import cache_dir

    src = _source_hash()
    folder = cache_dir("units", create=False)
    if folder is None or src is None:  # no home folder, or no source to hash: no store
        return None
    return folder / f"units-{_STORE_FORMAT}-sympy{sp.__version__}-{src}.json"


_STORES: dict = {}
"""Store file (or None) -> its records, read once per process and file."""


def _stored() -> dict:
    """The records kept by earlier runs in the current store (empty if none or unreadable)."""
    path = _store_path()
    data = _STORES.get(path)
    if data is None:
        try:
            data = json.loads(path.read_text()) if path is not None else {}
        except (OSError, ValueError):
            data = {}
        _STORES[path] = data = data if isinstance(data, dict) else {}
    return data


def _check(unit: str, record: dict) -> str:
    """The integrity check of a stored record: a hash of the unit string and its parsed values."""
    body = json.dumps([unit, repr(record["factor"]), record["powers"], record["dimension"]], sort_keys=True)
    return hashlib.sha256(body.encode()).hexdigest()[:20]


def _keep(unit: str, record: dict) -> None:
    """Add a record (with its check) to the store (atomic replace; a store that cannot be written is skipped)."""
    path = _store_path()
    _stored()[unit] = {**record, "check": _check(unit, record)}
    if path is None:
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps(_stored(), sort_keys=True)
        write_atomic(path, lambda tmp: tmp.write_text(text))  # the guard of every file written
    except OSError:
        pass


def _damage(unit: str, record) -> str | None:
    """Why a stored record cannot be used (None: it is intact).

    A record must have the layout :func:`_parse` writes, a finite non-zero factor, and the check
    :func:`_check` wrote with it: an edited digit (``16016`` for ``16000`` in every kN/m) or a
    NaN is caught here, and the unit is parsed again instead.
    """
    try:
        factor = record["factor"]
        if not (isinstance(factor, float) and all(len(p) == 2 for p in record["powers"])
                and isinstance(record["dimension"], dict)):
            return "its layout is not the one lagrange_gen writes"
        if not math.isfinite(factor) or factor == 0.0:
            return f"its SI factor is {factor}"
        if record.get("check") != _check(unit, record):
            return "it does not match its integrity check (edited or damaged)"
    except (KeyError, TypeError, AttributeError):
        return "its layout is not the one lagrange_gen writes"
    return None


@functools.lru_cache(maxsize=256)
def _record(unit: str) -> dict:
    """The checked record of a unit string: from the store when an earlier run parsed it, else parsed."""
    if not isinstance(unit, str) or not unit.strip():
        raise ModelError(f"a unit must be a non-empty string, got {unit!r}")
    if "//" in unit or any(ch in unit for ch in "=<>!&|%@"):
        raise ModelError(f"cannot parse unit {unit!r}: write units as in 'N/mm', 'kN*s/m', 'kg*m**2'")
    record = _stored().get(unit)
    why = None if record is None else _damage(unit, record)
    if record is None or why is not None:
        if why is not None:
            warnings.warn(f"the unit store {_store_path()} held a bad record for {unit!r} ({why}); it was not "
                          f"used: the unit is parsed again and the record rewritten", stacklevel=3)
        record = _parse(unit)
        if not math.isfinite(record["factor"]) or record["factor"] == 0.0:
            raise ModelError(f"unit {unit!r} has the SI factor {record['factor']}: not a usable unit")
        _keep(unit, record)
    return {k: v for k, v in record.items() if k != "check"}


@functools.lru_cache(maxsize=256)
def _in_base_units(unit: str) -> tuple[float, tuple[tuple[str, sp.Expr], ...]]:
    """``(factor, ((base unit, exponent), ...))`` of a unit string; angles count as dimensionless."""
    record = _record(unit)
    return record["factor"], tuple((b, sp.Rational(e)) for b, e in record["powers"])


def dimension(unit: str) -> dict[str, sp.Rational]:
    """The SI dimension of a unit string as ``{base dimension name: exponent}`` (angles dimensionless)."""
    return {k: sp.Rational(e) for k, e in _record(unit)["dimension"].items()}


def si_factor(unit: str) -> float:
    """Return the factor that converts a value in ``unit`` to SI.

    Parameters
    ----------
    unit : str
        A unit expression such as ``"N/mm"``; ``value_SI = value * si_factor(unit)``.

    Returns
    -------
    float
        The conversion factor.

    Raises
    ------
    ModelError
        If the string does not parse or names an unknown unit.
    """
    return _in_base_units(unit)[0]


def same_dimension(unit_a: str, unit_b: str) -> bool:
    """True when two unit strings measure the same quantity (angles are dimensionless)."""
    return _in_base_units(unit_a)[1] == _in_base_units(unit_b)[1]


def _forget() -> None:
    """Drop this process's memos (the stores as read, the parsed records), as a new process starts."""
    _STORES.clear()
    _record.cache_clear()
    _in_base_units.cache_clear()
