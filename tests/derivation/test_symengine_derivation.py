"""The derivation through symengine (its build speed): the symengine paths give what the sympy paths gave.

- the mass check evaluates ``M`` by symengine (``_FastMatrix``): the same numbers as the sympy
  substitution, ``None`` where an entry is complex, and the same errors;
- ``to_sympy(expr, memo)`` converts shared subexpressions once: equal to a plain conversion;
- the symbol table's derivative objects are the ones ``f.diff(t)`` gives;
- the half-DOF linearity check differentiates in symengine, with the sympy fallback for steps.
"""
from __future__ import annotations

import importlib

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen.derivation.differentiate import to_sympy
from lagrange_gen.definition.symbolic import T, SymbolTable

R = importlib.import_module("lagrange_gen.derivation.reduce")
se = pytest.importorskip("symengine")


def _full_mass(eom):
    half = set(eom.half_dof)
    full = [i for i in range(eom.n) if eom.q[i] not in half]
    return eom.mass.extract(full, full)


@pytest.mark.parametrize("key", ["double_pendulum", "quarter_car"])
def test_fast_mass_matrix_matches_sympy_substitution(key, eoms):
    eom = eoms(key)
    M = _full_mass(eom)
    fast = R._FastMatrix.make(M)
    assert fast is not None
    for seed in (1, 2):
        pt = R._generic_point(eom, seed)
        slow = R._real_matrix(eom, M, pt)
        np.testing.assert_allclose(R._real_matrix(eom, M, pt, fast), slow, rtol=1e-13, atol=1e-13 * np.abs(slow).max())


def test_fast_mass_matrix_none_where_complex():
    x, a = sp.symbols("x a")
    M = sp.Matrix([[sp.sqrt(x), 0], [0, a]])
    fast = R._FastMatrix.make(M)

    class _E:  # the two attributes _real_matrix reads
        defaults = {a: 2.0}

    assert R._real_matrix(_E, M, {x: -1.0}, fast) is None and R._real_matrix(_E, M, {x: -1.0}) is None
    np.testing.assert_allclose(R._real_matrix(_E, M, {x: 4.0}, fast), [[2.0, 0.0], [0.0, 2.0]])


def test_negative_mass_still_named_by_the_fast_check():
    m = lg.Model("neg_mass_fast")
    mass = m.parameter("mass", -2.0)
    x = m.coordinate("x")
    m.kinetic_energy = mass * x.diff(m.t) ** 2 / 2
    m.element("spring", deflection=x, stiffness=m.parameter("k", 10.0))
    with pytest.raises(lg.DerivationError, match="mass"):
        lg.derive(m)


def test_to_sympy_with_memo_equals_plain_conversion(eoms):
    eom = eoms("double_pendulum")
    exprs = [se.sympify(e) for e in list(eom.forcing) + list(eom.mass)]
    memo: dict = {}
    a = [to_sympy(e, memo) for e in exprs]
    b = [to_sympy(e) for e in exprs]
    assert a == b and len(memo) > len(exprs)
    y = sp.Symbol("y")
    assert to_sympy(se.sympify(sp.atan2(y, 2) * sp.Abs(y) + sp.sign(y) ** 2), {}) == sp.atan2(y, 2) * sp.Abs(y) + sp.sign(y) ** 2


def test_symbol_table_derivatives_are_those_of_diff():
    from sympy.physics.vector import dynamicsymbols

    q, w = dynamicsymbols("qq ww")
    tab = SymbolTable.for_functions([q], [w])
    for f in (q, w):
        assert f.diff(T) in tab._derivs and f.diff(T, 2) in tab._derivs
    e = tab.to_internal(q.diff(T, 2) + 3 * q.diff(T) * w.diff(T))
    assert e == tab.a[q] + 3 * tab.rates[q] * tab.wd[w]


def _half_dof(law):
    m = lg.Model("half_law")
    k, c = m.parameters(k=100.0, c=5.0)
    mass = m.parameter("mass", 1.0)
    z, zh = m.coordinates("z zh")
    m.kinetic_energy = mass * z.diff(m.t) ** 2 / 2
    m.element("spring", deflection=z - zh, stiffness=k)
    m.element("damper", deflection=zh, damping=c, force=law)
    return m


def test_half_dof_nonlinear_in_its_rate_is_an_error():
    with pytest.raises(lg.ModelError, match="nonlinear in"):
        lg.derive(_half_dof(lambda d, v: 2.0 * v ** 3))


def test_half_dof_linear_in_its_rate_with_a_step_is_accepted():
    # an equation with pieces is differentiated by sympy (symengine leaves Piecewise((0, c), (0, True)))
    eom = lg.derive(_half_dof(lambda d, v: 3.0 * v * sp.sign(d) ** 2 + sp.Abs(d)))
    assert [c.func.__name__ for c in eom.half_dof] == ["zh"]
