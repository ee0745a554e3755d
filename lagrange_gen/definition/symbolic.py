"""Plain-symbol representation of a model's time-dependent quantities.

Users write coordinates and inputs as sympy ``dynamicsymbols`` (functions of
``t``).  Derivation works faster and more predictably on plain symbols, so each
coordinate ``q`` gets three symbols ``_q_<name>`` (position), ``_u_<name>``
(rate, in :attr:`SymbolTable.rates`) and ``_a_<name>`` (acceleration), and each input ``w`` gets ``_w_``,
``_wd_`` and ``_wdd_``.  :class:`SymbolTable` converts in both directions and
provides the total time derivative

    D(e) = sum_i (de/dq_i u_i + de/du_i a_i) + sum_k (de/dw_k w'_k + de/dw'_k w''_k) + de/dt.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp
from sympy.core.function import AppliedUndef

from lagrange_gen.common.errors import ModelError

T = sp.Symbol("t")  # sympy.physics.vector.dynamicsymbols._t, without importing sympy.physics

__all__ = ["T", "SymbolTable", "Dependence", "dependence"]


def _derivatives(f) -> tuple:
    """``(df/dt, d2f/dt2)`` of a function ``f(t)``: built directly as the ``Derivative`` objects that
    ``f.diff(T)`` returns (which goes through sympy's differentiation dispatch, 3 ms each)."""
    if f.args == (T,):
        return sp.Derivative(f, T, evaluate=False), sp.Derivative(f, (T, 2), evaluate=False)
    return f.diff(T), f.diff(T, 2)


@dataclass(frozen=True)
class Dependence:
    """What a user expression depends on (see :func:`dependence`).

    Each field holds the dynamicsymbols (or their derivatives) found, as a frozenset;
    ``time`` is True when ``t`` appears explicitly (not only as the argument of q(t)).
    """

    coordinates: frozenset
    rates: frozenset
    accelerations: frozenset
    inputs: frozenset
    input_rates: frozenset
    time: bool


def dependence(expr: sp.Expr, coords, inputs) -> Dependence:
    """Classify the time-dependent quantities a user expression depends on.

    Parameters
    ----------
    expr : sympy expression
        In the user's dynamicsymbols (``q(t)``, ``q(t).diff(t)``, ...).
    coords, inputs : iterable of dynamicsymbols
        The model's coordinates and inputs.

    Returns
    -------
    Dependence
        Coordinates, coordinate rates (first derivatives), accelerations (second or
        higher), inputs, input derivatives, and whether ``t`` appears explicitly.
    """
    e = sp.sympify(expr)
    cs, ins = set(coords), set(inputs)
    rates, accs, irates = set(), set(), set()
    for d in e.atoms(sp.Derivative):
        order = sum(c for v, c in d.variable_count if v == T)
        if d.expr in cs:
            (rates if order == 1 else accs).add(d)
        elif d.expr in ins:
            irates.add(d)
    hidden = e.xreplace({d: sp.Dummy() for d in e.atoms(sp.Derivative)})
    funcs = hidden.atoms(AppliedUndef)
    plain = hidden.xreplace({f: sp.Dummy() for f in funcs})
    return Dependence(
        coordinates=frozenset(funcs & cs),
        rates=frozenset(rates),
        accelerations=frozenset(accs),
        inputs=frozenset(funcs & ins),
        input_rates=frozenset(irates),
        time=plain.has(T),
    )


def _sym(prefix: str, name: str) -> sp.Symbol:
    return sp.Symbol(f"_{prefix}_{name}")


@dataclass
class SymbolTable:
    """The plain symbols standing for coordinates, inputs and their derivatives."""

    coords: tuple
    inputs: tuple
    q: dict = field(default_factory=dict)
    rates: dict = field(default_factory=dict)
    a: dict = field(default_factory=dict)
    w: dict = field(default_factory=dict)
    wd: dict = field(default_factory=dict)
    wdd: dict = field(default_factory=dict)

    @classmethod
    def for_functions(cls, coords, inputs) -> "SymbolTable":
        """Build the table for the given coordinate and input dynamicsymbols."""
        tab = cls(tuple(coords), tuple(inputs))
        for f in coords:
            n = f.func.__name__
            tab.q[f], tab.rates[f], tab.a[f] = _sym("q", n), _sym("u", n), _sym("a", n)
        for f in inputs:
            n = f.func.__name__
            tab.w[f], tab.wd[f], tab.wdd[f] = _sym("w", n), _sym("wd", n), _sym("wdd", n)
        tab._build_maps()
        return tab

    def _build_maps(self) -> None:
        fwd: dict = {}
        back: dict = {}
        for f in self.coords:
            d1, d2 = _derivatives(f)
            fwd[d2] = self.a[f]
            fwd[d1] = self.rates[f]
            fwd[f] = self.q[f]
            back[self.a[f]] = d2
            back[self.rates[f]] = d1
            back[self.q[f]] = f
        for f in self.inputs:
            d1, d2 = _derivatives(f)
            fwd[d2] = self.wdd[f]
            fwd[d1] = self.wd[f]
            fwd[f] = self.w[f]
            back[self.wdd[f]] = d2
            back[self.wd[f]] = d1
            back[self.w[f]] = f
        self._derivs = {k: v for k, v in fwd.items() if isinstance(k, sp.Derivative)}
        self._funcs = {k: v for k, v in fwd.items() if not isinstance(k, sp.Derivative)}
        self._back = back
        # rate map used by the time derivative
        rate: dict = {}
        for f in self.coords:
            rate[self.q[f]] = self.rates[f]
            rate[self.rates[f]] = self.a[f]
        for f in self.inputs:
            rate[self.w[f]] = self.wd[f]
            rate[self.wd[f]] = self.wdd[f]
        self._rate = rate
        self._accels = {self.a[f] for f in self.coords} | {self.wdd[f] for f in self.inputs}

    def to_internal(self, expr: sp.Expr, where: str = "expression") -> sp.Expr:
        """Replace dynamicsymbols and their derivatives by plain symbols."""
        e = sp.sympify(expr)
        if not e.has(AppliedUndef):
            return e
        e = e.xreplace(self._derivs).xreplace(self._funcs)
        left = e.atoms(sp.Derivative)
        if left:
            raise ModelError(f"{where}: cannot use {sorted(map(str, left))[0]} (derivatives above second order are not supported)")
        return e

    def to_user(self, expr: sp.Expr) -> sp.Expr:
        """Replace plain symbols by dynamicsymbols and their derivatives."""
        return sp.sympify(expr).xreplace(self._back)

    def time_derivative(self, expr: sp.Expr, where: str = "expression") -> sp.Expr:
        """Total time derivative D(expr) of an internal expression."""
        e = sp.sympify(expr)
        out = sp.diff(e, T) if e.has(T) else sp.S.Zero
        for s in e.free_symbols:
            if s in self._accels:
                raise ModelError(f"{where}: its time derivative would need a third derivative of {self._back.get(s, s)}")
            r = self._rate.get(s)
            if r is not None:
                out += sp.diff(e, s) * r
        return out

    # convenience views ----------------------------------------------------
    def qs(self, coords) -> list[sp.Symbol]:
        """Position symbols of the given coordinates."""
        return [self.q[c] for c in coords]

    def us(self, coords) -> list[sp.Symbol]:
        """Rate symbols of the given coordinates."""
        return [self.rates[c] for c in coords]

    def accs(self, coords) -> list[sp.Symbol]:
        """Acceleration symbols of the given coordinates."""
        return [self.a[c] for c in coords]
