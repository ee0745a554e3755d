"""Seed 000 at the paper's fidelity: examples/dmu_trailer.py (42 body DOF + 28 internal DOF).

One compiled build of the full model (module fixture); the rest is derivation only.  The
air spring's dynamic stiffness (Figs. 14-15) is tested in tests/components/test_internal_coordinates.py and
printed by examples/dmu_trailer_run.py.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen import components as comp

# the model hangs on its preloads: q = 0 is 0.025 mm off its rest state (expected, see the preload test)
pytestmark = pytest.mark.filterwarnings("ignore:q = q' = 0 is not an equilibrium")

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
G = 9.81
MC, MB, MW = 33142.0, 2841.3, 1747.0


@pytest.fixture(scope="module")
def run_module():
    """examples/dmu_trailer_run.py: runs the model file once and derives it once per process."""
    sys.path.insert(0, str(EXAMPLES))
    try:
        import dmu_trailer_run
    finally:
        sys.path.remove(str(EXAMPLES))
    return dmu_trailer_run


@pytest.fixture(scope="module")
def ns(run_module):
    return run_module.namespace()


@pytest.fixture(scope="module")
def eom(run_module):
    return run_module.eom()


@pytest.mark.slow
def test_dof_count_is_the_papers_42_plus_28(eom):
    """7 bodies x 6 DOF (Fig. 9) and Table 6's 28 internal states: per air spring ws, x2 (vertical),
    u, x2 (lateral), u, x2 (longitudinal); per connection link the bush's x2."""
    names = [str(q.func) for q in eom.q]
    half = {str(q.func) for q in eom.half_dof}
    assert len(names) == 70 and len(half) == 24
    body = [n for n in names if n.rsplit("_", 1)[-1] in ("c", "b1", "b2", "w1", "w2", "w3", "w4")]
    assert len(body) == 42 and not half & set(body)
    internal = sorted(set(names) - set(body))
    expected = sorted([f"as{i}{s}_{q}" for i in (1, 2) for s in "LR" for q in ("ws", "x2")]
                      + [f"as{d}{i}{s}_{q}" for d in "xy" for i in (1, 2) for s in "LR" for q in ("u", "x2")]
                      + [f"zl{i}{s}_x2" for i in (1, 2) for s in "LR"])
    assert internal == expected
    assert half == set(expected) - {f"as{i}{s}_ws" for i in (1, 2) for s in "LR"}
    # Table 1 inertias on the diagonal of the (constant, small-angle) mass matrix
    M = {n: float(eom.inertia(q, q).subs(eom.defaults)) for q, n in zip(eom.q, names) if n not in half}
    assert M["z_c"] == pytest.approx(MC) and M["phi_c"] == pytest.approx(30000.0)
    assert M["th_c"] == pytest.approx(687231.0) and M["psi_b1"] == pytest.approx(2003.0)
    assert M["y_w3"] == pytest.approx(MW) and M["beta_w3"] == pytest.approx(191.0)
    assert M["as1L_ws"] == pytest.approx(198.385)


def test_leaf_spring_eq10_as_corrected(ns):
    """Eq. (10) with its sign corrected: cantilever 3EI/L^3 without the bush, guided 12EI/L^3 with
    a rigid one, monotone in between."""
    k = ns["leaf_spring_stiffness"]
    EI, L = 3.0e3, 0.4
    assert k(EI, L, 0.0) == pytest.approx(3 * EI / L ** 3)
    assert k(EI, L, 1e12) == pytest.approx(12 * EI / L ** 3, rel=1e-6)
    ks = [k(EI, L, kt) for kt in (10.0, 1e3, 1e4, 1e5)]
    assert all(a < b for a, b in zip(ks, ks[1:]))


def _eigs(model):
    return np.sort_complex(np.linalg.eigvals(lg.linearize(lg.derive(model)).A))


def _roots(A: sp.Matrix) -> np.ndarray:
    s = sp.Symbol("s")
    poly = sp.Poly(sp.expand(A.det()), s)
    return np.sort_complex(np.roots([float(c) for c in poly.all_coeffs()]))


def test_shear_air_spring_and_bush_against_their_characteristic_polynomials():
    """A mass on the eq. (4)-(5) shear spring (Fig. 16 values) and on a Table 4 bush: at rest
    the Haupt-Sedlan element is the damper c_h/zeta in series with k_h, the Berg volume branch
    K_vw in series with C_w."""
    s, m0 = sp.Symbol("s"), 2000.0
    a = comp.BergShearAirSpring.seed000()
    m = lg.Model("shear_mass")
    y = m.coordinate("y")
    m.kinetic_energy = m0 * y.diff(m.t) ** 2 / 2
    a.attach(m, "asy", deflection=y)
    b = a.c_h / a.zeta
    A = sp.Matrix([[m0 * s ** 2 + a.Kew + a.Kvw + a.k_h, -a.Kvw, -a.k_h],
                   [-a.Kvw, a.Cw * s + a.Kvw, 0],
                   [-a.k_h, 0, b * s + a.k_h]])
    np.testing.assert_allclose(_eigs(m), _roots(A), rtol=1e-6)
    assert a.relaxation_rate() == pytest.approx(82.26e3 / 1109.0)

    bush = comp.HauptSedlanBush.seed000_link(n_series=2)
    assert (bush.K, bush.k_h, bush.c_h) == pytest.approx((2222.2e3 / 2, 9e6 / 2, 3800.0 / 2))
    m = lg.Model("bush_mass")
    x = m.coordinate("x")
    m.kinetic_energy = m0 * x.diff(m.t) ** 2 / 2
    bush.attach(m, "zl", deflection=-x)
    b = bush.c_h / bush.zeta
    A = sp.Matrix([[m0 * s ** 2 + bush.K + bush.k_h, bush.k_h], [bush.k_h, b * s + bush.k_h]])
    np.testing.assert_allclose(_eigs(m), _roots(A), rtol=1e-6)
    with pytest.raises(lg.ModelError, match="Cw"):
        comp.BergShearAirSpring.seed000(Cw=0.0)


