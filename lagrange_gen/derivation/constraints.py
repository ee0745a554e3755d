"""Holonomic constraint elimination (first step of reduction).

Each constraint names a dependent coordinate and the expression it equals.
Chains (a dependent coordinate defined through another dependent one) are
resolved in dependency order; a chain that loops back is refused.  The result
maps the plain position, rate and acceleration symbols of every dependent
coordinate to expressions in the independent ones:

    q_d = e(q, w, t),   q_d' = D(e),   q_d'' = D(D(e)).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import sympy as sp

from lagrange_gen.common.errors import ModelError
from lagrange_gen.definition.symbolic import SymbolTable


@dataclass
class Elimination:
    """What constraint elimination produced.

    Attributes
    ----------
    dependent : tuple
        The dependent coordinates (dynamicsymbols), in resolution order.
    expressions : dict
        ``{dependent coordinate: expression in independent coordinates}`` (user form).
    mapping : dict
        Plain symbol -> plain expression for positions, rates and accelerations.
    """

    dependent: tuple
    expressions: dict
    mapping: dict


def eliminate(constraints, table: SymbolTable) -> Elimination:
    """Resolve the constraint list into substitutions on plain symbols.

    Parameters
    ----------
    constraints : sequence of (dynamicsymbol, sympy.Expr)
        ``dependent = expression`` pairs, as declared.
    table : SymbolTable
        Symbols of the model.
    """
    name = {c: c.func.__name__ for c, _ in constraints}
    raw = {}
    for dep, expr in constraints:
        raw[table.q[dep]] = table.to_internal(expr, f"the constraint on {name[dep]!r}")
    dep_syms = set(raw)
    back = {table.q[c]: c for c, _ in constraints}
    resolved: dict[sp.Symbol, sp.Expr] = {}
    order: list[sp.Symbol] = []

    def visit(s: sp.Symbol, stack: list[sp.Symbol]) -> sp.Expr:
        if s in resolved:
            return resolved[s]
        if s in stack:
            loop = stack[stack.index(s):] + [s]
            raise ModelError(
                "the constraints loop back: " + " -> ".join(back[x].func.__name__ for x in loop)
                + "; each dependent coordinate must be expressed, in the end, through independent ones"
            )
        stack.append(s)
        e = raw[s]
        inner = e.free_symbols & dep_syms
        if inner:
            e = e.xreplace({d: visit(d, stack) for d in inner})
        stack.pop()
        resolved[s] = e
        order.append(s)
        return e

    for s in raw:
        visit(s, [])
    mapping: dict = {}
    exprs = {}
    for s in order:
        c = back[s]
        e = resolved[s]
        rate = table.time_derivative(e, f"the constraint on {name[c]!r}")
        acc = table.time_derivative(rate, f"the constraint on {name[c]!r}")
        mapping[table.q[c]] = e
        mapping[table.rates[c]] = rate
        mapping[table.a[c]] = acc
        exprs[c] = table.to_user(e)
    return Elimination(tuple(back[s] for s in order), exprs, mapping)


# ----------------------------------------------------------------------------- domain watch
#: A constraint is stopped at when the relative distance of one of its expressions to the edge of
#: its domain (a square-root or log argument at 0, an acos/asin argument at +-1, a denominator at
#: 0) falls below this, at an output time or at the minimum of the parabola through three of them.
DOMAIN_TOL = 1e-6


@dataclass
class DomainCondition:
    """One domain condition of a constraint expression.

    Attributes
    ----------
    coordinate : str
        The dependent coordinate whose constraint holds the expression.
    what : str
        The condition in words (``"the argument of sqrt(...) >= 0"``).
    margin : sympy.Expr
        Signed relative distance to the edge (negative: outside the domain).
    crossing : bool
        Whether a sign change of ``margin`` between samples also counts (denominators).
    """

    coordinate: str
    what: str
    margin: sp.Expr
    crossing: bool = False


def _scale(e: sp.Expr) -> sp.Expr:
    """Sum of the magnitudes of the additive terms of ``e`` (the size the margin is relative to)."""
    return sp.Add(*[sp.Abs(a) for a in sp.Add.make_args(e)])


def _needs_nonnegative_base(e: sp.Expr) -> bool:
    """True for an exponent that makes a negative base complex: p/q with q even, or any non-integer float."""
    if e.is_Rational:
        return not e.is_Integer and e.q % 2 == 0
    if e.is_Float:
        return float(e) != int(float(e))
    return False


def _conditions_of(coordinate: str, expr: sp.Expr, user=lambda e: e) -> list[DomainCondition]:
    """The domain conditions of one constraint expression (plain symbols; ``user`` prints them)."""
    out: list[DomainCondition] = []
    for node in sp.preorder_traversal(expr):
        if isinstance(node, sp.Pow) and _needs_nonnegative_base(node.exp):
            b = node.base
            out.append(DomainCondition(coordinate, f"the argument of {user(node)} must be >= 0", b / _scale(b)))
        if isinstance(node, sp.Pow) and node.exp.is_number and node.exp.is_negative:
            b = node.base
            if not b.is_number:
                out.append(DomainCondition(coordinate, f"the denominator {user(b)} must not vanish", b / _scale(b), True))
        elif isinstance(node, (sp.acos, sp.asin)):
            a = node.args[0]
            out.append(DomainCondition(coordinate, f"the argument of {node.func.__name__}({user(a)}) must lie in [-1, 1]",
                                       1 - sp.Abs(a)))
        elif isinstance(node, sp.log):
            a = node.args[0]
            out.append(DomainCondition(coordinate, f"the argument of log({user(a)}) must be > 0", a / _scale(a)))
        elif isinstance(node, sp.atan2):
            y, x = node.args
            out.append(DomainCondition(coordinate, f"atan2({user(y)}, {user(x)}) needs its arguments not both zero",
                                       (sp.Abs(x) + sp.Abs(y)) / (_scale(x) + _scale(y))))
    return out


@dataclass
class _DomainWatch:
    conditions: list
    margins: object  # lambdified: (t, qs, ws, params) -> list of margins
    gradients: object  # lambdified: the constraint Jacobian entries


#: The domain watch of each EOM object: id -> (weak reference, watch).
_WATCHES: dict[int, tuple] = {}


def _watch(eom) -> _DomainWatch:
    """The domain conditions of the constraints of ``eom``, lambdified (cached per EOM object)."""
    import weakref

    hit = _WATCHES.get(id(eom))
    if hit is not None and hit[0]() is eom:
        return hit[1]
    conds: list[DomainCondition] = []
    grads: list[sp.Expr] = []
    qs = eom.qs
    # after a decoupling (lagrange_gen.decouple) the coordinates stand for other quantities than the
    # recorded constraint expressions use: those are not watched then
    decoupled = any(str(n).startswith("decoupled:") for n in getattr(eom, "notes", ()))
    for r in () if decoupled else getattr(eom, "removed", ()):
        if r.reason != "constraint":
            continue
        name = r.coordinate.func.__name__
        try:
            e = eom.table.to_internal(r.expression, f"the constraint on {name!r}")
        except Exception:  # noqa: BLE001 - an expression the table cannot read is not watched
            continue
        conds += _conditions_of(name, e, lambda x: _plain(eom.table.to_user(x)))
        grads += [sp.diff(e, s) for s in qs if s in e.free_symbols]
    args = [eom.t, list(qs), list(eom.ws), list(eom.params)]
    margins = sp.lambdify(args, [c.margin for c in conds], modules="numpy") if conds else None
    gradients = sp.lambdify(args, grads, modules="numpy") if (conds and grads) else None
    w = _DomainWatch(conds, margins, gradients)
    _WATCHES[id(eom)] = (weakref.ref(eom, lambda _r, k=id(eom): _WATCHES.pop(k, None)), w)
    return w


def check_constraint_domains(eom, t, Q, p, W, model: str | None = None, tol: float = DOMAIN_TOL,
                             upto: float | None = None) -> None:
    """Stop a trajectory that drives an explicit constraint through a singular configuration.

    Evaluates, at every output time, the relative distance of each constraint expression to the
    edge of its domain (:class:`DomainCondition`: square-root and log arguments, acos/asin
    arguments, denominators, atan2 at the origin) and the constraint Jacobian ``d e / d q``.
    The motion computed past such an edge is wrong (the branch of the expression cannot follow
    the true mechanism: a four-bar at its dead centre stalls, ``sqrt(L**2 - x**2)`` bounces off
    ``x = +-L``), so a distance below ``tol`` (at a sample or at the minimum of the parabola
    through three samples), a denominator changing sign, or a non-finite Jacobian entry stops it.

    Parameters
    ----------
    eom : EOM
        The equations (its ``removed`` constraints are watched).
    t : ndarray (nt,)
        Times.
    Q : ndarray (n, nt)
        The independent coordinates at ``t``.
    p : ndarray
        Parameter vector.
    W : ndarray (nt, nw)
        Input samples at ``t``.
    model : str, optional
        Model name for the message.
    upto : float, optional
        Only samples with ``t < upto`` are checked (a run that failed there).

    Raises
    ------
    SimulationError
        Naming the constraint, the condition, the time and the state.
    """
    from lagrange_gen.common.errors import SimulationError

    w = _watch(eom)
    t = np.asarray(t, dtype=float)
    if not w.conditions or t.size == 0:  # (no samples: the watch is only built, as runtime.prepare.prepare does)
        return
    Q = np.asarray(Q, dtype=float)
    W = np.asarray(W, dtype=float).reshape(t.size, -1)
    if upto is not None:
        keep = t < upto
        t, Q, W = t[keep], Q[:, keep], W[keep]
    if t.size == 0:
        return
    args = (t, list(Q), list(W.T), list(np.asarray(p, dtype=float)))
    with np.errstate(all="ignore"):
        m = np.array([np.broadcast_to(np.asarray(v, dtype=float), t.shape) for v in w.margins(*args)])
        g = (np.array([np.broadcast_to(np.asarray(v, dtype=float), t.shape) for v in w.gradients(*args)])
             if w.gradients is not None else np.zeros((0, t.size)))
    hit: tuple | None = None  # (sample index, condition index, why)
    for i, c in enumerate(w.conditions):
        mi = np.where(np.isnan(m[i]), -np.inf, m[i])
        k = _first_violation(mi, tol, c.crossing)
        if k is not None and (hit is None or k < hit[0]):
            hit = (k, i, "")
    bad = ~np.isfinite(g)
    if bad.any():
        k = int(np.flatnonzero(bad.any(axis=0))[0])
        if hit is None or k < hit[0]:
            hit = (k, 0, " (its Jacobian is not finite)")
    if hit is None:
        return
    k, i, extra = hit
    c = w.conditions[i]
    state = ", ".join(f"{q.func.__name__} = {Q[j, k]:.9g}" for j, q in enumerate(eom.q))
    raise SimulationError(
        f"simulation of {model or eom.name!r} reached a singular configuration of the constraint on "
        f"{c.coordinate!r} at t = {t[k]:.9g} s{extra}: {c.what} (relative margin {m[i, k]:.3g}); state {state}. "
        f"The motion past it is wrong (the constraint expression cannot follow the mechanism through it): "
        f"write the constraint in a form that stays regular there, or choose other independent coordinates")


def _plain(e: sp.Expr) -> str:
    """``e`` printed with coordinates as their names (``q2``, not ``q2(t)``)."""
    from sympy.core.function import AppliedUndef

    t = sp.Symbol("t")
    return str(e.xreplace({f: sp.Symbol(f.func.__name__) for f in e.atoms(AppliedUndef) if f.args == (t,)})
               if hasattr(e, "atoms") else e)


def _first_violation(m: np.ndarray, tol: float, crossing: bool) -> int | None:
    """First sample index where the margin ``m`` is below ``tol``, its parabola dips below it, or
    (``crossing``) it changes sign; None if none."""
    low = np.flatnonzero((np.abs(m) if crossing else m) < tol)
    first = int(low[0]) if low.size else None
    if m.size >= 3:
        a, b, c = m[:-2], m[1:-1], m[2:]
        curv = a - 2 * b + c
        with np.errstate(all="ignore"):
            est = b - (c - a) ** 2 / (8 * curv)
        dip = (b <= a) & (b <= c) & (curv > 0) & np.isfinite(est) & ((np.abs(est) if crossing else est) < tol)
        d = np.flatnonzero(dip)
        if d.size and (first is None or d[0] + 1 < first):
            first = int(d[0]) + 1
    if crossing and m.size >= 2:
        s = np.flatnonzero(np.sign(m[:-1]) * np.sign(m[1:]) < 0)
        if s.size and (first is None or s[0] + 1 < first):
            first = int(s[0]) + 1
    return first
