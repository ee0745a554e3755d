"""Fast differentiation: sympy expressions differentiated with symengine.

sympy's ``diff`` is slow on the large expressions of multibody energies (tens of
seconds for a 20-link pendulum); symengine does the same in a fraction of a
second.  Expressions are converted once, differentiated in symengine and
converted back.  Non-smooth functions are first written as ``Piecewise``
(``|z|``, ``sign z``, ``max``, ``min``, ``Heaviside``) so that their derivatives
are the one-sided derivatives (e.g. ``d|z|/dz = sign z`` away from 0) instead
of unevaluated ``Derivative`` objects.
"""
from __future__ import annotations

import sympy as sp

try:  # symengine is a declared dependency; the sympy path is kept for robustness
    import symengine as se
except ImportError:  # pragma: no cover
    se = None

__all__ = ["to_fast", "to_sympy", "smooth_pieces", "HAVE_SYMENGINE"]

HAVE_SYMENGINE = se is not None


def _pw_abs(z):
    return sp.Piecewise((z, z >= 0), (-z, True))


def _pw_sign(z):
    return sp.Piecewise((1, z > 0), (-1, z < 0), (0, True))


def _pw_heaviside(z, h0=None):
    return sp.Piecewise((1, z > 0), (0, True))


def _pw_max(*args):
    out = args[0]
    for a in args[1:]:
        out = sp.Piecewise((out, out >= a), (a, True))
    return out


def _pw_min(*args):
    out = args[0]
    for a in args[1:]:
        out = sp.Piecewise((out, out <= a), (a, True))
    return out


def smooth_pieces(expr: sp.Expr) -> sp.Expr:
    """Rewrite ``Abs``, ``sign``, ``Heaviside``, ``Max`` and ``Min`` as ``Piecewise``."""
    if not expr.has(sp.Abs, sp.sign, sp.Heaviside, sp.Max, sp.Min):
        return expr
    return (
        expr.replace(sp.Abs, _pw_abs)
        .replace(sp.sign, _pw_sign)
        .replace(sp.Heaviside, _pw_heaviside)
        .replace(sp.Max, _pw_max)
        .replace(sp.Min, _pw_min)
    )


def to_fast(expr):
    """Convert a sympy expression to the differentiation backend (symengine if available)."""
    e = smooth_pieces(sp.sympify(expr))
    if se is None:
        return e
    try:
        return se.sympify(e)
    except Exception:  # a function symengine does not know: stay in sympy
        return e


#: symengine function classes rebuilt from their converted arguments by :func:`to_sympy` (by name)
_FUNCTIONS = {name: getattr(sp, name) for name in (
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh",
    "log", "Abs", "sign", "floor", "ceiling")}


def _converted(e, memo: dict):
    """``e`` (symengine) in sympy, each distinct subexpression converted once (``memo``): the rows of
    ``M`` and ``f`` share most of their subexpressions.  Sums, products, powers and the functions of
    :data:`_FUNCTIONS` are rebuilt (evaluated, as sympy builds them); any other node is converted
    whole by symengine."""
    r = memo.get(e)
    if r is None:
        if isinstance(e, se.Add):
            r = sp.Add(*[_converted(a, memo) for a in e.args])
        elif isinstance(e, se.Mul):
            r = sp.Mul(*[_converted(a, memo) for a in e.args])
        elif isinstance(e, se.Pow):
            b, x = e.args
            r = sp.Pow(_converted(b, memo), _converted(x, memo))
        else:
            f = _FUNCTIONS.get(type(e).__name__) if e.args else None
            r = f(*[_converted(a, memo) for a in e.args]) if f is not None else sp.sympify(e)
        memo[e] = r
    return r


def to_sympy(expr, memo: dict | None = None) -> sp.Expr:
    """Convert a backend expression back to sympy, resolving leftover derivatives of steps.

    With ``memo`` (a dict kept by the caller over many expressions) a subexpression shared by
    several of them is converted once."""
    if memo is not None and se is not None and isinstance(expr, se.Basic):
        e = _converted(expr, memo)
    else:
        e = sp.sympify(expr)
    if e.has(sp.Derivative, sp.Subs):
        e = e.replace(lambda x: isinstance(x, sp.Subs) and x.expr.has(sp.Derivative), lambda x: sp.S.Zero)
        left = e.atoms(sp.Derivative)
        if left:
            e = e.xreplace({d: d.doit() for d in left})
    return e
