"""Common-subexpression machinery of the code generator: differentiate, hoist, eliminate.

Differentiation, hoisting of parameter-only subexpressions (:class:`_Hoister`) and common
subexpression elimination run in symengine (C++; :func:`symengine.cse`) through
:class:`_SymengineOps`; a model with a function symengine cannot hold goes through the same steps
in sympy (:func:`sympy.cse`) through :class:`_SympyOps`.  :func:`eliminate` runs them and returns
the reduced expressions in the backend that reduced them: symengine's are printed from
symengine (:class:`~.printer.FastCPrinter`), without a conversion back to sympy.  (Not to be confused with
:mod:`lagrange_gen.derivation.reduce`, which reduces the *equations*: constraints, half DOF.)
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import sympy as sp

from lagrange_gen.codegen.domains import align_domains
from lagrange_gen.derivation.differentiate import HAVE_SYMENGINE, to_fast, to_sympy

if HAVE_SYMENGINE:
    import symengine as _se

__all__ = ["Reduced", "eliminate", "reduce_groups"]


@dataclass
class Reduced:
    """What :func:`eliminate` returns, in the backend of the elimination (symengine or sympy).

    Attributes
    ----------
    kdefs : list
        The constant symbols ``_k<i>`` (parameter-only subexpressions), in order.
    srep, sred : list
        Setup elimination: ``(temporary, expression)`` pairs and the reduced constants.
    rrep : list
        Runtime elimination: ``(temporary, expression)`` pairs.
    red : dict
        Group name -> reduced expressions (``A``, ``b``, ``M``, ``f``, ``out``, ``ph``, ``r``, ``fuh``).
    ops_before, ops_after : int
        Operation counts before and after hoisting and elimination.
    """

    kdefs: list
    srep: list
    sred: list
    rrep: list
    red: dict
    ops_before: int
    ops_after: int


class _NoFast(Exception):
    """An expression symengine cannot hold: generation falls back to sympy."""


class _SympyOps:
    """Expression operations of the sympy path (fallback when symengine cannot be used)."""

    fast = False
    zero = sp.S.Zero

    def conv(self, e):  # noqa: D102
        return sp.sympify(e)

    conv_diff = conv

    def symbol(self, name: str):  # noqa: D102
        return sp.Symbol(name, real=True)

    def is_symbol(self, e) -> bool:  # noqa: D102
        return bool(getattr(e, "is_Symbol", False))

    def diff(self, e, s):  # noqa: D102
        return sp.diff(e, s)

    def rebuild(self, e, args):  # noqa: D102
        if isinstance(e, sp.Piecewise):
            return sp.Piecewise(*[(a.args[0], a.args[1]) for a in args])
        return e.func(*args)

    def is_addmul(self, e) -> bool:  # noqa: D102
        return isinstance(e, (sp.Add, sp.Mul))

    def count_ops(self, exprs) -> int:  # noqa: D102
        return int(sum(sp.count_ops(e) for e in exprs if e != 0))

    def cse(self, exprs, prefix: str):  # noqa: D102
        return sp.cse(exprs, symbols=sp.numbered_symbols(prefix, real=True), order="canonical")

    def to_sympy(self, e):  # noqa: D102
        return e

    def result(self, e):
        """An expression as :func:`eliminate` returns it (sympy here; symengine's stay in symengine)."""
        return e


class _SymengineOps(_SympyOps):
    """Expression operations in symengine (C++): differentiation, hoisting, CSE, counting."""

    fast = True

    def __init__(self) -> None:
        self.zero = _se.Integer(0)
        self._memo: dict = {}
        self._memo_diff: dict = {}

    def _shell(self, e, leaf, memo: dict):
        """``e`` in symengine: its sums and products rebuilt here, every other subexpression by
        ``leaf``, each distinct one converted once (``memo``, shared by all rows).  A subexpression
        in many rows (the shared contact force of a modal rail, in each of its ``N`` rows) is then
        converted once instead of once per row."""
        r = memo.get(e)
        if r is None:
            if isinstance(e, sp.Add):
                r = _se.Add(*[self._shell(a, leaf, memo) for a in e.args])
            elif isinstance(e, sp.Mul):
                r = _se.Mul(*[self._shell(a, leaf, memo) for a in e.args])
            else:
                r = leaf(e)
            memo[e] = r
        return r

    @staticmethod
    def _leaf(e):
        try:
            r = _se.sympify(e)
        except Exception:  # a function symengine does not know
            raise _NoFast(str(e)[:80]) from None
        # a restricted branch (Hertz's b^(3/2)) selected by a condition on the same b (codegen/domains.py);
        # per distinct leaf, so the derivatives and every row that shares it inherit the aligned conditions
        return align_domains([r], True)[0]

    @staticmethod
    def _leaf_diff(e):
        r = to_fast(e)  # non-smooth functions as Piecewise: one-sided derivatives
        if not isinstance(r, _se.Basic):
            raise _NoFast(str(e)[:80])
        return align_domains([r], True)[0]

    def conv(self, e):  # noqa: D102
        return self._shell(sp.sympify(e), self._leaf, self._memo)

    def conv_diff(self, e):  # noqa: D102
        return self._shell(sp.sympify(e), self._leaf_diff, self._memo_diff)

    def symbol(self, name: str):  # noqa: D102
        return _se.Symbol(name)

    def is_symbol(self, e) -> bool:  # noqa: D102
        return isinstance(e, _se.Symbol)

    def diff(self, e, s):  # noqa: D102
        d = e.diff(s)
        if d.atoms(_se.Derivative, _se.Subs):  # derivatives of steps: resolved in sympy
            d = self.conv_diff(to_sympy(d))
        return d

    def rebuild(self, e, args):  # noqa: D102
        if isinstance(e, _se.Piecewise):
            return _se.Piecewise(*zip(args[::2], args[1::2]))
        if type(e).__name__ == "PyFunction":  # a sympy function symengine wraps (e.g. a contact table)
            return _se.sympify(e._sympy_().func(*[sp.sympify(a) for a in args]))
        return type(e)(*args)

    def is_addmul(self, e) -> bool:  # noqa: D102
        return isinstance(e, (_se.Add, _se.Mul))

    def count_ops(self, exprs) -> int:  # noqa: D102
        exprs = [e for e in exprs if e != 0]
        return int(_se.count_ops(*exprs)) if exprs else 0

    def cse(self, exprs, prefix: str):  # noqa: D102
        return _se.cse(list(exprs))

    def to_sympy(self, e):  # noqa: D102
        if isinstance(e, _se.Integer):  # the zeros of a large mass matrix: no round trip through sympify
            return sp.Integer(int(e))
        return sp.sympify(e)


class _Hoister:
    """Replace maximal parameter-only subexpressions by constants ``_k<i>`` (either backend)."""

    def __init__(self, params: Iterable, ops: _SympyOps) -> None:
        self.P = frozenset(params)
        self.ops = ops
        self.defs: dict = {}
        self.memo: dict = {}
        self.kind: dict = {}

    def _kind(self, e) -> int:
        """0: no symbols, 1: parameters only, 2: depends on the state, inputs or time."""
        k = self.kind.get(e)
        if k is None:
            if not e.args:
                k = (1 if e in self.P else 2) if self.ops.is_symbol(e) else 0
            else:
                k = max(self._kind(a) for a in e.args)
            self.kind[e] = k
        return k

    def _const(self, e):
        # a Piecewise's (expression, condition) pairs and its conditions stay in place: a pair or a
        # boolean hoisted into a parameter-only temporary would leave the Piecewise without its structure
        if not e.args or self._kind(e) == 0 or isinstance(e, _NO_HOIST):
            return e
        s = self.defs.get(e)
        if s is None:
            s = self.ops.symbol(f"_k{len(self.defs)}")
            self.defs[e] = s
        return s

    def __call__(self, e):
        if not e.args:
            return e
        r = self.memo.get(e)
        if r is not None:
            return e if r is _SAME else r
        k = self._kind(e)
        args = e.args
        if k == 0:
            r = e
        elif k == 1:
            r = self._const(e)
        elif self.ops.is_addmul(e):
            cargs = [a for a in args if self._kind(a) < 2]
            vargs = [a for a in args if self._kind(a) == 2]
            new = [self(a) for a in vargs]
            if len(cargs) <= 1 and all(not c.args for c in cargs) and all(a is b for a, b in zip(new, vargs)):
                r = e
            else:
                r = e.func(*(([self._const(e.func(*cargs))] if cargs else []) + new))
        else:
            new = [self(a) for a in args]
            r = e if all(a is b for a, b in zip(new, args)) else self.ops.rebuild(e, new)
        self.memo[e] = _SAME if r is e else r
        return r


_SAME = object()

#: sympy objects never hoisted as parameter-only temporaries (see ``_Hoister._const``)
_NO_HOIST = (sp.logic.boolalg.Boolean, sp.functions.elementary.piecewise.ExprCondPair)


def eliminate(ops: _SympyOps, groups: dict, jac: dict | None, params: list, nf: int, cse: bool) -> "Reduced":
    """Differentiate, hoist and eliminate common subexpressions in the backend ``ops``.

    Parameters
    ----------
    ops : _SympyOps
        The expression backend (:class:`_SymengineOps` or :class:`_SympyOps`).
    groups : dict
        Group name -> list of sympy expressions (``A``, ``b``, ``M``, ``f``, ``out``).
    jac : dict or None
        What the Jacobian pieces need (``fh``, ``xs``, ``uh``, ``af``, ``m_state``); None: no Jacobian.
    params : list
        Parameter symbols (sympy).
    nf : int
        Number of coordinates with inertia.
    cse : bool
        Eliminate common subexpressions (one CSE over all state-dependent groups, one over
        the parameter constants).

    Returns
    -------
    Reduced
        In the backend of ``ops``: the constants, the setup and runtime eliminations and the reduced groups
        (``ph``, ``r``, ``fuh`` added: the Jacobian pieces).
    """
    bg = {k: [ops.conv(e) for e in v] for k, v in groups.items()}
    bg["ph"], bg["r"], bg["fuh"] = [], [], []
    if jac is not None:
        diff = ops.diff
        F = [ops.conv_diff(e) for e in groups["f"]]
        FH = [ops.conv_diff(e) for e in jac["fh"]]
        MB = [ops.conv_diff(e) for e in groups["M"]]
        xs = [ops.conv(s) for s in jac["xs"]]
        uh = [ops.conv(s) for s in jac["uh"]]
        af = [ops.conv(s) for s in jac["af"]]
        nq = len(xs) - nf
        bg["ph"] = [diff(e, s) for e in FH for s in xs]
        for r in range(nf):
            for cidx, s in enumerate(xs):
                e = diff(F[r], s)
                if jac["m_state"] and cidx < nq:
                    for j in range(nf):
                        if MB[r * nf + j] != 0:
                            e = e - diff(MB[r * nf + j], s) * af[j]
                bg["r"].append(e)
            bg["fuh"].extend(diff(F[r], s) for s in uh)
    order = list(bg)
    ops_before = sum(ops.count_ops(v) for v in bg.values())

    hoist = _Hoister([ops.conv(p) for p in params], ops)
    flat = [hoist(e) for k in order for e in bg[k]]
    kexprs = list(hoist.defs)
    srep, sred = ops.cse(kexprs, "_s") if cse and kexprs else ([], kexprs)
    rrep, rred = ops.cse(flat, "_v") if cse and flat else ([], flat)
    ops_after = (ops.count_ops(sred) + ops.count_ops([e for _, e in srep]) + ops.count_ops(rred)
                 + ops.count_ops([e for _, e in rrep]))
    sy = ops.result
    red: dict = {}
    pos = 0
    for k in order:
        red[k] = [sy(e) for e in rred[pos:pos + len(bg[k])]]
        pos += len(bg[k])
    return Reduced(kdefs=[sy(s) for s in hoist.defs.values()], srep=[(sy(a), sy(e)) for a, e in srep],
                   sred=[sy(e) for e in sred], rrep=[(sy(a), sy(e)) for a, e in rrep], red=red,
                   ops_before=ops_before, ops_after=ops_after)


def reduce_groups(groups: dict, jac: dict | None, params: list, nf: int, cse: bool, syms: list) -> tuple[Reduced, bool]:
    """:func:`eliminate` in symengine if it can hold every expression, else in sympy.

    ``syms`` are all the symbols of the equations; symengine is used only when their names are
    distinct (its symbols carry no assumptions).  Returns the result and whether symengine ran.
    """
    if HAVE_SYMENGINE and len({s.name for s in syms}) == len(set(syms)):
        try:
            return eliminate(_SymengineOps(), groups, jac, params, nf, cse), True
        except _NoFast:
            pass
    return eliminate(_SympyOps(), groups, jac, params, nf, cse), False
