"""Components with internal coordinates (Component.attach:
Berg air spring with Haupt-Sedlan, Nishimura air spring) and the wheel-rail, flange, wedge and
tabulated-stop force laws, against the papers' numbers or closed forms."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen import components as comp
from lagrange_gen.components.stateful.berg_air_spring import SEED000_TABLE2, presthus

d_, v_ = sp.symbols("d v", real=True)


# ------------------------------------------------------------------ Component protocol
def test_component_registry_and_errors():
    assert {"berg_air_spring", "nishimura_air_spring"} <= set(comp.available_components())
    assert comp.get_component("berg_air_spring") is comp.BergAirSpring
    assert comp.NishimuraAirSpring is comp.get_component("nishimura_air_spring")
    with pytest.raises(lg.ModelError, match="unknown component 'berg'"):
        comp.get_component("berg")
    with pytest.raises(lg.ModelError, match="Component subclass"):
        comp.register_component(int)
    with pytest.raises(lg.ModelError, match="Kvz"):
        comp.BergAirSpring.seed000(Kvz=-1.0)
    with pytest.raises(lg.ModelError, match="dimension"):
        comp.NishimuraAirSpring.seed004(Bsr=(3.5, "kN/m"))


# ------------------------------------------------------------------ Berg air spring, seed 000
def test_presthus_table2_numbers():
    """Eq. 6 from Table 2: M = 133 kg (the caption's tuned value is 198.385 kg), preload
    (p0 - pa) Ae = 81.27 kN = a quarter of the body weight (33142 kg * 9.81 / 4 = 81.28 kN)."""
    p = presthus(**SEED000_TABLE2)
    g = 0.291 / 0.001359 * 0.04 / 0.104
    assert p["M"] == pytest.approx(3.2 * 0.001359 * 4.523 * g ** 2, rel=1e-12)
    assert p["M"] == pytest.approx(133.4, abs=0.05)
    assert p["preload"] == pytest.approx(81.27e3, abs=5.0)
    assert p["preload"] == pytest.approx(33142 * 9.81 / 4, rel=1e-3)
    k_pneu = 3.806e5 * 0.291 ** 2 * 1.4 / 0.104
    assert p["Kez"] == pytest.approx(1 / (1 / k_pneu + 1 / 8234e3), rel=1e-12)
    assert 0 < p["Kvz"] < comp.BergAirSpring.seed000().Kvz  # tuned up in the captions
    assert comp.BergAirSpring.seed000().preload == pytest.approx(p["preload"], rel=1e-12)


def test_berg_structure_and_linearisation():
    """One mass on the air spring: ws is a full DOF with mass M, x2 a half DOF; the linearised
    eigenvalues equal the roots of the hand-written linear characteristic polynomial (the flow
    damper's small-rate slope C v_eps^(beta-1), Haupt-Sedlan damping c_h / zeta)."""
    a = comp.BergAirSpring.seed000(preload=0.0)  # about q = 0 (the preload only shifts the rest state)
    m = lg.Model("berg_mass")
    mass = m.parameter("mass", 8000.0)
    z = m.coordinate("z")
    m.kinetic_energy = mass * z.diff(m.t) ** 2 / 2
    a.attach(m, "as", deflection=-z)
    eom = lg.derive(m)
    assert [str(q.func) for q in eom.q] == ["z", "as_ws", "as_x2"]
    assert [str(q.func) for q in eom.half_dof] == ["as_x2"]
    assert float(eom.M[1, 1]) == pytest.approx(198.385)
    lin = lg.linearize(eom)
    K = a.Kez + a.Kvz + a.k_h
    c1 = a.C_beta * a.v_eps ** (a.beta - 1)
    b = a.c_h / a.zeta
    s = sp.Symbol("s")
    # states z, ws, x2: M s^2 z + (Kez+Kvz+kh) z - Kvz ws - kh x2 ... with z the body (deflection -z)
    A = sp.Matrix([[8000 * s ** 2 + K, a.Kvz, a.k_h],
                   [a.Kvz, 198.385 * s ** 2 + c1 * s + a.Kvz, 0],
                   [a.k_h, 0, b * s + a.k_h]])
    poly = sp.Poly(sp.expand(A.det()), s)
    roots = np.sort_complex(np.roots([float(c) for c in poly.all_coeffs()]))
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(lin.A)), roots, rtol=1e-6)


