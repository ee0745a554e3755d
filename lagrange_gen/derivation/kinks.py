"""Linearising a non-smooth force at a kink: one-sided derivatives at ``q = q' = 0``.

The derivation writes ``Abs``, ``sign``, ``Heaviside``, ``Max`` and ``Min`` as ``Piecewise``
(:func:`lagrange_gen.derivation.differentiate.smooth_pieces`); the derivative of a ``Piecewise`` is the
``Piecewise`` of the branches' derivatives.  Evaluated *at* a corner (``max(0, d)`` at ``d = 0``)
it takes whichever branch the condition picks there, which is one side only: the two-sided
flange contact ``k (max(0, d) - max(0, -d)) = k d`` of zero clearance would linearise to 0.

Here a derivative ``df/dx_j`` is evaluated as it is approached from ``x_j -> 0+`` and
``x_j -> 0-`` (every other state and input at 0):

* a condition ``g > 0`` (any relational) not on its boundary at the origin (``g(0) != 0``
  at the parameter defaults) is decided by ``g(0)``;
* on the boundary, by the sign of ``dg/dx_j`` times the side's sign.

Where the two sides agree the value is that of either (the linear spring ``5e7 y`` above);
where they differ the linearisation is the mean of the two, and :func:`one_sided` reports
both, so that the caller can warn.
"""
from __future__ import annotations

from typing import Mapping

import sympy as sp
from sympy.logic.boolalg import Boolean, BooleanFalse, BooleanTrue

__all__ = ["on_a_kink", "one_sided"]


class _Undecided(Exception):
    """A condition cannot be decided from the defaults (it depends on t, or is degenerate)."""


def _number(e: sp.Expr, values: Mapping) -> float:
    v = sp.sympify(sp.sympify(e).xreplace(values))
    if not v.is_number:
        raise _Undecided
    try:
        return float(v)
    except (TypeError, ValueError):
        raise _Undecided from None


def _relationals(expr: sp.Expr) -> set:
    out: set = set()
    for pw in expr.atoms(sp.Piecewise):
        for _, cond in pw.args:
            if isinstance(cond, Boolean):
                out |= cond.atoms(sp.core.relational.Relational)
    return out


def on_a_kink(expr: sp.Expr, origin: Mapping) -> bool:
    """True when some ``Piecewise`` condition of ``expr`` lies on its boundary at ``origin``.

    ``origin`` maps every state and input symbol to 0 and every parameter to its default.
    """
    for rel in _relationals(expr):
        try:
            if _number(rel.lhs - rel.rhs, origin) == 0.0:
                return True
        except _Undecided:
            continue
    return False


def _decide(cond, var: sp.Symbol, sign: int, origin: Mapping):
    if isinstance(cond, (bool, BooleanTrue, BooleanFalse)):
        return bool(cond)
    if isinstance(cond, sp.core.relational.Relational):
        g = cond.lhs - cond.rhs
        g0 = _number(g, origin)
        if g0 == 0.0:
            slope = _number(sp.diff(g, var), origin)
            if slope == 0.0:
                raise _Undecided
            g0 = sign * slope                       # g ~ slope * x_j with x_j = sign * eps
        return bool(cond.func(g0, 0))
    if isinstance(cond, (sp.And, sp.Or, sp.Not)):
        parts = [_decide(a, var, sign, origin) for a in cond.args]
        return all(parts) if isinstance(cond, sp.And) else any(parts) if isinstance(cond, sp.Or) else not parts[0]
    raise _Undecided


def _side(expr: sp.Expr, var: sp.Symbol, sign: int, origin: Mapping) -> sp.Expr:
    def pick(*pairs):
        for value, cond in pairs:
            if _decide(cond, var, sign, origin):
                return value
        raise _Undecided

    return expr.replace(lambda e: isinstance(e, sp.Piecewise), lambda e: pick(*e.args))


def one_sided(deriv: sp.Expr, var: sp.Symbol, zero: Mapping, origin: Mapping):
    """``(right, left)``: ``deriv`` at ``zero`` approached from ``var -> 0+`` and ``var -> 0-``.

    Parameters
    ----------
    deriv : sympy expression
        A derivative ``df/dx_j`` holding ``Piecewise`` terms, in the states, inputs and parameters.
    var : Symbol
        The state ``x_j`` it was taken with respect to.
    zero : mapping
        Every state and input symbol to 0 (the parameters stay symbolic in the result).
    origin : mapping
        ``zero`` plus every parameter at its default (to decide the conditions).

    Returns
    -------
    tuple or None
        The two one-sided values (parameter expressions), or None when a condition cannot be
        decided (it depends on t, or its boundary is tangent to ``x_j``).
    """
    try:
        right = _side(deriv, var, 1, origin).xreplace(zero)
        left = _side(deriv, var, -1, origin).xreplace(zero)
    except _Undecided:
        return None
    return right, left
