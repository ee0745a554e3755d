"""Derivation against hand-derived equations and sympy.physics.mechanics' LagrangesMethod."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from sympy.physics.mechanics import LagrangesMethod

import lagrange_gen as lg


def _zero(expr) -> bool:
    return sp.simplify(sp.expand_trig(sp.expand(expr))) == 0


def _user_lagranges(model: lg.Model):
    """LagrangesMethod on the same energies (conservative part), as M(q) q'' = f."""
    L = model.kinetic_energy - model.potential_energy
    lm = LagrangesMethod(L, list(model.q))
    lm.form_lagranges_equations()
    return lm.mass_matrix, lm.forcing


def test_simple_pendulum_matches_hand_and_lagranges_method():
    m = lg.Model("pendulum")
    t = m.t
    mass, l, g = m.parameters(mass=2.0, l=0.7, g=9.81)
    th = m.coordinates("theta")
    x, y = l * sp.sin(th), -l * sp.cos(th)
    m.kinetic_energy = mass * (x.diff(t) ** 2 + y.diff(t) ** 2) / 2
    m.potential_energy = mass * g * y
    eom = lg.derive(m)
    assert sp.simplify(eom.full_mass_matrix()[0, 0] - mass * l**2) == 0
    assert _zero(eom.full_forcing()[0] + mass * g * l * sp.sin(th))
    Mlm, flm = _user_lagranges(m)
    assert _zero(eom.full_mass_matrix()[0, 0] - Mlm[0, 0])
    assert _zero(eom.full_forcing()[0] - flm[0])
    # linearisation: m l^2 th'' + m g l th = 0
    assert eom.M[0, 0] == mass * l**2
    assert sp.simplify(eom.K[0, 0] - mass * g * l) == 0
    assert eom.C[0, 0] == 0


def test_double_pendulum_exact_nonlinear_equations():
    m = lg.Model("double_pendulum")
    t = m.t
    m1, m2, l1, l2, g = m.parameters(m1=1.0, m2=0.5, l1=1.0, l2=0.8, g=9.81)
    a, b = m.coordinates("a b")
    x1, y1 = l1 * sp.sin(a), -l1 * sp.cos(a)
    x2, y2 = x1 + l2 * sp.sin(b), y1 - l2 * sp.cos(b)
    m.kinetic_energy = (m1 * (x1.diff(t) ** 2 + y1.diff(t) ** 2) + m2 * (x2.diff(t) ** 2 + y2.diff(t) ** 2)) / 2
    m.potential_energy = m1 * g * y1 + m2 * g * y2
    eom = lg.derive(m)
    M = eom.full_mass_matrix()
    f = eom.full_forcing()
    ad, bd = a.diff(t), b.diff(t)
    # hand-derived (any mechanics textbook)
    M_hand = sp.Matrix([[(m1 + m2) * l1**2, m2 * l1 * l2 * sp.cos(a - b)], [m2 * l1 * l2 * sp.cos(a - b), m2 * l2**2]])
    f_hand = sp.Matrix([
        -m2 * l1 * l2 * bd**2 * sp.sin(a - b) - (m1 + m2) * g * l1 * sp.sin(a),
        m2 * l1 * l2 * ad**2 * sp.sin(a - b) - m2 * g * l2 * sp.sin(b),
    ])
    for i in range(2):
        assert _zero(f[i] - f_hand[i])
        for j in range(2):
            assert _zero(M[i, j] - M_hand[i, j])
    Mlm, flm = _user_lagranges(m)
    assert all(_zero(e) for e in (M - Mlm))
    assert all(_zero(e) for e in (f - flm))


def test_mass_spring_damper_chain():
    m = lg.Model("chain")
    t = m.t
    n = 4
    xs = m.coordinates(" ".join(f"x{i}" for i in range(n)))
    ms = m.parameters(**{f"m{i}": 1.0 + i for i in range(n)})
    ks = m.parameters(**{f"k{i}": 100.0 * (i + 1) for i in range(n)})
    cs = m.parameters(**{f"c{i}": 0.5 * (i + 1) for i in range(n)})
    m.kinetic_energy = sum(mi * x.diff(t) ** 2 for mi, x in zip(ms, xs)) / 2
    m.element("e0", xs[0], stiffness=ks[0], damping=cs[0])
    for i in range(1, n):
        m.element(f"e{i}", xs[i] - xs[i - 1], stiffness=ks[i], damping=cs[i])
    eom = lg.derive(m)
    K = sp.zeros(n, n)
    C = sp.zeros(n, n)
    for i in range(n):
        K[i, i] += ks[i]
        C[i, i] += cs[i]
        if i:
            K[i - 1, i - 1] += ks[i]
            K[i - 1, i] -= ks[i]
            K[i, i - 1] -= ks[i]
            C[i - 1, i - 1] += cs[i]
            C[i - 1, i] -= cs[i]
            C[i, i - 1] -= cs[i]
    assert eom.M == sp.diag(*ms)
    assert sp.simplify(eom.K - K) == sp.zeros(n, n)
    assert sp.simplify(eom.C - C) == sp.zeros(n, n)
    assert eom.is_linear()


def test_rigid_bar_on_two_springs():
    m = lg.Model("bar")
    t = m.t
    mass, J, k1, k2, l1, l2 = m.parameters(mass=1200.0, J=1500.0, k1=3.0e4, k2=3.5e4, l1=1.2, l2=1.5)
    z, th = m.coordinates("z th")
    w1, w2 = m.inputs("w1 w2")
    m.kinetic_energy = (mass * z.diff(t) ** 2 + J * th.diff(t) ** 2) / 2
    m.element("front", z - l1 * th - w1, stiffness=k1)
    m.element("rear", z + l2 * th - w2, stiffness=k2)
    eom = lg.derive(m)
    K_hand = sp.Matrix([[k1 + k2, k2 * l2 - k1 * l1], [k2 * l2 - k1 * l1, k1 * l1**2 + k2 * l2**2]])
    assert sp.simplify(eom.K - K_hand) == sp.zeros(2, 2)
    assert eom.M == sp.diag(mass, J)
    Q_hand = sp.Matrix([k1 * w1 + k2 * w2, -k1 * l1 * w1 + k2 * l2 * w2])
    assert sp.simplify(eom.Q - Q_hand) == sp.zeros(2, 1)
    # against LagrangesMethod with the springs written as potential energy
    L = m.kinetic_energy - (k1 * (z - l1 * th - w1) ** 2 + k2 * (z + l2 * th - w2) ** 2) / 2
    lm = LagrangesMethod(L, [z, th])
    lm.form_lagranges_equations()
    assert sp.simplify(eom.full_forcing() - lm.forcing) == sp.zeros(2, 1)


def test_output_with_acceleration_and_element_force():
    m = lg.Model("qc")
    t = m.t
    ms, ks, cs = m.parameters(ms=300.0, ks=2.0e4, cs=1.0e3)
    z = m.coordinates("z")
    w = m.inputs("w")
    m.output("f_spring", m.force_of("spring"))  # element declared later: allowed
    m.kinetic_energy = ms * z.diff(t) ** 2 / 2
    m.element("spring", z - w, stiffness=ks, damping=cs)
    m.output("acc", z.diff(t, 2))
    eom = lg.derive(m)
    tab = eom.table
    assert sp.simplify(tab.to_user(eom.outputs["f_spring"]) - (ks * (z - w) + cs * (z.diff(t) - w.diff(t)))) == 0
    assert tab.to_user(eom.outputs["acc"]) == z.diff(t, 2)


def test_nonlinear_element_law_and_load():
    m = lg.Model("nl")
    t = m.t
    mass, k3, F0 = m.parameters(mass=2.0, k3=5.0e3, F0=10.0)
    x = m.coordinates("x")
    m.kinetic_energy = mass * x.diff(t) ** 2 / 2
    m.element("cubic", x, force=lambda d, v: k3 * d**3)
    m.load("push", along=2 * x, force=F0 * sp.cos(t))
    eom = lg.derive(m)
    assert sp.simplify(eom.full_forcing()[0] - (-k3 * x**3 + 2 * F0 * sp.cos(t))) == 0
    assert eom.K[0, 0] == 0
    assert not eom.is_linear()


def test_units_are_converted_once_to_si():
    m = lg.Model("units")
    ks = m.parameter("ks", 461.6, unit="N/mm")
    cs = m.parameter("cs", 30.0, unit="kN*s/m")
    (J,) = m.parameters(J=(687231.0, "kg*m**2"))
    a = m.parameter("a", 90.0, unit="deg")
    L = m.parameter("L", 1500.0, unit="mm")
    d = m.defaults
    assert d[ks] == pytest.approx(461600.0)
    assert d[cs] == pytest.approx(30000.0)
    assert d[J] == pytest.approx(687231.0)
    assert d[a] == pytest.approx(np.pi / 2)
    assert d[L] == pytest.approx(1.5)
    assert m.parameter_info["ks"].unit == "N/mm"


def test_return_conventions_follow_sympy_symbols():
    m = lg.Model("conv")
    one = m.coordinates("a")
    two = m.coordinates("b c")
    assert not isinstance(one, tuple) and isinstance(two, tuple) and len(two) == 2
    (p,) = m.parameters(p=1.0)
    assert isinstance(p, sp.Symbol)
    assert isinstance(m.parameter("r", 2.0), sp.Symbol)
    u1 = m.inputs("u1")
    assert not isinstance(u1, tuple)
    assert m.q == (one,) + two