@pytest.fixture(scope="module")
def berg_rig():
    """The air spring on a displacement rig: z = Amp sin(om t) (one compiled module)."""
    m = lg.Model("berg_rig")
    amp, om = m.parameters(Amp=1e-3, om=2 * np.pi)
    spring = comp.BergAirSpring.seed000()
    m.output("F", spring.attach(m, "as", deflection=amp * sp.sin(om * m.t)))
    return lg.build(lg.derive(m)), spring


def _dynamic_stiffness(system, spring, f, amp=1e-3, periods=14):
    w = 2 * np.pi * f
    t = np.linspace(0.0, periods / f, periods * 200 + 1)
    r = lg.simulate(system, t, params={"om": w, "Amp": amp}, rtol=1e-9, atol=1e-12)
    sel = t >= (periods - 4) / f  # the last four periods: steady state
    tt, F = t[sel], r.outputs["F"][sel] - spring.preload
    span = tt[-1] - tt[0]
    fc = 2 / span * np.trapezoid(F * np.cos(w * tt), tt)
    fs = 2 / span * np.trapezoid(F * np.sin(w * tt), tt)
    return np.hypot(fc, fs) / amp, np.degrees(np.arctan2(fc, fs))


@pytest.mark.slow
def test_berg_dynamic_stiffness_peaks_between_air_mass_resonance_and_8hz(berg_rig):
    """Fig. 15: at +-1 mm the dynamic stiffness peaks between 6.7 and 8 Hz (air-mass resonance
    sqrt(Kvz/M)/2pi = 6.70 Hz); Fig. 14: the loss angle is small far from it, large near it.
    Closed-form ends: quasi-static Kez + k_h (the air mass follows), and Kez + Kvz + k_h above."""
    system, spring = berg_rig
    assert spring.resonance_hz() == pytest.approx(6.70, abs=0.005)
    freqs = np.array([0.5, 3.0, 6.0, 6.5, 7.0, 7.25, 7.5, 8.0, 9.0, 20.0])
    res = np.array([_dynamic_stiffness(system, spring, f) for f in freqs])
    k, loss = res[:, 0], res[:, 1]
    f_peak = freqs[np.argmax(k)]
    assert 6.7 < f_peak <= 8.0
    assert k.max() > 1.5e6  # a marked peak (1.73 MN/m at 7-7.5 Hz)
    assert k[0] == pytest.approx(spring.Kez + spring.k_h, rel=0.03)
    assert k[-1] == pytest.approx(spring.Kez + spring.Kvz + spring.k_h, rel=0.1)
    assert abs(loss[0]) < 3.0 and abs(loss[-1]) < 3.0
    assert loss[freqs == 6.5][0] > 30.0


# ------------------------------------------------------------------ Nishimura air spring, seed 004
def test_nishimura_closed_form_and_eigenvalues():
    a = comp.NishimuraAirSpring.seed004()
    assert a.dynamic_stiffness(0.0).real == pytest.approx(1.668e6)
    assert a.dynamic_stiffness(1e6).real == pytest.approx(2.156e6, rel=1e-6)
    m = lg.Model("nish_mass")
    mass = m.parameter("mass", 6500.0)
    z = m.coordinate("z")
    m.kinetic_energy = mass * z.diff(m.t) ** 2 / 2
    a.attach(m, "as", deflection=-z)
    eom = lg.derive(m)
    assert [str(q.func) for q in eom.half_dof] == ["as_h"]
    k0, ksr, b = a.kt + a.ks, a.ksr, a.Bsr
    roots = np.roots([6500 * b, 6500 * ksr, (k0 + ksr) * b, k0 * ksr])  # (M s^2 + K0)(ksr + B s) + ksr B s
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(lg.linearize(eom).A)),
                               np.sort_complex(roots), rtol=1e-9)