@pytest.fixture(scope="module")
def system(run_module):
    return run_module.build()


@pytest.mark.slow
def test_static_preload_is_a_quarter_of_the_body_weight(run_module, system):
    """At rest each air spring carries mc g / 4 = 81.28 kN; its preload (p0 - pa) Ae = 81.27 kN
    (0.014 % less), the 11.7 N left sag the body by (W/4 - F0)/Kez = 0.025 mm."""
    eq = run_module.equilibrium(system)
    w4 = MC * G / 4
    for f in eq["air_spring_force"].values():
        assert f == pytest.approx(w4, rel=1e-9)
    assert w4 == pytest.approx(81.28e3, abs=5.0) and eq["preload"] == pytest.approx(81.27e3, abs=5.0)
    assert abs(w4 - eq["preload"]) / w4 < 1e-3
    q = dict(zip(eq["coords"], eq["q"]))
    a = comp.BergAirSpring.seed000()
    assert q["z_c"] == pytest.approx(-(w4 - a.preload) / a.Kez, rel=1e-6)
    for k in ("y_c", "phi_c", "th_c", "psi_c", "y_w1", "psi_w4"):
        assert abs(q[k]) < 1e-10


@pytest.mark.slow
def test_body_bounce_mode_and_stability(run_module, system):
    """The car-body bounce mode against the closed form sqrt(k/mc)/2pi with, per bogie, two air
    springs at their locked-Haupt-Sedlan stiffness Kez + k_h (the air mass follows below its
    6.7 Hz resonance) in series with four axle boxes kpz: 1.20 Hz.  No mode is unstable at
    100 km/h (the linear critical speed is 269 km/h, docs/studies/dmu_trailer.md)."""
    ms = run_module.body_modes(system, f_max=30.0)
    bounce = max(ms, key=lambda m: dict(m["main"]).get("z_c", 0.0))
    a = comp.BergAirSpring.seed000()
    ks, kp = 2 * (a.Kez + a.k_h), 4 * 2 * (682.77e3 + 71.9618e3)
    f = math.sqrt(2 * ks * kp / (ks + kp) / MC) / (2 * math.pi)
    assert f == pytest.approx(1.20, abs=0.005)
    assert bounce["f_hz"] == pytest.approx(f, rel=0.05)
    assert all(m["zeta"] > 0 for m in ms)


@pytest.mark.slow
def test_nonlinear_run_shows_the_apu_line(run_module, system):
    """4 s over a random track (German low spectra, per-axle delays) with dopri5: the car-body
    vertical acceleration has its 50 Hz line, of amplitude F0 / mc (the body is mass-like far
    above its suspension modes: 1974 N / 33 142 kg = 0.0596 m/s^2)."""
    r = run_module.run_10s(speed_kmh=100.0, method="dopri5", duration=4.0)
    assert r["apu_line_hz"] == pytest.approx(50.0, abs=0.5)
    assert r["apu_line_to_floor"] > 1e3
    assert r["apu_line_amplitude"] == pytest.approx(r["apu_force_over_mc"], rel=0.03)
    assert r["apu_force_over_mc"] == pytest.approx(0.02 * (2 * math.pi * 50) ** 2 / MC)
    assert 0.005 < r["rms_acc_c_z"] < 1.0 and 0.005 < r["rms_acc_c_y"] < 1.0
    assert np.all(np.isfinite(r["result"].x))


@pytest.mark.slow
def test_lateral_load_engages_the_buffers(run_module, system):
    """A steady lateral load mc * 1 m/s^2 on the car body (16.57 kN per bogie): the air springs alone
    (2 Kew = 308 kN/m static, their Berg and Haupt-Sedlan branches relaxed) would shear 54 mm, so
    the eq. (8) buffers engage beyond their 17 mm gap.  Closed form without roll:
    2 Kew y + F_buf(y) = mc ay / 2 at y = 24.58 mm, F_buf = 9.00 kN; the model's car body also rolls,
    which moves the buffer (0.05 m below the springs) 0.8 mm less than the springs."""
    r = run_module.lateral_load_equilibrium(1.0, system)
    total = 0.0
    for b in r["bogies"].values():
        assert b["d_buf"] is not None and 0.017 < b["d_buf"] < 0.040
        assert b["d_buf"] == pytest.approx(0.02458, rel=0.02)
        assert b["buffer_force"] == pytest.approx(9.00e3, rel=0.05)
        a = comp.BergShearAirSpring.seed000()
        for s in "LR":   # at rest only Kew carries: u = x2 = w
            assert b["air_spring_shear_force"][s] == pytest.approx(a.Kew * b["w"][s], rel=1e-6)
        total += b["secondary_lateral_sum"]
    assert total == pytest.approx(MC * 1.0, rel=1e-6)
