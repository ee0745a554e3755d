"""Implicit constraints held by Lagrange multipliers (derivation stage).

The equations of a model with implicit constraints (``model.constraint``,
``model.velocity_constraint``) are, for all declared coordinates ``q`` (none removed),

    M(q) q'' = f(q, q', u, t) + G(q, t)^T lambda
    G(q, t) q'' = gamma(q, q', u, t)

i.e. the one augmented linear solve, at every evaluation of the right-hand side,

    [ M  -G^T ] [ q''    ]   [ f     ]
    [ G   0   ] [ lambda ] = [ gamma ].

Each row ``k`` of ``G`` and ``gamma`` comes from one constraint:

- holonomic ``phi(q, w, t) = 0``: ``G_k = dphi/dq`` and ``phi'' = 0`` (index reduction to the
  acceleration level) with Baumgarte stabilisation ``phi'' + 2 alpha phi' + alpha^2 phi = 0``:
  ``gamma_k = -[phi'']_(q''=0) - 2 alpha phi' - alpha^2 phi``;
- velocity ``psi = A(q, w, t) q' + b(q, w, t) = 0`` (linear in ``q'``): ``G_k = dpsi/dq' = A``
  and ``psi' + alpha psi = 0``: ``gamma_k = -[psi']_(q''=0) - alpha psi``.

The multiplier's generalised force is ``Q_i = +lambda_k G_ki`` (sympy's ``LagrangesMethod.lam_vec``
has the opposite sign).  The stabilisation terms vanish on the constraint manifold, so the motion
that satisfies the constraints is unchanged; they only pull a drifted state back, at the rate
``alpha`` (critically damped for the position level).

:class:`ConstraintRows` holds the rows as sympy expressions in plain symbols; code generation emits
them (``G`` in the augmented matrix, ``gamma`` beside the forcing) and solves the system in plain C
(:mod:`lagrange_gen.codegen.sections`).  The piece is separable: any set of rows of the same form
(for instance a velocity-level row that holds a stuck friction contact, switched on and off by an
event) can be appended to the rows of a model through :func:`stack_rows`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from lagrange_gen.common.errors import ModelError

__all__ = ["BAUMGARTE", "ConstraintRows", "constraint_rows", "stack_rows", "check_rank", "lambda_symbol",
           "numeric_rows", "RANK_TOL"]

#: Default Baumgarte rate ``alpha`` (1/s) of the drift control (``docs/constraints.md``).
BAUMGARTE = 10.0

#: Relative singular-value threshold below which ``G`` counts as rank deficient.
RANK_TOL = 1e-9


def lambda_symbol(name: str) -> sp.Symbol:
    """The plain symbol of the multiplier of constraint ``name`` (a name no model symbol can take)."""
    return sp.Symbol(f"lambda__{name}")


@dataclass(frozen=True)
class ConstraintRows:
    """The rows ``G q'' = gamma`` of the implicit constraints, in plain symbols.

    Attributes
    ----------
    names : tuple of str
        The constraint of each row.
    kinds : tuple of str
        ``"holonomic"`` or ``"velocity"`` per row.
    G : sympy.Matrix (m, n)
        ``dphi/dq`` (holonomic) or ``dpsi/dq'`` (velocity), columns ordered as ``eom.q``.
    gamma : sympy.Matrix (m, 1)
        The right-hand side of ``G q'' = gamma``, stabilisation included.
    residual : tuple of sympy.Expr
        ``phi`` (holonomic) or ``psi`` (velocity): zero on the constraint.
    rate : tuple of sympy.Expr
        ``phi'`` (holonomic) or ``psi`` (velocity).
    lams : tuple of sympy.Symbol
        The multipliers (:func:`lambda_symbol`).
    alpha : tuple of float
        The Baumgarte rate of each row (1/s).
    user : tuple of sympy.Expr
        The constraint expressions as declared (user symbols), for messages.
    """

    names: tuple
    kinds: tuple
    G: sp.Matrix
    gamma: sp.Matrix
    residual: tuple
    rate: tuple
    lams: tuple
    alpha: tuple
    user: tuple = ()

    @property
    def m(self) -> int:
        """Number of rows."""
        return len(self.names)

    @property
    def holonomic(self) -> list[int]:
        """Indices of the holonomic rows."""
        return [k for k, kd in enumerate(self.kinds) if kd == "holonomic"]


def constraint_rows(implicit, conv, table, qs: list, us: list, accs: list, default_alpha: float = BAUMGARTE
                    ) -> ConstraintRows:
    """The :class:`ConstraintRows` of the model's implicit constraints.

    Parameters
    ----------
    implicit : sequence of ImplicitConstraint
        ``model.implicit_constraints``.
    conv : callable
        ``conv(expr, where)``: user expression to plain symbols, explicit constraints substituted.
    table : SymbolTable
        The model's symbols (for the total time derivative).
    qs, us, accs : list of sympy.Symbol
        Plain positions, rates and accelerations of the coordinates (columns of ``G``).
    default_alpha : float
        The Baumgarte rate of the constraints declared without one.

    Raises
    ------
    ModelError
        A velocity constraint nonlinear in the rates; a constraint that depends on no coordinate.
    """
    names, kinds, G, gamma, res, rate, lams, alphas, user = [], [], [], [], [], [], [], [], []
    zero_acc = {a: 0 for a in accs}
    uset = set(us)
    for c in implicit:
        where = f"constraint {c.name!r}"
        e = conv(c.expression, where)
        a = default_alpha if c.stabilization is None else c.stabilization
        if c.kind == "holonomic":
            ed = table.time_derivative(e, where)
            row = [sp.diff(ed, u) if u in ed.free_symbols else sp.S.Zero for u in us]
            edd = table.time_derivative(ed, where)
            g = -edd.xreplace(zero_acc) - 2 * a * ed - a * a * e if a else -edd.xreplace(zero_acc)
            rt = ed
        else:
            row = [sp.diff(e, u) if u in e.free_symbols else sp.S.Zero for u in us]
            bad = [(u, r) for u, r in zip(us, row) if r.free_symbols & uset]
            if bad:
                u, r = bad[0]
                raise ModelError(
                    f"velocity constraint {c.name!r} ({c.expression}) is nonlinear in the rates: its coefficient of "
                    f"{table.to_user(u)} is {table.to_user(r)}, which depends on rates. The multiplier form needs "
                    f"psi = A(q, t) q' + b(q, t), linear in q' (a constraint force lambda dpsi/dq' does no work only then)")
            ed = table.time_derivative(e, where)
            g = -ed.xreplace(zero_acc) - a * e if a else -ed.xreplace(zero_acc)
            rt = e
        if all(r == 0 for r in row):
            raise ModelError(f"{where} ({c.expression}) does not depend on any coordinate"
                             f"{' rate' if c.kind == 'velocity' else ''} that is a state (after the explicit "
                             f"constraints): it constrains nothing")
        names.append(c.name)
        kinds.append(c.kind)
        G.append(row)
        gamma.append(g)
        res.append(e)
        rate.append(rt)
        lams.append(lambda_symbol(c.name))
        alphas.append(float(a))
        user.append(c.expression)
    return ConstraintRows(tuple(names), tuple(kinds), sp.Matrix(G) if G else sp.zeros(0, len(us)),
                          sp.Matrix(gamma) if gamma else sp.zeros(0, 1), tuple(res), tuple(rate), tuple(lams),
                          tuple(alphas), tuple(user))


def stack_rows(a: ConstraintRows, b: ConstraintRows) -> ConstraintRows:
    """The rows of ``a`` followed by those of ``b`` (same coordinates)."""
    if a.G.shape[1] != b.G.shape[1]:
        raise ValueError("stack_rows: the two sets of rows have different numbers of coordinates")
    return ConstraintRows(a.names + b.names, a.kinds + b.kinds, a.G.col_join(b.G), a.gamma.col_join(b.gamma),
                          a.residual + b.residual, a.rate + b.rate, a.lams + b.lams, a.alpha + b.alpha, a.user + b.user)


def dependent_rows(Gn: np.ndarray, tol: float = RANK_TOL) -> tuple[int, list[int]]:
    """``(rank, rows that depend on the others)`` of a numeric ``G`` (QR with column pivoting of ``G^T``)."""
    import scipy.linalg as sla

    m = Gn.shape[0]
    if m == 0:
        return 0, []
    scale = np.linalg.norm(Gn, axis=1)
    scale[scale == 0] = 1.0
    Gs = Gn / scale[:, None]
    _, R, piv = sla.qr(Gs.T, pivoting=True, mode="economic")
    d = np.abs(np.diag(R)) if R.size else np.zeros(0)
    rank = int(np.sum(d > tol * max(1.0, d.max(initial=0.0))))
    return rank, sorted(int(k) for k in piv[rank:])


def check_rank(rows: ConstraintRows, qs: list, us: list, ws: list, params: list, defaults: dict, model: str) -> None:
    """Refuse implicit constraints that are redundant or inconsistent: ``G`` rank deficient at generic states.

    ``G`` is evaluated at the default parameters at two generic states (coordinates, rates, inputs
    and t away from special values); rank below the number of rows at both means some constraints
    repeat others (redundant) or contradict them (inconsistent): either way the multipliers are
    not determined.

    Raises
    ------
    ModelError
        Naming the rank, the number of rows and the constraints that depend on the others.
    """
    if rows.m == 0:
        return
    t = sp.Symbol("t")
    args = [t, *qs, *us, *ws, *params]
    fn = sp.lambdify(args, rows.G, modules="numpy")
    ranks = []
    for seed in (3, 4):
        rng = np.random.default_rng(seed)
        vals = list(rng.uniform(0.11, 0.37, 1 + len(qs) + len(us) + len(ws)) * rng.choice([-1.0, 1.0], 1 + len(qs) + len(us) + len(ws)))
        vals += [float(defaults[p]) for p in params]
        with np.errstate(all="ignore"):
            try:
                Gn = np.array(fn(*vals), dtype=float).reshape(rows.m, len(qs))
            except (TypeError, ValueError, ZeroDivisionError):
                continue
        if not np.all(np.isfinite(Gn)):
            continue
        ranks.append(dependent_rows(Gn))
    if ranks and all(r < rows.m for r, _ in ranks):
        rank, dep = min(ranks)
        who = ", ".join(repr(rows.names[k]) for k in dep)
        raise ModelError(
            f"the implicit constraints of {model!r} are redundant or inconsistent: their Jacobian G "
            f"({rows.m} rows: {', '.join(rows.names)}) has rank {rank} < {rows.m} at generic configurations; "
            f"{who} {'depends' if len(dep) == 1 else 'depend'} on the others (remove the repeated constraint, "
            f"or fix the contradiction)")


_G_FUNCTIONS: dict = {}


def numeric_rows(eom, t: float, q, u, w, p) -> np.ndarray:
    """``G`` (m, n) of ``eom.constraints`` at one state (input rates zero), lambdified once per EOM."""
    import weakref

    hit = _G_FUNCTIONS.get(id(eom))
    if hit is None or hit[0]() is not eom:
        rows = eom.constraints
        fn = sp.lambdify([eom.t, list(eom.qs), list(eom.us), list(eom.ws), list(eom.wds), list(eom.params)],
                         list(rows.G), modules="numpy")
        hit = (weakref.ref(eom, lambda _r, k=id(eom): _G_FUNCTIONS.pop(k, None)), fn)
        _G_FUNCTIONS[id(eom)] = hit
    m, n = eom.constraints.m, len(eom.q)
    w = np.asarray(w, dtype=float)
    vals = hit[1](float(t), list(np.asarray(q, dtype=float)), list(np.asarray(u, dtype=float)), list(w),
                  list(np.zeros_like(w)), list(np.asarray(p, dtype=float)))
    return np.array([float(v) for v in vals]).reshape(m, n)
