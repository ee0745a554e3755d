"""The one parameter-vector builder: defaults overridden by named values, or a full vector.

:meth:`lagrange_gen.derivation.eom.EOM.parameter_vector` and :meth:`lagrange_gen.builder.system.System.param_vector`
are thin calls into :func:`parameter_vector`, so both accept the same spellings and refuse the
same mistakes with the same messages.

Run-time values are held to the rules of the defaults (:class:`ParameterRules`, built once per
EOM by :func:`rules_of`): finite, inside the declared bounds, and > 0 where the model needs a
positive value: a mass or inertia (a parameter that a diagonal entry of the mass matrix at
``q = 0`` holds linearly, with a positive default) and a component quantity declared > 0 but
given as a parameter (``PolachCreep(Q=Q_w)``, :meth:`lagrange_gen.components.ForceLaw.requirements`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from lagrange_gen.common.errors import ModelError
from lagrange_gen.common.numbers import finite, finite_array
from lagrange_gen.definition.units import same_dimension, si_factor

__all__ = ["parameter_vector", "ParameterRules", "rules_of", "law_requirements", "time_limit_exceeded", "si_bounds",
           "warn_negative_damping"]


def _key(k: Any) -> str:
    """The parameter name of a dict key (a name or a parameter Symbol)."""
    return k if isinstance(k, str) else getattr(k, "name", str(k))


@dataclass
class ParameterRules:
    """What a run-time parameter value must satisfy, as the defaults do.

    Attributes
    ----------
    bounds : dict
        ``{name: (low, high)}``: the declared bounds (SI, closed; +-inf for a missing side).
    positive : dict
        ``{name: (why, strict)}``: parameters that must be > 0 (``strict``) or >= 0 (a mass or
        inertia, a component quantity).
    expressions : list
        ``(expression, why, strict)``: parameter expressions that must be > 0 or >= 0 (a
        component quantity given as an expression of several parameters).
    """

    bounds: dict = field(default_factory=dict)
    positive: dict = field(default_factory=dict)
    expressions: list = field(default_factory=list)

    def check(self, names: Sequence[str], p: np.ndarray, defaults: np.ndarray, model: str) -> None:
        """Raise :class:`ModelError` naming the first value (differing from its default) that breaks a rule."""
        changed = np.flatnonzero(p != defaults)
        if changed.size == 0:
            return
        for i in changed.tolist():
            name, v = names[i], float(p[i])
            lo, hi = self.bounds.get(name, (-np.inf, np.inf))
            if not lo <= v <= hi:
                raise ModelError(f"parameter {name!r} = {v:g} lies outside its declared bounds ({lo:g}, {hi:g}) (SI) "
                                 f"of model {model!r}; the defaults and every run-time value must lie within them")
            why, strict = self.positive.get(name, (None, True))
            if why is not None and not (v > 0 if strict else v >= 0):
                raise ModelError(f"parameter {name!r} = {v:g} must be {'>' if strict else '>='} 0: it is {why} "
                                 f"(default {float(defaults[i]):g}), as the defaults are checked")
        if self.expressions:
            import sympy as sp

            moved = {names[i] for i in changed.tolist()}
            values = {sp.Symbol(n): float(x) for n, x in zip(names, p)}
            for expr, why, strict in self.expressions:
                if {s.name for s in expr.free_symbols} & moved:
                    val = expr.xreplace(values)
                    if val.is_number and not (float(val) > 0 if strict else float(val) >= 0):
                        raise ModelError(f"{why} ({expr}) must be {'>' if strict else '>='} 0, got {float(val):g} "
                                         f"with the run-time parameters of model {model!r}")


def rules_of(eom) -> ParameterRules:
    """The :class:`ParameterRules` of an EOM (built on first use, kept in its cache)."""
    cache = getattr(eom, "_cache", None)
    hit = cache.get("parameter_rules") if cache is not None else None
    if hit is not None:
        return hit
    rules = ParameterRules()
    for name, info in (getattr(eom, "parameter_info", None) or {}).items():
        if info.bounds is not None:
            rules.bounds[name] = tuple(info.bounds)
    rules.positive.update(_mass_parameters(eom))
    for expr, why, strict in getattr(getattr(eom, "model", None), "requirements", ()):
        if expr.is_Symbol:
            old = rules.positive.get(expr.name)
            if old is None or (strict and not old[1]):
                rules.positive[expr.name] = (why, strict)
        else:
            rules.expressions.append((expr, why, strict))
    if cache is not None:
        cache["parameter_rules"] = rules
    return rules


def _mass_parameters(eom) -> dict[str, tuple[str, bool]]:
    """Parameters that a diagonal entry of ``M`` at ``q = 0`` holds linearly, with a positive default.

    ``m`` in ``m l**2`` or ``I + m h**2`` is a mass or inertia; ``l`` and ``h`` (squared) are not.
    """
    import sympy as sp

    mass = getattr(eom, "mass", None)
    if mass is None or not hasattr(eom, "qs"):
        return {}
    zero = {s: 0 for s in eom.qs}
    defaults = {p: float(v) for p, v in eom.defaults.items()}
    out: dict[str, tuple[str, bool]] = {}
    coords = [c.func.__name__ for c in eom.q]
    for i in range(mass.shape[0]):
        e = mass[i, i]
        if e == 0:
            continue
        e = e.xreplace(zero)
        for p in sorted(e.free_symbols & set(defaults), key=str):
            if p.name in out or not defaults[p] > 0:
                continue
            try:
                poly = sp.Poly(sp.expand(e), p)
            except sp.PolynomialError:
                continue
            if poly.degree() != 1:
                continue
            coef = poly.coeff_monomial(p).xreplace({k: sp.Float(v) for k, v in defaults.items()})
            if coef.is_number and float(coef) > 0:
                out[p.name] = (f"a mass or inertia (of coordinate {coords[i]} in the mass matrix)", True)
    return out


def law_requirements(element: str, law_obj: Any, law: Any, defaults: Mapping) -> list[tuple[Any, str, bool]]:
    """The sign requirements of an element's force law, checked at the model's defaults.

    ``law_obj.requirements()`` (:meth:`lagrange_gen.components.ForceLaw.requirements`) names the
    quantities the law needs positive but that were given as parameter expressions.  One whose
    zero makes the law singular (``Q`` and ``V`` of Polach's law divide) must be > 0; one whose
    zero only switches the force off (a contact stiffness) must be >= 0, as a model may disable
    a contact with a zero default.

    Returns
    -------
    list of (expression, why, strict)

    Raises
    ------
    ModelError
        When a requirement fails at ``defaults`` (``{Symbol: sympy Float}``).
    """
    import sympy as sp

    from lagrange_gen.common.numbers import nonfinite_in

    reqs = law_obj.requirements() if callable(getattr(law_obj, "requirements", None)) else ()
    out = []
    for what, expr in reqs:
        why = f"the {what} of element {element!r}"
        try:
            strict = bool(nonfinite_in(sp.sympify(law).subs(expr, 0)))
        except (TypeError, ValueError, ZeroDivisionError):
            strict = True
        val = expr.xreplace(dict(defaults))
        if val.is_number and not (float(val) > 0 if strict else float(val) >= 0):
            raise ModelError(f"{why} ({expr}) must be {'>' if strict else '>='} 0, got {float(val):g} at the "
                             f"parameter defaults")
        out.append((expr, why, strict))
    return out


def time_limit_exceeded(eom, names: Sequence[str], p: np.ndarray, t_end: float) -> str | None:
    """Why a run to ``t_end`` is not allowed (None: it is), from the model's ``time_limits``.

    A :class:`~lagrange_gen.track.contact.MovingContact` registers the time its wheel reaches the
    rail's end, ``(L - x0) / V``; a run past it would keep the contact force acting beyond the
    rail, where the mode shapes mean nothing.
    """
    limits = getattr(getattr(eom, "model", None), "time_limits", ())
    if not limits:
        return None
    import sympy as sp

    values = {sp.Symbol(n): sp.Float(float(x)) for n, x in zip(names, p)}
    for expr, what in limits:
        val = sp.sympify(expr).xreplace(values)
        if not val.is_number or val.has(sp.zoo, sp.oo, sp.nan) or val.is_extended_real is False:
            continue
        if float(t_end) > float(val) * (1 + 1e-12):
            return (f"{what} at t = {float(val):.4g} s, but the run lasts until t = {float(t_end):.4g} s "
                    f"(at the run's parameters): lengthen the rail, start the contact earlier on it, or shorten the run")
    return None
def _hidden(name: str) -> bool:
    """A mode parameter appended by :func:`lagrange_gen.derivation.nonsmooth.freeze_relations` (not the user's)."""
    return name.startswith(("lg_mode_", "lg_stick_"))


def parameter_vector(names: Sequence[str], defaults: Sequence[float] | np.ndarray, params: Any = None,
                     model: str = "the model", rules: ParameterRules | None = None) -> np.ndarray:
    """The parameter vector ordered as ``names``: ``defaults`` overridden by ``params``.

    Parameters
    ----------
    names : sequence of str
        Parameter names, in vector order.
    defaults : sequence of float
        Default values, in the same order.
    params : mapping, array or None
        ``{name or parameter Symbol: value}`` (the others keep their defaults), or a full vector
        of ``len(names)`` values; None gives the defaults.
    model : str
        Model name, for the messages.
    rules : ParameterRules, optional
        The rules of the defaults (:func:`rules_of`); values that differ from the defaults are
        checked against them.

    Returns
    -------
    ndarray
        A fresh float vector.

    Raises
    ------
    ModelError
        On an unknown name, a value that is not a number or not finite, or a vector of the
        wrong length.
    """
    names = tuple(names)
    base = np.array(defaults, dtype=float).reshape(-1)
    if params is None:
        return base
    if not isinstance(params, Mapping):
        try:
            p = np.asarray(params, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ModelError(f"params must be {{name: value}} or a vector of {len(names)} numbers "
                             f"({', '.join(names)}), got {params!r}") from None
        hidden = [i for i, n in enumerate(names) if _hidden(n)]
        if hidden and p.size == len(names) - len(hidden) and hidden == list(range(p.size, len(names))):
            # the user's parameters only: the trailing mode parameters of the switching relations
            # (lagrange_gen.derivation.nonsmooth: lg_mode_*, lg_stick_*) keep their defaults
            p = np.concatenate([p, base[p.size:]])
        if p.size != len(names):
            raise ModelError(f"a parameter vector for {model!r} needs {len(names)} values, got {p.size}")
        finite_array(p, "parameter vector", names=names)
        if rules is not None:
            rules.check(names, p, base, model)
        return p.copy()
    index = {n: i for i, n in enumerate(names)}
    for k, v in params.items():
        key = _key(k)
        i = index.get(key)
        if i is None:
            raise ModelError(f"unknown parameter {key!r} for model {model!r}; parameters: {', '.join(names) or 'none'}")
        base[i] = finite(v, f"parameter {key!r}: value")
    if rules is not None:
        rules.check(names, base, np.array(defaults, dtype=float).reshape(-1), model)
    return base


def si_bounds(name: str, bounds, unit: str | None, factor: float, value: float) -> tuple[float, float]:
    """Bounds in SI: plain numbers are in the parameter's unit, ``(number, unit)`` pairs in their own."""
    shape = "two bounds (low, high), each a number in the unit of the value or a pair (number, unit)"
    if isinstance(bounds, (str, bytes)) or not hasattr(bounds, "__len__") or len(bounds) != 2:
        raise ModelError(f"parameter {name!r}: bounds must be two numbers (low, high), got {bounds!r}; give {shape}")
    out = []
    for side, b in zip(("low", "high"), bounds):
        if isinstance(b, tuple):
            if len(b) != 2 or not isinstance(b[1], str):
                raise ModelError(f"parameter {name!r}: {side} bound {b!r} is not a pair (number, unit); give {shape}")
            num, bunit = b
            try:
                bfactor = si_factor(bunit)
            except ModelError as exc:
                raise ModelError(f"parameter {name!r}, {side} bound: {exc}") from None
            if unit is not None and not same_dimension(unit, bunit):
                raise ModelError(
                    f"parameter {name!r}: the {side} bound's unit {bunit!r} is not a unit of the same "
                    f"quantity as the value's unit {unit!r}"
                )
        else:
            num, bfactor = b, factor
        try:
            x = float(num) * bfactor
        except (TypeError, ValueError):
            raise ModelError(f"parameter {name!r}: bounds must be two numbers (low, high), got {bounds!r}; give {shape}") from None
        if math.isnan(x):
            raise ModelError(f"parameter {name!r}: the {side} bound is NaN")
        out.append(x)
    lo, hi = out
    if not lo < hi:
        raise ModelError(f"parameter {name!r}: bounds ({lo:g}, {hi:g}) in SI are inverted or empty; give (low, high) with low < high")
    if not lo <= value <= hi:
        raise ModelError(
            f"parameter {name!r}: default {value:g} (SI) lies outside its bounds ({lo:g}, {hi:g}) (SI)"
            + (f"; bounds given as plain numbers are in the value's unit {unit!r}, like the value" if unit else "")
        )
    return (lo, hi)


def warn_negative_damping(element: str, damping: Any, defaults: Mapping) -> None:
    """Warn when an element's linear damping is negative at the parameter defaults (it feeds energy in)."""
    import warnings

    cv = damping.xreplace(dict(defaults))
    if cv.is_number and cv.is_real and float(cv) < 0:
        warnings.warn(f"element {element!r}: the damping {damping} is negative ({float(cv):g} at the parameter "
                      f"defaults): it feeds energy into the motion instead of dissipating it", stacklevel=3)