# ------------------------------------------------------------------ wheel-rail creep
def test_kalker_linear_forms():
    law = comp.KalkerCreep(f=(8.0, "MN"), V=(72.0, "km/hour"))
    assert law.evaluate(0.0, 0.1) == pytest.approx(8e6 * 0.1 / 20.0)
    fx, fy, mz = comp.kalker_creep.kalker_linear(1e-3, 2e-3, 0.01, 8e6, 7e6, 5e3, 900.0)
    assert (fx, fy, mz) == pytest.approx((-8e3, -7e6 * 2e-3 - 5e3 * 0.01, 5e3 * 2e-3 - 900 * 0.01))
    with pytest.raises(lg.ModelError, match="V"):
        comp.KalkerCreep(f=8e6, V=0.0)


def test_polach_limits_kalker_slope_and_mu_q():
    """Small creepage: Polach's slope is Kalker's f (k_A = k_S = 1), (k_A + k_S)/2 f otherwise;
    large creepage: F -> mu Q; odd in the slip."""
    f, Q, mu, V = 8.0e6, 8.0e4, 0.3, 20.0
    law = comp.PolachCreep(f=f, Q=Q, mu=mu, V=V)
    kalker = comp.KalkerCreep(f=f, V=V)
    v = 1e-6 * V  # creepage 1e-6
    assert law.evaluate(0.0, v) == pytest.approx(kalker.evaluate(0.0, v), rel=1e-6)
    assert sp.diff(law(d_, v_), v_).subs(v_, 0) == pytest.approx(f / V, rel=1e-12)
    assert law.evaluate(0.0, 1e4 * V) == pytest.approx(mu * Q, rel=1e-4)  # creepage 1e4
    assert law.evaluate(0.0, V) < mu * Q
    assert law.evaluate(0.0, -0.05) == pytest.approx(-law.evaluate(0.0, 0.05))
    wet = comp.PolachCreep(f=f, Q=Q, mu=mu, V=V, k_A=0.3, k_S=0.8)
    assert sp.diff(wet(d_, v_), v_).subs(v_, 0) == pytest.approx(0.55 * f / V, rel=1e-12)
    with pytest.raises(lg.ModelError, match="k_A <= k_S"):
        comp.PolachCreep(f=f, Q=Q, mu=mu, V=V, k_A=0.9, k_S=0.5)


# ------------------------------------------------------------------ flange, wedge, tabulated stop
def test_flange_contact_clearance_two_sided_and_smooth():
    law = comp.FlangeContact(k=(50.0, "MN/m"), clearance=(8.0, "mm"))
    d = np.array([-0.02, -0.008, -0.004, 0.0, 0.004, 0.008, 0.02])
    np.testing.assert_allclose(law.evaluate(d, 0.0), 5e7 * np.array([-0.012, 0, 0, 0, 0, 0, 0.012]), atol=1e-9)
    one = comp.FlangeContact(k=5e7, clearance=0.008, two_sided=False)
    assert one.evaluate(-0.02) == 0.0 and one.evaluate(0.02) == pytest.approx(6e5)
    s = 1e-4
    smooth = comp.FlangeContact(k=5e7, clearance=0.008, smoothing=s)
    other_side = 5e7 * (np.sqrt(0.016 ** 2 + s ** 2) - 0.016) / 2
    assert smooth.evaluate(0.008) == pytest.approx(5e7 * s / 2 - other_side, rel=1e-9)  # corner: k s / 2
    assert smooth.evaluate(0.02) == pytest.approx(6e5, rel=1e-5)
    assert smooth.evaluate(0.0) == pytest.approx(0.0, abs=1e-9)
    assert 0 < smooth.evaluate(0.004) < 1.01 * 5e7 * s ** 2 / (4 * 0.004)  # the leak inside the clearance
    with pytest.raises(lg.ModelError, match="clearance"):
        comp.FlangeContact(k=5e7, clearance=-1e-3)


def test_friction_wedge_is_the_freight_law():
    w = comp.FrictionWedge(phi0=0.12, P_K=(800.0, "kN"))
    assert w.friction_force == pytest.approx(0.12 * 800e3 / 4)
    assert w.evaluate(0.0, 1.0) == pytest.approx(24e3, rel=1e-12)  # saturated: Coulomb
    assert w.evaluate(0.0, 0.03) == pytest.approx(24e3, rel=5e-3)   # within 0.5 % beyond 3 v_f
    assert w.evaluate(0.0, 0.01) == pytest.approx(24e3 * np.tanh(1.0))
    assert sp.diff(w(d_, v_), v_).subs(v_, 0) == pytest.approx(24e3 / 0.01)  # viscous slope F_c/v_f
    x, vv = sp.symbols("x vv", real=True)
    freight = 0.12 * 800e3 / 4 * sp.tanh(vv / 0.01)  # examples/freight_18_9996.py, element cz_ij
    assert sp.simplify(w(x, vv) - freight) == 0


