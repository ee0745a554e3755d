"""Conditions of restricted branches read the value their branch is restricted on (lagrange_gen/codegen/domains.py).

Hertz's ``C_H max(0, d)^(3/2)`` reaches the code generator as ``Piecewise((0, 0 <= a), (C_H b^(3/2),
True))`` with ``b = -a``: two sums computed with different roundings.  After :func:`align_domains`
the condition is ``b <= 0`` on the base itself, so after the elimination the power's base and the
condition are one temporary (issue 26: a located restart with ``|d|`` at round-off gave
``pow(-1e-20, 1.5)``, a NaN rate).  No compilation here.
"""
from __future__ import annotations

import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen.codegen.domains import align_domains
from lagrange_gen.codegen.sections import module_spec
from _contact_models import plate_contact_model

se = pytest.importorskip("symengine")


def _restricted_pairs(e):
    """``(base, condition)`` of every branch of every Piecewise of ``e`` holding a non-integer power."""
    out = []
    for pw in e.atoms(se.Piecewise):
        a = pw.args
        conds = a[1::2]
        for ex in a[::2]:
            for p in ex.atoms(se.Pow):
                if isinstance(p.args[1], se.Rational) and not isinstance(p.args[1], se.Integer):
                    out.append((p.args[0], conds))
    return out


def test_condition_is_rewritten_over_the_base():
    x, y, z, c = se.symbols("x y z c")
    a = x + se.Rational(7, 10) * y - z          # the condition's sum
    b = z - x - se.Rational(7, 10) * y          # the base: -a, another sum
    pw = se.Piecewise((0, se.Le(0, a)), (c * b ** se.Rational(3, 2), True))
    (out,) = align_domains([pw + x], True)
    (new,) = out.atoms(se.Piecewise)
    assert new.args[1] == se.Le(b, 0)           # 0 <= a  <=>  b <= 0, on the base itself
    assert new.args[2] == pw.args[2]
    # the same relation: equal values on both sides of the switch
    for vals in ({x: 0.1, y: 0.2, z: 0.5}, {x: 0.4, y: 0.2, z: 0.1}, {x: 0.1, y: 0.0, z: 0.1}):
        v = {**vals, c: 3.0}
        assert float(out.subs(v)) == pytest.approx(float((pw + x).subs(v)), rel=1e-15)
    # a log argument and a strict relation: a < 0 with a = b  ->  b < 0
    pl = se.Piecewise((se.log(a), se.Lt(0, a)), (0, True))
    (new,) = align_domains([pl], True)[0].atoms(se.Piecewise)
    assert new.args[1] == se.Lt(0, a)           # already on the argument: unchanged
    pl2 = se.Piecewise((se.log(b), se.Lt(a, 0)), (0, True))
    (new,) = align_domains([pl2], True)[0].atoms(se.Piecewise)
    assert new.args[1] == se.Lt(0, b)           # a < 0  <=>  0 < b


def test_unrelated_conditions_and_the_sympy_path_are_left_as_they_are():
    x, y = se.symbols("x y")
    pw = se.Piecewise((0, se.Le(0, 2 * x - y)), ((y - x) ** se.Rational(3, 2), True))  # 2x - y is not +-(y - x)
    assert align_domains([pw], True)[0] == pw
    assert align_domains([x + 1], True)[0] == x + 1
    sx = sp.Symbol("x", real=True)
    e = sp.Piecewise((0, sx <= 0), (sx ** sp.Rational(3, 2), True))
    assert align_domains([e], False) == [e]


def test_emitted_hertz_branch_reads_its_condition_on_the_powers_base():
    """In the reduced rhs and Jacobian of a Hertz model every power's base is the condition's temporary."""
    eom = lg.derive(plate_contact_model())
    _, red = module_spec(eom, cse=True, jacobian=True, key="rb")
    exprs = [e for _, e in red.rrep] + [e for v in red.red.values() for e in v]
    defs = dict(red.rrep)
    pairs = [pc for e in exprs if isinstance(e, se.Basic) for pc in _restricted_pairs(e)]
    assert pairs, "the Hertz branch was not found in the reduced expressions"

    def relationals(c, depth=0):
        """The relationals of condition ``c``, through the temporaries the elimination named."""
        if c in (se.true, se.false) or depth > 4:
            return set()
        if isinstance(c, (se.LessThan, se.StrictLessThan)) and not (c.args[0] in defs or c.args[1] in defs and
                                                                     c.args[1] in (se.true, se.false)):
            out = {c}
        else:
            out = c.atoms(se.LessThan, se.StrictLessThan) if not isinstance(c, se.Symbol) else set()
        for s_ in c.free_symbols:
            if s_ in defs and not isinstance(defs[s_], (se.Add, se.Mul, se.Pow)):
                out |= relationals(defs[s_], depth + 1)
        return out

    for base, conds in pairs:
        rels = set().union(*(relationals(c) for c in conds))
        assert any(base in r.args for r in rels), f"pow base {base} not compared in {conds} ({rels})"
