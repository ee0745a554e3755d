"""Vehicle-level checks: natural frequencies, a wheelset's critical speed, constraints, decoupling, half DOF."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.linalg import eig, eigh

import lagrange_gen as lg
from _vehicle_models import wheelset


def _num(eom, mat, **over):
    vals = dict(eom.defaults)
    by = {p.name: p for p in eom.params}
    vals.update({by[k]: v for k, v in over.items()})
    return np.array(mat.subs(vals).evalf(), dtype=float)


def vertical_vehicle() -> lg.Model:
    m = lg.Model("vertical_vehicle")
    t = m.t
    mc, Jc, mb, Jb = m.parameters(mc=32000.0, Jc=(1.9e6, "kg*m**2"), mb=2600.0, Jb=(1800.0, "kg*m**2"))
    ks, cs = m.parameters(ks=(300.0, "kN/m"), cs=(20.0, "kN*s/m"))
    kp, cp = m.parameters(kp=(1.2, "MN/m"), cp=(10.0, "kN*s/m"))
    lc, lw = m.parameters(lc=9.5, lw=1.25)
    zc, thc, z1, th1, z2, th2 = m.coordinates("z_c theta_c z_b1 theta_b1 z_b2 theta_b2")
    w = m.inputs("w1 w2 w3 w4")
    m.kinetic_energy = (mc * zc.diff(t) ** 2 + Jc * thc.diff(t) ** 2 + mb * (z1.diff(t) ** 2 + z2.diff(t) ** 2)
                        + Jb * (th1.diff(t) ** 2 + th2.diff(t) ** 2)) / 2
    m.element("sec1", zc + lc * thc - z1, stiffness=2 * ks, damping=2 * cs)
    m.element("sec2", zc - lc * thc - z2, stiffness=2 * ks, damping=2 * cs)
    for k, (zb, thb, sgn, wi) in enumerate([(z1, th1, 1, w[0]), (z1, th1, -1, w[1]), (z2, th2, 1, w[2]), (z2, th2, -1, w[3])]):
        m.element(f"prim{k + 1}", zb + sgn * lw * thb - wi, stiffness=2 * kp, damping=2 * cp)
    return m


def test_vertical_vehicle_natural_frequencies_against_hand_assembled_matrices():
    m = vertical_vehicle()
    eom = lg.derive(m)
    d = {s.name: v for s, v in m.defaults.items()}
    mc, Jc, mb, Jb = d["mc"], d["Jc"], d["mb"], d["Jb"]
    ks, kp, lc, lw = 2 * d["ks"], 2 * d["kp"], d["lc"], d["lw"]
    # hand-assembled (order z_c, theta_c, z_b1, theta_b1, z_b2, theta_b2)
    M = np.diag([mc, Jc, mb, Jb, mb, Jb])
    K = np.zeros((6, 6))
    K[0, 0] = 2 * ks
    K[1, 1] = 2 * ks * lc**2
    K[0, 2] = K[2, 0] = -ks
    K[0, 4] = K[4, 0] = -ks
    K[1, 2] = K[2, 1] = -ks * lc
    K[1, 4] = K[4, 1] = ks * lc
    K[2, 2] = K[4, 4] = ks + 2 * kp
    K[3, 3] = K[5, 5] = 2 * kp * lw**2
    w_hand = np.sqrt(eigh(K, M, eigvals_only=True)) / (2 * np.pi)
    w_eom = np.sqrt(eigh(_num(eom, eom.K), _num(eom, eom.M), eigvals_only=True)) / (2 * np.pi)
    np.testing.assert_allclose(w_eom, w_hand, rtol=1e-12)
    # physically sensible: body bounce around 0.4-1.2 Hz, bogie modes above 5 Hz
    assert 0.3 < w_hand[0] < 1.5 and w_hand[-1] > 5.0
    # physics invariants: M, K symmetric positive definite
    Mn = _num(eom, eom.M)
    assert np.allclose(Mn, Mn.T) and np.all(np.linalg.eigvalsh(Mn) > 0)


def _max_real(eom, V):
    M, C, K = (_num(eom, X, V=V) for X in (eom.M, eom.C, eom.K))
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    return np.linalg.eigvals(A).real.max()


def test_wheelset_critical_speed_against_routh_hurwitz():
    m = wheelset()
    eom = lg.derive(m)
    assert not eom.K.is_symmetric()  # creep stiffness is unsymmetric
    d = {s.name: v for s, v in m.defaults.items()}
    mw, Iw, ky, kp = d["mw"], d["Iw"], d["ky"], d["kpsi"]
    alpha, beta = 2 * d["f11"], 2 * d["f22"] * d["b"] ** 2  # C = diag(alpha, beta) / V
    a0 = ky * kp + 4 * d["f11"] * d["f22"] * d["lam"] * d["b"] / d["r0"]
    A = mw * kp + Iw * ky
    s1 = mw * beta + Iw * alpha
    s2 = alpha * kp + beta * ky
    # Hurwitz determinant a3 a2 a1 - a4 a1^2 - a3^2 a0 = 0 of det(M s^2 + C s + K), solved for V^2
    Vc = np.sqrt(s1 * s2 * alpha * beta / (s1**2 * a0 + mw * Iw * s2**2 - s1 * s2 * A))
    lo, hi = 1.0, 500.0
    assert _max_real(eom, lo) < 0 < _max_real(eom, hi)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _max_real(eom, mid) < 0 else (lo, mid)
    assert 0.5 * (lo + hi) == pytest.approx(Vc, rel=1e-8)


def test_side_frame_on_mean_of_wheelsets():
    m = lg.Model("side_frame")
    t = m.t
    mw, ms, k = m.parameters(mw=1200.0, ms=400.0, k=1.0e6)
    z1, z2, zs = m.coordinates("z_w1 z_w2 z_s")
    m.constrain(zs, (z1 + z2) / 2)
    m.kinetic_energy = (mw * z1.diff(t) ** 2 + mw * z2.diff(t) ** 2 + ms * zs.diff(t) ** 2) / 2
    m.element("spring", zs, stiffness=k)
    m.output("acc_side", zs.diff(t, 2))
    eom = lg.derive(m)
    assert eom.q == (z1, z2)
    assert [r.coordinate for r in eom.removed] == [zs]
    assert sp.simplify(eom.M - sp.Matrix([[mw + ms / 4, ms / 4], [ms / 4, mw + ms / 4]])) == sp.zeros(2, 2)
    assert sp.simplify(eom.K - k / 4 * sp.ones(2, 2)) == sp.zeros(2, 2)
    assert sp.simplify(eom.table.to_user(eom.outputs["acc_side"]) - (z1.diff(t, 2) + z2.diff(t, 2)) / 2) == 0


def test_constraint_chain_and_cartesian_pendulum():
    m = lg.Model("cart_pend")
    t = m.t
    mass, l, g = m.parameters(mass=1.5, l=0.9, g=9.81)
    th, x, y, yy = m.coordinates("th x y yy")
    m.constrain(yy, y)  # chain: yy -> y -> th
    m.constrain(x, l * sp.sin(th))
    m.constrain(y, -l * sp.cos(th))
    m.kinetic_energy = mass * (x.diff(t) ** 2 + yy.diff(t) ** 2) / 2
    m.potential_energy = mass * g * yy
    eom = lg.derive(m)
    assert eom.q == (th,)
    assert sp.simplify(eom.full_mass_matrix()[0, 0] - mass * l**2) == 0
    assert sp.simplify(eom.full_forcing()[0] + mass * g * l * sp.sin(th)) == 0


def coupled() -> lg.Model:
    m = lg.Model("coupled")
    t = m.t
    m1, m2, h, k1, k2 = m.parameters(m1=100.0, m2=30.0, h=0.4, k1=1e5, k2=4e4)
    a, b = m.coordinates("a b")
    # a body whose point at height h moves with b + h a: inertial coupling m2 h
    m.kinetic_energy = (m1 * a.diff(t) ** 2 + m2 * (b.diff(t) + h * a.diff(t)) ** 2) / 2
    m.element("ka", a, stiffness=k1)
    m.element("kb", b, stiffness=k2)
    return m


def test_decoupling_identity_and_invariant_frequencies():
    m = coupled()
    eom = lg.derive(m)
    a, b = eom.q
    a_aa, a_ab, a_bb = eom.inertia(a, a), eom.inertia(a, b), eom.inertia(b, b)
    assert a_ab != 0
    dec = lg.decouple(eom, a, b)
    assert dec.q == eom.q
    assert sp.simplify(dec.inertia(a, b)) == 0
    assert sp.simplify(dec.inertia(a, a) - (a_aa - a_ab**2 / a_bb)) == 0
    assert sp.simplify(dec.inertia(b, b) - a_bb) == 0
    # a change of coordinates keeps the natural frequencies
    f0 = np.sort(eig(_num(eom, eom.K), _num(eom, eom.M))[0].real)
    f1 = np.sort(eig(_num(dec, dec.K), _num(dec, dec.M))[0].real)
    np.testing.assert_allclose(f0, f1, rtol=1e-10)
    assert any("decoupled" in n for n in dec.notes)


def test_block_decoupling_diagonalises_a_block():
    m = lg.Model("block")
    t = m.t
    ms = m.parameters(m1=10.0, m2=3.0, m3=2.0, h2=0.5, h3=0.3)
    m1, m2, m3, h2, h3 = ms
    a, b, c = m.coordinates("a b c")
    m.kinetic_energy = (m1 * a.diff(t) ** 2 + m2 * (b.diff(t) + h2 * a.diff(t)) ** 2 + m3 * (c.diff(t) + h3 * a.diff(t)) ** 2) / 2
    m.potential_energy = (a**2 + b**2 + c**2) * 1000
    eom = lg.derive(m)
    dec = lg.decouple(eom, a, [b, c])
    Mn = _num(dec, dec.M)
    assert np.allclose(Mn, np.diag(np.diag(Mn)))
    f0 = np.sort(eig(_num(eom, eom.K), _num(eom, eom.M))[0].real)
    f1 = np.sort(eig(_num(dec, dec.K), _num(dec, dec.M))[0].real)
    np.testing.assert_allclose(f0, f1, rtol=1e-10)
    # pairwise, one after the other, gives the same diagonal
    dec2 = lg.decouple(eom, None, pairs=[(a, b), (a, c)])
    np.testing.assert_allclose(np.diag(_num(dec2, dec2.M)), np.diag(Mn), rtol=1e-12)


def test_half_dof_and_algebraic_massless_coordinates():
    m = lg.Model("massless")
    t = m.t
    mass, k1, k2, ks, c = m.parameters(mass=10.0, k1=1000.0, k2=3000.0, ks=500.0, c=40.0)
    x, node, zh = m.coordinates("x node z_h")
    m.kinetic_energy = mass * x.diff(t) ** 2 / 2
    # x - k1 - node - k2 - ground: a massless undamped node, solved algebraically
    m.element("s1", x - node, stiffness=k1)
    m.element("s2", node, stiffness=k2)
    # x - ks - z_h - c - ground: a Maxwell element, z_h is a half DOF
    m.element("maxwell_spring", x - zh, stiffness=ks)
    m.element("maxwell_damper", zh, damping=c)
    m.output("node_pos", node)
    eom = lg.derive(m)
    assert eom.q == (x, zh)
    assert eom.half_dof == (zh,)
    assert [r.coordinate for r in eom.removed] == [node]
    series = k1 * k2 / (k1 + k2)
    assert sp.simplify(eom.K[0, 0] - (series + ks)) == 0
    A, b = eom.half_dof_system()
    assert sp.simplify(A[0, 0] - c) == 0
    assert sp.simplify(eom.table.to_user(eom.outputs["node_pos"]) - k1 * x / (k1 + k2)) == 0
