"""Conditions of restricted branches read the very value the branch is restricted on (code generation).

A law such as Hertz's ``C_H max(0, d)^(3/2)`` reaches the code generator as
``Piecewise((0, 0 <= a), (C_H b^(3/2), True))`` with ``b = -a`` mathematically, but ``a`` and ``b``
are two different sums (sympy and symengine normalise the sign of a relational, not of a power's
base), so the compiled code computes them with different roundings.  Where the state sits on the
switch itself, as it does at every restart after a located event (``|d|`` a few round-offs), the
condition can say "contact" (``a < 0``) while the computed base is ``b = -1e-20``: the branch
evaluates ``pow(-1e-20, 1.5)``, a NaN, and the run stops with "the rate of ... became non-finite"
(issue 26, the seed-003 coach at 60 m/s).

:func:`align_domains` rewrites, in every ``Piecewise``, each relational ``lhs REL rhs`` of a
condition with ``lhs - rhs = -b`` as ``0 REL b`` and with ``lhs - rhs = b`` as ``b REL 0``, where
``b`` is a restricted argument of one of the branches: the base of a non-integer power or the
argument of a ``log``.  The condition then compares the same expression, hence after the common
subexpression elimination the same computed number, that the branch takes the power or the
logarithm of: a branch selected by ``0 < b`` (or by ``b <= 0`` failing) is evaluated only where the
computed ``b`` is in its domain.  The rewrite is exact (the same relation of the same mathematical
quantity), so results away from the switch change by round-off only (the elimination groups the
sums anew).

Only the symengine backend holds relationals as built (sympy re-normalises their sign whenever a
``Piecewise`` is rebuilt), so the rewrite is applied there; the sympy fallback path is unchanged.
"""
from __future__ import annotations

from lagrange_gen.derivation.differentiate import HAVE_SYMENGINE

if HAVE_SYMENGINE:
    import symengine as _se

__all__ = ["align_domains"]


def _restricted(e) -> list:
    """The restricted arguments of ``e``: bases of non-integer powers and ``log`` arguments (not numbers)."""
    out = []
    for p in e.atoms(_se.Pow):
        b, x = p.args
        if isinstance(x, _se.Integer) or not isinstance(x, (_se.Rational, _se.RealDouble)):
            continue
        if isinstance(x, _se.RealDouble) and float(x).is_integer():
            continue
        if not b.is_Number:
            out.append(b)
    out += [f.args[0] for f in e.atoms(_se.log) if not f.args[0].is_Number]
    return out


def _aligned_relational(r, bases: list, memo: dict):
    """``r`` (``lhs REL rhs``) rewritten over the restricted argument ``b`` it compares with zero, or ``r``."""
    lhs, rhs = r.args
    a = lhs - rhs
    fa = a.free_symbols
    for b in bases:
        if b.free_symbols != fa:
            continue
        key = (a, b)
        s = memo.get(key)
        if s is None:
            s = memo[key] = 1 if _se.expand(a - b) == 0 else (-1 if _se.expand(a + b) == 0 else 0)
        if s == 1:
            return type(r)(b, 0)   # a REL 0 with a = b
        if s == -1:
            return type(r)(0, b)   # a REL 0 with a = -b  <=>  0 REL b
    return r


def _aligned_piecewise(pw, done: dict, memo: dict):
    """``pw`` with the relationals of its conditions over its branches' restricted arguments."""
    args = list(pw.args)
    if done:
        args = [a.xreplace(done) for a in args]  # nested Piecewise already aligned
    exprs, conds = args[::2], args[1::2]
    bases = [b for e in exprs for b in _restricted(e)]
    if not bases:
        return None
    new_conds = []
    changed = False
    for c in conds:
        if c in (_se.true, _se.false):
            new_conds.append(c)
            continue
        rels = c.atoms(_se.LessThan, _se.StrictLessThan) if not isinstance(c, (_se.LessThan, _se.StrictLessThan)) \
            else {c}
        rep = {}
        for r in rels:
            nr = _aligned_relational(r, bases, memo)
            if nr is not r and nr != r:
                rep[r] = nr
        if rep:
            changed = True
            c = rep[c] if c in rep else c.xreplace(rep)
        new_conds.append(c)
    if not changed and args == list(pw.args):
        return None
    return _se.Piecewise(*zip(exprs, new_conds))


def align_domains(exprs: list, fast: bool) -> list:
    """The expressions ``exprs`` with every restricted branch's condition read on its restricted argument.

    Parameters
    ----------
    exprs : list
        Expressions of the elimination backend (symengine when ``fast``).
    fast : bool
        Whether they are symengine expressions; sympy ones are returned unchanged (module docstring).

    Returns
    -------
    list
        The rewritten expressions (the same objects where nothing changed): in each ``Piecewise``
        a relational ``lhs REL rhs`` of a condition, with ``lhs - rhs = +-b`` for ``b`` the base
        of a non-integer power or a ``log`` argument in one of its branches, becomes ``b REL 0``
        (``+``) or ``0 REL b`` (``-``).
    """
    if not fast or not HAVE_SYMENGINE:
        return list(exprs)
    done: dict = {}     # Piecewise -> aligned (shared by all expressions: the rows share their contact laws)
    seen: set = set()
    memo: dict = {}
    out = []
    for e in exprs:
        pws = e.atoms(_se.Piecewise) if isinstance(e, _se.Basic) and not e.is_Number else set()
        new = [p for p in pws if p not in seen]
        for p in sorted(new, key=lambda q: _se.count_ops(q)):  # inner ones first
            seen.add(p)
            r = _aligned_piecewise(p, done, memo)
            if r is not None:
                done[p] = r
        rep = {p: done[p] for p in pws if p in done}
        out.append(e.xreplace(rep) if rep else e)
    return out
