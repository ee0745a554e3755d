"""The equations of motion: the plain object derivation hands to code generation.

:class:`EOM` holds the equations of the independent coordinates in the form

    M(q) q'' = f(q, q', u, u', u'', t)

(rows of half degrees of freedom have a zero row in ``M`` and read
``0 = f_h``, linear in the half-DOF rates), written in plain symbols (see
:mod:`lagrange_gen.definition.symbolic`), together with the element forces, loads and
outputs in the same symbols.  The linearisation ``M q'' + C q' + K q = Q(t)``
about ``q = q' = 0`` with inputs at zero is computed on demand and reported in
terms of the user's dynamicsymbols.
"""
from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import sympy as sp

from lagrange_gen.common.errors import ModelError
from lagrange_gen.definition.symbolic import T, SymbolTable
from lagrange_gen.derivation.differentiate import smooth_pieces, to_fast, to_sympy
from lagrange_gen.derivation.kinks import on_a_kink, one_sided

#: Names of the mode parameters of switching relations (:mod:`lagrange_gen.derivation.nonsmooth`): ``MODE_PREFIX + str(k)``;
#: mode 0 is the relation as written, which is what the linearisation takes.
MODE_PREFIX = "lg_mode_"

__all__ = ["EOM", "ElementTerms", "LoadTerms", "Removed"]


@dataclass(frozen=True)
class ElementTerms:
    """An element in plain symbols: deflection ``d``, its rate ``v`` and total force ``F``."""

    name: str
    deflection: sp.Expr
    rate: sp.Expr
    force: sp.Expr
    stiffness: sp.Expr | None = None
    damping: sp.Expr | None = None
    law: sp.Expr | None = None


_MATH = {"sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin, "acos": math.acos,
         "atan": math.atan, "atan2": math.atan2, "sinh": math.sinh, "cosh": math.cosh, "tanh": math.tanh,
         "exp": math.exp, "log": math.log, "Abs": abs, "Max": max, "Min": min,
         "sign": lambda x: float((x > 0) - (x < 0))}


def _float_value(e: sp.Basic, memo: dict) -> float:
    """The value of a number-only expression ``e`` in floating point, shared subtrees evaluated once.

    Splines of the contact tables (``_imp_``) are called directly; sympy's ``evalf`` would call each
    through mpmath, term by term (minutes on a car on contact tables). A node of another kind is left to
    ``float`` (``evalf`` of that node alone).
    """
    if not isinstance(e, sp.Basic):
        return float(e)
    if e in memo:
        return memo[e]
    if e.is_Number or e.is_NumberSymbol:
        v = float(e)
    elif e.is_Add:
        v = math.fsum(_float_value(a, memo) for a in e.args)
    elif e.is_Mul:
        v = math.prod(_float_value(a, memo) for a in e.args)
    elif e.is_Pow:
        b, x = (_float_value(a, memo) for a in e.args)
        v = float("nan") if b < 0 and not float(x).is_integer() else b ** x
    elif hasattr(e, "_imp_"):
        v = float(e.func._imp_(*[_float_value(a, memo) for a in e.args]))
    elif isinstance(e, sp.Function) and e.func.__name__ in _MATH:
        try:
            v = float(_MATH[e.func.__name__](*[_float_value(a, memo) for a in e.args]))
        except (ValueError, ZeroDivisionError, OverflowError):
            v = float("nan")
    else:
        v = float(e)
    memo[e] = v
    return v


@dataclass(frozen=True)
class LoadTerms:
    """A load in plain symbols: displacement ``r`` along which force ``F`` acts."""

    name: str
    along: sp.Expr
    force: sp.Expr


@dataclass(frozen=True)
class Removed:
    """A coordinate that is no longer independent, what it equals and why."""

    coordinate: Any
    expression: sp.Expr
    reason: str


