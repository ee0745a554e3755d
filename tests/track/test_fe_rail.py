"""The finite-element rail (lagrange_gen.track.fe_rail) against closed forms and the modal rail.

- element matrices: the Hermite cubic stiffness and consistent mass, the Timoshenko stiffness
  with the shear parameter Phi = 12 EI / (kappa G A l^2);
- static deflection under a point load through derive: against the modal rail on the same
  supports and against the infinite beam on a Winkler foundation, supports at nodes and between
  nodes (interpolated);
- pinned-pinned natural frequencies through derive against (k pi / L)^2 sqrt(EI/m); Timoshenko
  elements against the exact simply supported Timoshenko frequencies;
- a moving constant load at low speed against the quasi-static deflection line (compiled, slow);
- bad inputs.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import eigh

import lagrange_gen as lg
from lagrange_gen.runtime.evaluators.numpy_eval import NumpyEvaluator
from lagrange_gen.runtime.linear import linear_matrices
from lagrange_gen.track import DiscreteSupports, EulerBernoulliRail, FiniteElementRail, MovingContact, TimoshenkoRail, TrackError
from lagrange_gen.track.fe_rail import element_matrices, pinned_frequencies, winkler_point_load

EI, MR = 6.625e6, 60.64  # UIC60 rail: bending stiffness (N m^2), mass per length (kg/m)
KGA, RHOI = 2.5e8, 0.24  # UIC60-like shear stiffness (N) and rotary inertia (kg m)


def test_element_matrices_closed_forms():
    le = 0.7
    A = element_matrices(le)
    l = le
    K = EI / l ** 3 * np.array([[12, 6 * l, -12, 6 * l], [6 * l, 4 * l * l, -6 * l, 2 * l * l],
                                [-12, -6 * l, 12, -6 * l], [6 * l, 2 * l * l, -6 * l, 4 * l * l]])
    M = MR * l / 420 * np.array([[156, 22 * l, 54, -13 * l], [22 * l, 4 * l * l, 13 * l, -3 * l * l],
                                 [54, 13 * l, 156, -22 * l], [-13 * l, -3 * l * l, -22 * l, 4 * l * l]])
    np.testing.assert_allclose(EI * A["Kb"], K, rtol=1e-12, atol=1e-6 * np.abs(K).max())
    np.testing.assert_allclose(MR * A["Mw"], M, rtol=1e-12, atol=1e-12 * np.abs(M).max())
    np.testing.assert_allclose(A["Ks"], 0.0, atol=1e-12)           # Hermite: psi = w', no shear strain
    np.testing.assert_allclose(A["f"], [l / 2, l * l / 12, l / 2, -l * l / 12], rtol=1e-12)
    phi = 12 * EI / (KGA * l * l)
    B = element_matrices(l, phi)
    Kt = EI / (l ** 3 * (1 + phi)) * np.array([[12, 6 * l, -12, 6 * l], [6 * l, (4 + phi) * l * l, -6 * l, (2 - phi) * l * l],
                                               [-12, -6 * l, 12, -6 * l], [6 * l, (2 - phi) * l * l, -6 * l, (4 + phi) * l * l]])
    np.testing.assert_allclose(EI * B["Kb"] + KGA * B["Ks"], Kt, rtol=1e-10, atol=1e-9 * np.abs(Kt).max())


def _static(rail, positions, k_pad: float, P: float, xP: float) -> float:
    """Rail deflection under a static load P at xP on one-layer supports, through derive."""
    m = lg.Model("fe_static")
    rail.add_to(m)
    DiscreteSupports(positions, k_pad=k_pad).add_to(m, rail)
    m.load("P", along=rail.deflection(xP), force=P)
    eom = lg.derive(m)
    Mm, _, K = linear_matrices(eom)
    ev = NumpyEvaluator(eom)
    a0 = ev.rhs(0.0, np.zeros(ev.nx), ev.param_vector(), np.zeros(0), np.zeros(0), np.zeros(0))[ev.n:]
    q = np.linalg.solve(K, Mm @ a0)   # linear: K q = f0 = M a0
    return float(rail.static_deflection_from(q, xP)[0])


def test_static_point_load_vs_modal_rail_and_winkler_beam():
    L, k, P = 9.0, 1.0e8, 1.0e5             # beta L = 12.5: the finite rail acts as an infinite one
    w0 = float(winkler_point_load(0.0, P, EI, k))
    assert w0 == pytest.approx(P * (k / (4 * EI)) ** 0.25 / (2 * k))
    # supports at the 29 inner nodes (a = 0.3 m), the load on the middle node
    fe = FiniteElementRail(length=L, n_elements=30, EI=EI, mass=MR)
    a = fe.element_length
    w_fe = _static(fe, fe.node_positions()[1:-1], k * a, P, L / 2)
    w_modal = _static(EulerBernoulliRail(length=L, n_modes=90, EI=EI, mass=MR),
                      fe.node_positions()[1:-1], k * a, P, L / 2)
    assert w_fe == pytest.approx(w_modal, rel=2e-3)
    assert w_fe == pytest.approx(w0, rel=5e-3)
    # supports half-way between nodes (each pad interpolated on its element), same spacing
    fe2 = FiniteElementRail(length=L, n_elements=30, EI=EI, mass=MR)
    mid = fe2.node_positions()[:-1] + a / 2
    w_mid = _static(fe2, mid, k * a, P, L / 2)
    assert w_mid == pytest.approx(w0, rel=1e-2)
    # a support off the nodes couples the four values of its element, in proportion to N(x)
    row = fe2.mode_values(mid[3])[0]
    assert np.count_nonzero(row) == 4
    assert row[fe2.modal_names().index("w_r3")] + row[fe2.modal_names().index("w_r4")] == pytest.approx(1.0)


def test_pinned_frequencies_through_derive():
    L, ne = 10.0, 20
    m = lg.Model("fe_modes")
    rail = FiniteElementRail(length=L, n_elements=ne, EI=EI, mass=MR).add_to(m)
    assert len(rail.coordinates) == 2 * (ne + 1) - 2    # pinned: w_0 = w_n = 0
    Mm, _, K = linear_matrices(lg.derive(m))
    w = np.sqrt(eigh(K, Mm, eigvals_only=True))[:5]
    exact = pinned_frequencies(L, EI, MR, 5)
    np.testing.assert_allclose(w, exact, rtol=5e-4)
    np.testing.assert_allclose(w, rail.natural_frequencies(5), rtol=1e-9)
    assert np.all(w >= exact * (1 - 1e-9))            # a conforming Ritz model is stiffer than the beam
    # Timoshenko elements: the exact simply supported Timoshenko frequencies, below Euler-Bernoulli's
    tim = FiniteElementRail(length=L, n_elements=ne, EI=EI, mass=MR, element="timoshenko", kappa_GA=KGA, rotary_inertia=RHOI)
    mt = lg.Model("fe_timo")
    tim.add_to(mt)
    Mt, _, Kt = linear_matrices(lg.derive(mt))
    wt = np.sqrt(eigh(Kt, Mt, eigvals_only=True))[:4]
    ref = np.sort(TimoshenkoRail(L, 4, EI, MR, KGA, RHOI).modal_frequencies())
    np.testing.assert_allclose(wt, ref, rtol=1e-3)
    assert np.all(wt < exact[:4])
    stiff = FiniteElementRail(length=L, n_elements=ne, EI=EI, mass=MR, element="timoshenko", kappa_GA=KGA * 1e6,
                              rotary_inertia=1e-9)
    np.testing.assert_allclose(stiff.natural_frequencies(5), rail.natural_frequencies(5), rtol=1e-6)


def test_end_conditions_and_gravity():
    L, ne = 8.0, 16
    for ends, n_fixed in (("pinned", 2), ("clamped", 4), ("free", 0)):
        r = FiniteElementRail(length=L, n_elements=ne, EI=EI, mass=MR, ends=ends)
        assert r.n_modes == 2 * (ne + 1) - n_fixed
        w = r.natural_frequencies()
        assert np.count_nonzero(w < 1.0) == (2 if ends == "free" else 0)   # free: rigid bounce and pitch
    # clamped-clamped fundamental: (4.7300 / L)^2 sqrt(EI/m)
    r = FiniteElementRail(length=L, n_elements=ne, EI=EI, mass=MR, ends="clamped")
    assert r.natural_frequencies(1)[0] == pytest.approx((4.730041 / L) ** 2 * np.sqrt(EI / MR), rel=1e-4)
    # the rail's weight: the static sag of a pinned beam, 5 m g L^4 / (384 EI) at mid-span
    m = lg.Model("fe_weight")
    rail = FiniteElementRail(length=L, n_elements=ne, EI=EI, mass=MR, gravity=True).add_to(m)
    eom = lg.derive(m)
    Mm, _, K = linear_matrices(eom)
    ev = NumpyEvaluator(eom)
    a0 = ev.rhs(0.0, np.zeros(ev.nx), ev.param_vector(), np.zeros(0), np.zeros(0), np.zeros(0))[ev.n:]
    q = np.linalg.solve(K, Mm @ a0)
    assert rail.static_deflection_from(q, L / 2)[0] == pytest.approx(5 * MR * 9.81 * L ** 4 / (384 * EI), rel=1e-9)


def test_moving_contact_shape_is_piecewise_on_elements():
    L, ne = 3.0, 3
    m = lg.Model("fe_shape")
    rail = FiniteElementRail(length=L, n_elements=ne, EI=EI, mass=MR).add_to(m)
    sp_x = m.parameter("x0", 0.0) + m.parameter("V", 1.0) * m.t
    shapes = rail.shape(sp_x)
    for xv in (0.0, 0.4, 1.0, 1.7, 2.99, 3.0):
        vals = [float(s.subs({m.t: xv}).subs(m.defaults)) for s in shapes]
        np.testing.assert_allclose(vals, rail.mode_values(xv)[0], atol=1e-12)
    zw = m.coordinate("z_w")
    MovingContact("c1", rail, wheel=zw, x0=0.5, speed=10.0, law=lambda d, v: 1e8 * d).add_to(m)
    eom = lg.derive(m)
    assert len(eom.events) >= ne   # the node crossings x_c = x_i are located events


@pytest.mark.slow
def test_moving_load_low_speed_follows_quasi_static_line():
    from lagrange_gen.runtime.simulate import static_equilibrium

    L, ne, P, x0, V = 6.0, 12, 1.0e5, 2.0, 0.5
    m = lg.Model("fe_moving_load")
    rail = FiniteElementRail(length=L, n_elements=ne, EI=EI, mass=MR, damping=2e3).add_to(m)
    # supports between the nodes, so that the load passes over stiff and soft points
    DiscreteSupports(rail.node_positions()[:-1] + 0.25, k_pad=5e7, c_pad=2e4).add_to(m, rail)
    xc = x0 + m.parameter("V", V) * m.t
    m.load("P", along=rail.deflection(xc), force=P)
    m.output("w_load", rail.deflection(xc))
    eom = lg.derive(m)
    system = lg.build(eom, jacobian=False)
    q0 = static_equilibrium(system)
    t = np.linspace(0.0, 2.0, 401)
    res = lg.simulate(system, t, y0=np.concatenate([q0, 0 * q0]))
    _, _, K = linear_matrices(eom)
    xs = x0 + V * t
    quasi = np.array([rail.mode_values(x)[0] @ np.linalg.solve(K, P * rail.mode_values(x)[0]) for x in xs])
    w = res.outputs["w_load"]
    assert quasi.max() - quasi.min() > 0.01 * quasi.max()          # the line is not flat (supports vary)
    np.testing.assert_allclose(w, quasi, rtol=1e-3)
    np.testing.assert_allclose(np.diagonal(rail.deflection_from(res, xs)), w, rtol=1e-9, atol=1e-15)


def test_bad_inputs_raise_track_error():
    with pytest.raises(TrackError, match="n_elements must be an integer >= 1"):
        FiniteElementRail(length=10.0, n_elements=0, EI=EI, mass=MR)
    with pytest.raises(TrackError, match="element must be one of"):
        FiniteElementRail(length=10.0, n_elements=4, EI=EI, mass=MR, element="rayleigh")
    with pytest.raises(TrackError, match="ends must be one of"):
        FiniteElementRail(length=10.0, n_elements=4, EI=EI, mass=MR, ends="hinged")
    with pytest.raises(TrackError, match="Timoshenko elements need kappa_GA"):
        FiniteElementRail(length=10.0, n_elements=4, EI=EI, mass=MR, element="timoshenko")
    with pytest.raises(TrackError, match="for element='timoshenko' only"):
        FiniteElementRail(length=10.0, n_elements=4, EI=EI, mass=MR, kappa_GA=KGA)
    with pytest.raises(TrackError, match="EI"):
        FiniteElementRail(length=10.0, n_elements=4, EI=-1.0, mass=MR)
    r = FiniteElementRail(length=10.0, n_elements=4, EI=EI, mass=MR)
    with pytest.raises(TrackError, match="outside rail"):
        r.mode_values(10.5)
    with pytest.raises(TrackError, match="not in a model yet"):
        r.deflection(1.0)
    with pytest.raises(TrackError, match="no wavenumbers"):
        r.wavenumbers()
    m = lg.Model("fe_bad")
    r.add_to(m)
    with pytest.raises(TrackError, match="already in model"):
        r.add_to(m)
    with pytest.raises(TrackError, match="expected the 8 nodal values"):
        r.static_deflection_from(np.zeros(3), 1.0)
    with pytest.raises(TrackError, match="outside rail"):   # a pad on a pinned end node
        DiscreteSupports([0.0, 2.0], k_pad=1e7).add_to(m, r)
    free = FiniteElementRail(length=10.0, n_elements=4, EI=EI, mass=MR, ends="free", prefix="f")
    free.add_to(m)
    DiscreteSupports([0.0, 10.0], k_pad=1e7, prefix="t").add_to(m, free)   # free ends: pads at the ends are fine


def test_moving_hertz_contact_forces_follow_the_element_under_the_wheel():
    """One contact element per rail element: the generalised forces are F N(x_c(t)) on the rail, -F on the wheel."""
    from lagrange_gen import components

    L, ne, C_H, x0, V, pen = 3.0, 4, 8.7e10, 0.2, 1.0, 1.0e-4
    m = lg.Model("fe_hertz")
    rail = FiniteElementRail(length=L, n_elements=ne, EI=EI, mass=MR).add_to(m)
    zw = m.coordinate("z_w")
    m.kinetic_energy += 450.0 * zw.diff(m.t) ** 2
    MovingContact("c1", rail, wheel=zw, x0=x0, speed=V, law=components.Hertz(C_H=C_H)).add_to(m)
    assert sum(name.startswith("c1_e") for name in m.elements) == ne   # x0 on the first element: all ahead
    eom = lg.derive(m)
    Mm, _, _ = linear_matrices(eom)
    ev = NumpyEvaluator(eom)
    iw = [str(q.func.__name__) for q in eom.q].index("z_w")
    F = C_H * pen ** 1.5
    for t in (0.3, 0.9, 1.3, 2.2, 2.7):       # elements 0, 1, 2, 3, 3
        x = np.zeros(ev.nx)
        x[iw] = pen                            # rail undeformed: the penetration is z_w
        f = Mm @ ev.rhs(t, x, ev.param_vector(), np.zeros(0), np.zeros(0), np.zeros(0))[ev.n:]
        rows = [i for i in range(ev.n) if i != iw]
        np.testing.assert_allclose(f[rows], F * rail.mode_values(x0 + V * t)[0], rtol=1e-9, atol=1e-9 * F)
        assert f[iw] == pytest.approx(-F, rel=1e-9)