def test_tabulated_stop_reproduces_eq8_buffer():
    """Points sampled from seed 000's eq. (8) buffer (mm, kN): the table points are exact, PCHIP
    is monotone and within 2 % of the polynomial between them (1.7 %, in the first interval); F(40 mm) = 25.10 kN."""
    from lagrange_gen.components.polynomial_buffer import EQ8_LATERAL_BUFFER
    poly = comp.PolynomialBuffer(**EQ8_LATERAL_BUFFER)
    xs = np.array([17.0, 20.0, 24.0, 28.0, 32.0, 36.0, 40.0])
    fs = poly.evaluate(xs * 1e-3) / 1e3
    for method, tol in (("pchip", 2e-2), ("linear", 2e-2)):
        stop = comp.TabulatedBumpStop(deflections=xs, forces=fs, method=method, length_unit="mm", force_unit="kN")
        np.testing.assert_allclose(stop.evaluate(xs * 1e-3), fs * 1e3, rtol=1e-12)
        assert stop.evaluate(0.040) == pytest.approx(25.10e3, abs=5.0)
        dense = np.linspace(0.0171, 0.0399, 200)
        np.testing.assert_allclose(stop.evaluate(dense), poly.evaluate(dense), rtol=tol)
        assert np.all(np.diff(stop.evaluate(dense)) >= 0)
        assert stop.evaluate(0.010) == 0.0
        assert stop.evaluate(0.045) == pytest.approx(fs[-1] * 1e3 + stop.end_slope() * 0.005, rel=1e-12)
    with pytest.raises(lg.ModelError, match="must not decrease"):
        comp.TabulatedBumpStop(deflections=(0, 1, 2), forces=(0, 5, 4))
    with pytest.raises(lg.ModelError, match="increase strictly"):
        comp.TabulatedBumpStop(deflections=(0, 1, 1), forces=(0, 5, 6))
    with pytest.raises(lg.ModelError, match="method"):
        comp.TabulatedBumpStop(deflections=(0, 1), forces=(0, 5), method="spline")


# ------------------------------------------------------------------ seed 000 with the components
def test_dmu_nonlinear_static_preload_is_a_quarter_of_the_body_weight():
    """examples/dmu_trailer_nonlinear.py at rest (Newton on the numpy evaluator, no compile):
    each air spring carries mc g / 4 = 81.28 kN; its preload (p0 - pa) Ae is 81.27 kN (0.014 %
    less), the rest, 11.7 N, comes from a 0.025 mm sag on Kez."""
    from pathlib import Path

    from lagrange_gen.runtime.evaluators import NumpyEvaluator
    from lagrange_gen.runtime.linear import static_equilibrium
    from lagrange_gen.definition.loader import load_model

    model = load_model(Path(__file__).resolve().parents[2] / "examples" / "dmu_trailer_nonlinear.py")
    eom = lg.derive(model)
    names = [str(q.func) for q in eom.q]
    assert len(names) == 14 and len(eom.half_dof) == 4
    ev = NumpyEvaluator(eom)
    q = static_equilibrium(ev, ev.param_vector(None))
    x = dict(zip(names, q))
    a = comp.BergAirSpring.seed000()
    for i, side in ((1, 1), (2, -1)):
        z = x[f"z_b{i}"] - (x["z_c"] + side * 9.5 * x["theta_c"])
        for s in "LR":
            assert x[f"as{i}{s}_ws"] == pytest.approx(z, rel=1e-9)  # air mass at rest: Kvz relaxed
            f = a.preload + a.Kez * z + a.Kvz * (z - x[f"as{i}{s}_ws"]) + a.k_h * (z - x[f"as{i}{s}_x2"])
            assert f == pytest.approx(33142 * 9.81 / 4, rel=1e-9)
        assert z == pytest.approx((33142 * 9.81 / 4 - a.preload) / a.Kez, rel=1e-6)
    assert a.preload == pytest.approx(33142 * 9.81 / 4, rel=1e-3)