@dataclass
class EOM:
    """Lagrange's equations of a model after reduction.

    Attributes
    ----------
    name : str
        Model name.
    q : tuple
        Independent coordinates (dynamicsymbols), half DOF included.
    half_dof : tuple
        The coordinates of ``q`` that are first-order states (no inertia, damped).
    mass : sympy.Matrix
        ``M(q)`` in plain symbols; zero rows/columns for half DOF.
    forcing : sympy.Matrix
        ``f`` in plain symbols, such that ``M(q) q'' = f`` (without the constraint forces).
    constraints : ConstraintRows or None
        The implicit constraints (:mod:`lagrange_gen.derivation.multipliers`): then
        ``M q'' = f + G^T lambda`` and ``G q'' = gamma``.
    """

    name: str
    table: SymbolTable
    q: tuple
    half_dof: tuple
    inputs: tuple
    params: tuple
    defaults: dict
    free: tuple
    mass: sp.Matrix
    forcing: sp.Matrix
    outputs: dict = field(default_factory=dict)
    elements: dict = field(default_factory=dict)
    loads: dict = field(default_factory=dict)
    removed: tuple = ()
    notes: tuple = ()
    parameter_info: dict = field(default_factory=dict)
    model: Any = None
    constraints: Any = None
    events: tuple = ()
    contacts: tuple = ()
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    # ------------------------------------------------------------ symbol views
    @property
    def n(self) -> int:
        """Number of independent coordinates (half DOF included)."""
        return len(self.q)

    @property
    def full_dof(self) -> tuple:
        """Coordinates with inertia (second-order states)."""
        h = set(self.half_dof)
        return tuple(c for c in self.q if c not in h)

    @property
    def qs(self) -> list[sp.Symbol]:
        """Plain position symbols, ordered as :attr:`q`."""
        return self.table.qs(self.q)

    @property
    def us(self) -> list[sp.Symbol]:
        """Plain rate symbols, ordered as :attr:`q`."""
        return self.table.us(self.q)

    @property
    def accs(self) -> list[sp.Symbol]:
        """Plain acceleration symbols, ordered as :attr:`q`."""
        return self.table.accs(self.q)

    @property
    def ws(self) -> list[sp.Symbol]:
        """Plain input symbols, ordered as :attr:`inputs`."""
        return [self.table.w[f] for f in self.inputs]

    @property
    def wds(self) -> list[sp.Symbol]:
        """Plain input-rate symbols."""
        return [self.table.wd[f] for f in self.inputs]

    @property
    def wdds(self) -> list[sp.Symbol]:
        """Plain input second-derivative symbols."""
        return [self.table.wdd[f] for f in self.inputs]

    @property
    def t(self) -> sp.Symbol:
        """The time symbol."""
        return T

    def index(self, coordinate) -> int:
        """Position of ``coordinate`` (a dynamicsymbol or its name) in :attr:`q`."""
        if isinstance(coordinate, str):
            for i, c in enumerate(self.q):
                if c.func.__name__ == coordinate:
                    return i
        else:
            for i, c in enumerate(self.q):
                if c == coordinate:
                    return i
        removed = [r for r in self.removed if r.coordinate == coordinate or getattr(r.coordinate.func, "__name__", None) == coordinate]
        if removed:
            raise ModelError(f"coordinate {coordinate} is not independent: it was removed ({removed[0].reason}: = {removed[0].expression})")
        raise ModelError(f"{coordinate!r} is not a coordinate of {self.name!r}; independent coordinates: {', '.join(c.func.__name__ for c in self.q)}")

    # --------------------------------------------------------- nonlinear form
    def full_mass_matrix(self) -> sp.Matrix:
        """``M(q)`` in the user's dynamicsymbols."""
        return self.mass.applyfunc(self.table.to_user)

    def full_forcing(self) -> sp.Matrix:
        """``f(q, q', u, t)`` with ``M(q) q'' = f``, in the user's dynamicsymbols."""
        return self.forcing.applyfunc(self.table.to_user)

    def inertia(self, qi, qj) -> sp.Expr:
        """The inertial coefficient ``a_ij``: entry (i, j) of ``M(q)``.

        For a model linear in its velocities and with constant inertia this is a
        parameter expression (the paper's ``a_ij``); otherwise it may depend on q.
        """
        i, j = self.index(qi), self.index(qj)
        return self.table.to_user(self.mass[i, j])

    # ---------------------------------------------------------- linearisation
    def _zero_state(self) -> dict:
        z = {s: 0 for s in self.qs + self.us}
        return z

    def _linear(self) -> dict:
        if "lin" in self._cache:
            return self._cache["lin"]
        zero = self._zero_state()
        zero_in = {s: 0 for s in self.ws + self.wds + self.wdds}
        at0 = {**zero, **zero_in}
        # the switching relations in their mode 0 (as written): the linearisation decides them from the state
        f = self.forcing.xreplace({p: sp.S.Zero for p in self.params if p.name.startswith(MODE_PREFIX)})
        n = self.n
        M = self.mass.xreplace(at0)
        K = sp.zeros(n, n)
        C = sp.zeros(n, n)
        qs, us = self.qs, self.us
        # Differentiate in the fast backend, evaluate at the origin, convert back.
        at0f = {to_fast(k): 0 for k in at0}
        qf = [to_fast(s) for s in qs]
        uf = [to_fast(s) for s in us]
        states = set(qs) | set(us)
        origin = {**at0, **{p: sp.Float(v) for p, v in self.defaults.items()}}
        kinks: list = []

        def slope(ff, xf, x, row_on_kink, what):
            d = ff.diff(xf)
            if row_on_kink:
                ds = to_sympy(d)
                sides = one_sided(ds, x, at0, origin) if ds.has(sp.Piecewise) else None
                if sides is not None:
                    right, left = sides
                    if right == left or sp.expand(right - left) == 0:
                        return right
                    r0, l0 = right.xreplace(origin), left.xreplace(origin)
                    if not (r0.is_number and l0.is_number and abs(float(r0) - float(l0))
                            <= 1e-12 * max(abs(float(r0)), abs(float(l0)))):
                        kinks.append((what, r0, l0))   # the sides differ at the defaults: say so
                    return (right + left) / 2
            return to_sympy(d.xreplace(at0f))

        for i in range(n):
            fi = f[i]
            if fi == 0:
                continue
            syms = fi.free_symbols & states
            if not syms:
                continue
            ff = to_fast(fi)
            kinked = fi.has(sp.Piecewise, sp.Max, sp.Min, sp.Abs, sp.sign, sp.Heaviside) and \
                on_a_kink(smooth_pieces(fi), origin)
            for j in range(n):
                if qs[j] in syms:
                    K[i, j] = -slope(ff, qf[j], qs[j], kinked, f"K[{self._name(i)}, {self._name(j)}]")
                if us[j] in syms:
                    C[i, j] = -slope(ff, uf[j], us[j], kinked, f"C[{self._name(i)}, {self._name(j)}]")
        Q = f.xreplace(zero)
        lin = {"M": M, "C": C, "K": K, "Q": Q.applyfunc(self.table.to_user)}
        self._cache["lin"] = lin
        if kinks:
            shown = "; ".join(f"{w}: {-r} from above, {-l} from below" if not (r.is_number and l.is_number) else
                              f"{w}: {0.0 - float(r):.6g} from above, {0.0 - float(l):.6g} from below"
                              for w, r, l in kinks[:3])
            warnings.warn(
                f"the linearisation of {self.name!r} about q = q' = 0 lies on a kink of a non-smooth force "
                f"(Max, Min, Abs or Piecewise) whose one-sided derivatives differ: {shown}"
                f"{' ...' if len(kinks) > 3 else ''}; eom.K and eom.C hold the mean of the two sides there "
                f"(the motion about q = 0 is not linear; simulate it, or linearise about another point)",
                stacklevel=4,
            )
        self._warn_if_not_equilibrium(f.xreplace(at0))
        return lin

    def _name(self, i: int) -> str:
        return getattr(self.q[i].func, "__name__", str(self.q[i]))

    def _warn_if_not_equilibrium(self, f0: sp.Matrix) -> None:
        """Warn when q = q' = 0 (inputs at zero) is not an equilibrium of a nonlinear model.

        There, M, C and K describe the motion about a point the system does not rest at
        (a constant load on a linear model only shifts the rest point, so it is not warned).
        """
        vals = dict(self.defaults)
        rows = [(i, e) for i, e in enumerate(f0) if not (e == 0 or e.has(T))]
        if not rows or not self._nonlinear_in_states():
            return
        memo: dict = {}
        bad = []
        for i, e in rows:
            at = {s: vals.get(s, 0.0) for s in e.free_symbols}
            try:
                v = _float_value(e.xreplace(at), memo)
                # the sum of the terms' magnitudes: a residual within rounding of them (a preload balancing
                # the weight, in floating point) is an equilibrium
                m = math.fsum(abs(_float_value(t.xreplace(at), memo)) for t in sp.Add.make_args(e)) if v else 0.0
            except (TypeError, ValueError, ZeroDivisionError, OverflowError):
                continue
            if v == v and abs(v) > 1e-12 * m:
                bad.append((self.q[i].func.__name__, self.table.to_user(e), v))
        if bad:
            name, expr, v = bad[0]
            more = f" (and on {', '.join(b[0] for b in bad[1:])})" if len(bad) > 1 else ""
            warnings.warn(
                f"q = q' = 0 is not an equilibrium of {self.name!r}: with the inputs at zero the generalised force "
                f"on {name} is {expr} = {v:.4g} at the default parameters{more}. eom.M, eom.C and eom.K are the "
                f"linearisation about q = q' = 0, not about a rest state; linearise about an equilibrium "
                f"(lg.linearize) for small motions about it",
                stacklevel=4,
            )

    def _nonlinear_in_states(self) -> bool:
        """True when ``M`` depends on q or ``f`` is not affine in (q, q') (fast backend, stops early)."""
        if "is_linear" in self._cache:
            return not self._cache["is_linear"]
        qset = set(self.qs)
        if any(e.free_symbols & qset for e in self.mass):
            return True
        states = set(self.qs) | set(self.us)
        fstates = {to_fast(s) for s in states}
        for fi in self.forcing:
            syms = fi.free_symbols & states
            if not syms:
                continue
            ff = to_fast(fi)
            for s in syms:
                if ff.diff(to_fast(s)).free_symbols & fstates:
                    return True
        return False

    @property
    def M(self) -> sp.Matrix:
        """Mass matrix of the linearisation ``M q'' + C q' + K q = Q(t)`` (rows/columns as :attr:`q`)."""
        return self._linear()["M"]

    @property
    def C(self) -> sp.Matrix:
        """Damping matrix: the linear rate terms of all dissipation, element and load forces."""
        return self._linear()["C"]

    @property
    def K(self) -> sp.Matrix:
        """Stiffness matrix: the linear position terms (may be unsymmetric, e.g. creep forces)."""
        return self._linear()["K"]

    @property
    def Q(self) -> sp.Matrix:
        """Generalised forcing at ``q = q' = 0``: what the inputs (and constant loads) drive."""
        return self._linear()["Q"]

    def is_linear(self) -> bool:
        """True when ``f`` is affine in q and q' and ``M`` is constant."""
        if "is_linear" not in self._cache:
            states = set(self.qs + self.us)
            ok = all(not (e.free_symbols & set(self.qs)) for e in self.mass)
            if ok:
                for fi in self.forcing:
                    syms = fi.free_symbols & states
                    if any(sp.diff(fi, a, b) != 0 for a in syms for b in syms):
                        ok = False
                        break
                    if any(sp.diff(fi, a).free_symbols & states for a in syms):
                        ok = False
                        break
            self._cache["is_linear"] = ok
        return self._cache["is_linear"]

    # ------------------------------------------------------------- half DOF
    def half_dof_system(self) -> tuple[sp.Matrix, sp.Matrix]:
        """Return ``(A, b)`` with ``A(q) u_h = b(q, u_f, inputs, t)`` for the half-DOF rates."""
        if "half" in self._cache:
            return self._cache["half"]
        idx = [self.index(c) for c in self.half_dof]
        uh = [self.us[i] for i in idx]
        zero = {s: 0 for s in uh}
        A = sp.zeros(len(idx), len(idx))
        b = sp.zeros(len(idx), 1)
        for r, i in enumerate(idx):
            fi = self.forcing[i]
            for c, s in enumerate(uh):
                A[r, c] = -sp.diff(fi, s)
            b[r] = fi.xreplace(zero)
        self._cache["half"] = (A, b)
        return A, b

    # ---------------------------------------------------------- transformation
    def substituted(self, mapping: dict, **changes) -> "EOM":
        """A copy with ``mapping`` (plain symbols -> expressions) applied everywhere."""

        def sub(e):
            return e.xreplace(mapping) if mapping else e

        new = dataclasses.replace(
            self,
            mass=self.mass.xreplace(mapping) if mapping else self.mass,
            forcing=self.forcing.xreplace(mapping) if mapping else self.forcing,
            outputs={k: sub(v) for k, v in self.outputs.items()},
            elements={
                k: dataclasses.replace(v, deflection=sub(v.deflection), rate=sub(v.rate), force=sub(v.force))
                for k, v in self.elements.items()
            },
            loads={k: dataclasses.replace(v, along=sub(v.along), force=sub(v.force)) for k, v in self.loads.items()},
            constraints=(None if self.constraints is None else dataclasses.replace(
                self.constraints, G=self.constraints.G.xreplace(mapping) if mapping else self.constraints.G,
                gamma=self.constraints.gamma.xreplace(mapping) if mapping else self.constraints.gamma,
                residual=tuple(sub(e) for e in self.constraints.residual),
                rate=tuple(sub(e) for e in self.constraints.rate))),
            _cache={},
        )
        for k, v in changes.items():
            setattr(new, k, v)
        return new

    def parameter_vector(self, params: dict | None = None, *, check: bool = True) -> list[float]:
        """Parameter values ordered as :attr:`params`: defaults overridden by ``params`` (by name or Symbol).

        See :func:`lagrange_gen.definition.params.parameter_vector` (a full vector is accepted too).  With
        ``check`` (default) the values are held to the rules of the defaults (declared bounds,
        positive masses, :func:`lagrange_gen.definition.params.rules_of`); the fit's own trial vectors,
        which keep to the fit's bounds by construction, skip it.
        """
        from lagrange_gen.definition.params import parameter_vector, rules_of

        return parameter_vector([p.name for p in self.params], [self.defaults[p] for p in self.params], params,
                                self.name, rules=rules_of(self) if check and params is not None else None).tolist()

    def __repr__(self) -> str:
        return f"EOM({self.name!r}: {len(self.full_dof)} DOF + {len(self.half_dof)} half DOF, {len(self.removed)} coordinates removed)"
