"""Seed-000 components pinned to the paper's figures: the air springs, shear spring, buffer and dampers.

The paper's other components are checked by ``tests/components/test_force_laws.py``, ``tests/components/test_internal_coordinates.py``,
``tests/definition/test_bodies.py`` and ``tests/seeds/test_lrv_bayraktar.py`` (the map is in ``docs/components.md``).
Here, without compiling anything (numpy evaluator on the derived equations):

* the Berg air spring holds the Fig. 14/15 caption values in SI, with beta = 1.8, and its
  equations of motion are eqs. 2-3 as printed: the flow damper ``C |w_s'|^1.8 sign(w_s')`` on the
  air mass, the Haupt-Sedlan rate ``x_2' = k_h (z - x_2)(|z'| + zeta) / c_h``, and the total force;
* the Nishimura air spring holds the per-bogie values the paper prints (ks, ksr, kt, Bsr), its
  half DOF obeys ``B_sr h' = k_sr (z - h)`` and its complex stiffness has the closed form at the
  orifice corner ``w = k_sr / B_sr``;
* the shear Berg spring (eqs. 4-5) holds the Fig. 16 caption values, and its two half DOF obey
  ``C_w u' = K_vw (w - u)`` and the Haupt-Sedlan rate;
* the lateral buffer of eq. (8) (17 mm gap, 100 N preload) is odd when two-sided and refuses a
  stop in front of its gap; the Table 3 dampers are monotone and odd at the knees.
"""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen import components as comp
from lagrange_gen.runtime.evaluators import NumpyEvaluator


def _rig(component, name: str = "as"):
    """The component on a prescribed deflection ``u`` (an input): only its internal states move."""
    m = lg.Model(f"{component.name}_rig")
    u = m.input("u")
    m.output("F", component.attach(m, name, deflection=u))
    eom = lg.derive(m)
    return eom, NumpyEvaluator(eom)


# ------------------------------------------------------------------ Berg, seed 000 eqs. 2-3
def test_berg_holds_the_fig14_15_caption_values_in_si():
    a = comp.BergAirSpring.seed000()
    assert a.M == pytest.approx(198.385)                  # kg
    assert a.Kez == pytest.approx(461.629e3)              # 461.629 N/mm
    assert a.Kvz == pytest.approx(351.185e3)              # 351.185 N/mm
    assert a.C_beta == pytest.approx(11.508e3)            # 11.508 kN s/m^1.8
    assert a.beta == pytest.approx(1.8)
    assert a.k_h == pytest.approx(96e3) and a.c_h == pytest.approx(1520.0) and a.zeta == pytest.approx(6.3e-4)
    assert a.preload == pytest.approx((3.806 - 1.01325) * 1e5 * 0.291, rel=1e-12)   # (p0 - pa) Ae, Table 2
    assert a.preload == pytest.approx(81.27e3, abs=5.0)
    assert np.sqrt(a.Kvz / a.M) / (2 * np.pi) == pytest.approx(6.70, abs=0.005)     # air-mass resonance


def test_berg_equations_are_eqs_2_and_3():
    """``M w_s'' = Kvz (z - w_s) - C |w_s'|^1.8 sign(w_s')``, ``x_2' = k_h (z - x_2)(|z'| + zeta)/c_h``,
    ``F = (p0 - pa) Ae + Kez z + Kvz (z - w_s) + k_h (z - x_2)``, with the documented smoothing
    (``|v|^b sign v -> v (v^2 + v_eps^2)^((b-1)/2)``, ``|z'| -> sqrt(z'^2 + v_eps^2) - v_eps``) exactly,
    and within 1e-3 of the unsmoothed eqs. 2-3 at these rates (0.2-0.3 m/s >> v_eps = 1e-4 m/s)."""
    a = comp.BergAirSpring.seed000()
    eom, ev = _rig(a)
    names = [str(q.func) for q in eom.q]
    assert names == ["as_ws", "as_x2"] and [str(q.func) for q in eom.half_dof] == ["as_x2"]
    P = ev.param_vector(None)
    z, zd, ws, x2 = 4e-3, -0.2, 1e-3, 2.5e-3
    for wsd in (0.3, -0.3):
        x = np.array([ws, x2, wsd])                       # [q, q'_full]
        rates = ev.rhs(0.0, x, P, np.array([z]), np.array([zd]), np.array([0.0]))
        ve = a.v_eps
        ws_dd = (a.Kvz * (z - ws) - a.C_beta * wsd * (wsd ** 2 + ve ** 2) ** 0.4) / a.M
        x2_d = a.k_h * (z - x2) * (np.sqrt(zd ** 2 + ve ** 2) - ve + a.zeta) / a.c_h
        assert rates[0] == pytest.approx(wsd, rel=1e-12)
        assert rates[1] == pytest.approx(x2_d, rel=1e-12)
        assert rates[2] == pytest.approx(ws_dd, rel=1e-12)
        assert rates[1] == pytest.approx(a.k_h * (z - x2) * (abs(zd) + a.zeta) / a.c_h, rel=1e-3)
        assert rates[2] == pytest.approx((a.Kvz * (z - ws) - a.C_beta * abs(wsd) ** 1.8 * np.sign(wsd)) / a.M,
                                         rel=1e-3)
        F = ev.output_values(0.0, x, P, np.array([z]), np.array([zd]), np.array([0.0]))[0]
        assert F == pytest.approx(a.preload + a.Kez * z + a.Kvz * (z - ws) + a.k_h * (z - x2), rel=1e-12)
    # a beta = 2 spring (Presthus' quadratic flow) changes the damper force by |v|^0.2
    b = comp.BergAirSpring.seed000(beta=2.0)
    _, ev2 = _rig(b)
    r2 = ev2.rhs(0.0, np.array([ws, x2, 0.3]), ev2.param_vector(None), np.array([z]), np.array([zd]),
                 np.array([0.0]))
    assert r2[2] == pytest.approx((b.Kvz * (z - ws) - b.C_beta * 0.3 * (0.09 + b.v_eps ** 2) ** 0.5) / b.M, rel=1e-12)


# ------------------------------------------------------------------ Nishimura, seed 004
def test_nishimura_holds_the_printed_per_bogie_values_and_its_equations():
    a = comp.NishimuraAirSpring.seed004()
    assert (a.ks, a.ksr, a.kt, a.Bsr) == pytest.approx((1.16e6, 4.88e5, 5.08e5, 3.5e5))
    w = a.ksr / a.Bsr                                      # orifice corner: k_sr i w B / (k_sr + i w B) = k_sr (1+i)/2
    K = a.dynamic_stiffness(w / (2 * np.pi))             # argument in Hz
    assert K.real == pytest.approx(a.kt + a.ks + a.ksr / 2, rel=1e-12)
    assert K.imag == pytest.approx(a.ksr / 2, rel=1e-12)
    eom, ev = _rig(a)
    assert [str(q.func) for q in eom.half_dof] == ["as_h"]
    z, h = 5e-3, 2e-3
    x = np.array([h])
    rate = ev.rhs(0.0, x, ev.param_vector(None), np.array([z]), np.array([0.01]), np.array([0.0]))
    assert rate[0] == pytest.approx(a.ksr * (z - h) / a.Bsr, rel=1e-12)
    F = ev.output_values(0.0, x, ev.param_vector(None), np.array([z]), np.array([0.01]), np.array([0.0]))[0]
    assert F == pytest.approx((a.kt + a.ks) * z + a.ksr * (z - h), rel=1e-12)


# ------------------------------------------------------------------ eq. (8) buffer, Table 3 dampers
def test_eq8_buffer_two_sided_is_odd_and_stop_must_lie_beyond_the_gap():
    from lagrange_gen.components.polynomial_buffer import EQ8_LATERAL_BUFFER

    pair = comp.PolynomialBuffer(**{**EQ8_LATERAL_BUFFER, "two_sided": True})
    d = np.array([0.010, 0.017, 0.025, 0.040])
    np.testing.assert_allclose(pair.evaluate(-d), -pair.evaluate(d), rtol=1e-12)
    assert pair.evaluate(0.0169) == 0.0 and pair.evaluate(0.017) == pytest.approx(100.0)   # 100 N preload
    with pytest.raises(lg.ModelError):
        comp.PolynomialBuffer(**{**EQ8_LATERAL_BUFFER, "stop": 10.0, "stop_stiffness": 5.0})


def test_table3_dampers_are_odd_at_the_knees_and_monotone():
    from lagrange_gen.components.piecewise_linear_damper import TABLE3_PRIMARY, TABLE3_SECONDARY

    for table, knee, f_knee in ((TABLE3_PRIMARY, 0.1, 4080.0), (TABLE3_SECONDARY, 0.05, 3068.75)):
        law = comp.PiecewiseLinearDamper(**table)
        assert law.evaluate(0.0, knee) == pytest.approx(f_knee, rel=1e-4)
        assert law.evaluate(0.0, -knee) == pytest.approx(-f_knee, rel=1e-4)
        v = np.linspace(-1.0, 1.0, 401)
        assert np.all(np.diff(law.evaluate(0.0, v)) > 0)
        # asymmetric beyond the knees (the bilinear dampers' rebound/compression slopes differ)
        assert law.evaluate(0.0, 0.5) != pytest.approx(-law.evaluate(0.0, -0.5), rel=1e-3)
    v = sp.Symbol("v", real=True)
    sec = comp.PiecewiseLinearDamper(**TABLE3_SECONDARY)
    assert sp.diff(sec(sp.Symbol("d"), v), v).subs(v, 0.3) == pytest.approx(18221.0)


def test_berg_shear_holds_the_fig16_caption_values():
    """Seed 000 Fig. 16 (lateral air spring, eqs. 4-5): K_ey 154 kN/m, K_vy 82.26 kN/m, C_y 1.109 kN s/m,
    k_h 96 kN/m, c_h 1.52 kN, zeta 0.00063 m/s; the volume branch relaxes at K_vy / C_y = 74.2 1/s."""
    a = comp.BergShearAirSpring.seed000()
    assert (a.Kew, a.Kvw, a.Cw, a.k_h, a.c_h, a.zeta) == pytest.approx((154e3, 82.26e3, 1109.0, 96e3, 1520.0, 6.3e-4))
    eom, ev = _rig(a, "asy")
    assert sorted(str(q.func) for q in eom.half_dof) == ["asy_u", "asy_x2"]
    w, wd, u, x2 = 3e-3, 0.05, 1e-3, 2e-3
    names = [str(q.func) for q in eom.q]
    x = np.array([u if n == "asy_u" else x2 for n in names])
    rates = dict(zip(names, ev.rhs(0.0, x, ev.param_vector(None), np.array([w]), np.array([wd]), np.array([0.0]))))
    assert rates["asy_u"] == pytest.approx(a.Kvw * (w - u) / a.Cw, rel=1e-12)
    ve = a.v_eps
    assert rates["asy_x2"] == pytest.approx(a.k_h * (w - x2) * (np.sqrt(wd ** 2 + ve ** 2) - ve + a.zeta) / a.c_h,
                                            rel=1e-12)
