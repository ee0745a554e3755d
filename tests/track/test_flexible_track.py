"""Flexible track (lagrange_gen.track rail/supports/contact/defects) against closed forms.

- static deflection under one load vs the beam on elastic foundation w0 = P beta / (2 k),
  beta = (k / 4EI)^(1/4), discrete supports smeared as k = k_pad / spacing, converging as the
  number of modes and supports grows;
- the sleeper-passing frequency V / spacing in the contact-force spectrum;
- modal convergence of the contact force against the number of modes N;
- explicit-time shape functions: the derived rhs against a hand-written one (penetration rate
  with the partial time derivative, generalised forces F sin(k pi x_c / L));
- Timoshenko modal frequencies; the defect shapes; bad inputs.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen import components
from lagrange_gen.runtime.evaluators.numpy_eval import NumpyEvaluator
from lagrange_gen.runtime.linear import linear_matrices
from lagrange_gen.runtime.simulate import static_equilibrium
from lagrange_gen.track import DiscreteSupports, EulerBernoulliRail, MovingContact, OneSidedLinear, TimoshenkoRail, TrackError, bump, flat_depth, linearised_hertz_stiffness, uniform_positions, wheel_flat, dipped_joint, axle_delays

EI, MR = 6.625e6, 60.64  # UIC60 rail: bending stiffness (N m^2), mass per length (kg/m)


def _static_point_load(n_modes: int, spacing: float, k_found: float, L: float = 24.0, P: float = 1.0e5) -> float:
    """Rail deflection under a static load P at L/2 (between two supports), through derive."""
    m = lg.Model(f"boef_{n_modes}")
    rail = EulerBernoulliRail(length=L, n_modes=n_modes, EI=EI, mass=MR).add_to(m)
    DiscreteSupports(uniform_positions(L, spacing), k_pad=k_found * spacing).add_to(m, rail)
    m.load("P", along=rail.deflection(L / 2), force=P)
    eom = lg.derive(m)
    Mm, _, K = linear_matrices(eom)
    ev = NumpyEvaluator(eom)
    x0 = np.zeros(ev.nx)
    a0 = ev.rhs(0.0, x0, ev.param_vector(), np.zeros(0), np.zeros(0), np.zeros(0))[ev.n:]
    q = np.linalg.solve(K, Mm @ a0)  # f = f0 - K q (linear): K q = f0 = M a0
    return float(rail.static_deflection_from(q, L / 2)[0])


@pytest.mark.slow
def test_static_deflection_converges_to_beam_on_elastic_foundation():
    k, P = 1.0e8, 1.0e5  # foundation modulus (N/m^2), load (N)
    beta = (k / (4 * EI)) ** 0.25
    w0 = P * beta / (2 * k)
    errs = []
    for n_modes, spacing in ((20, 1.2), (40, 0.6), (80, 0.3)):
        w = _static_point_load(n_modes, spacing, k, P=P)
        errs.append(abs(w / w0 - 1))
    # discrete supports are softer between sleepers, and coarse truncation misses the peak: both vanish
    assert errs[0] > errs[1] > errs[2], errs
    assert errs[2] < 0.01, errs


def test_timoshenko_modes_and_euler_bernoulli_limit():
    L, N = 10.0, 4
    kGA, rI = 2.5e8, 0.24  # UIC60-like shear stiffness (N) and rotary inertia (kg m)
    from scipy.linalg import eigh

    for shear, rot, tol in ((kGA, rI, 1e-9), (kGA * 1e4, rI * 1e-4, None)):
        m = lg.Model("timo")
        rail = TimoshenkoRail(length=L, n_modes=N, EI=EI, mass=MR, kappa_GA=shear, rotary_inertia=rot).add_to(m)
        Mm, _, K = linear_matrices(lg.derive(m))
        w = np.sqrt(eigh(K, Mm, eigvals_only=True))
        if tol is not None:
            bend = np.sort(rail.modal_frequencies())
            np.testing.assert_allclose(w[:N], bend, rtol=1e-8)
            eb = (np.arange(1, N + 1) * math.pi / L) ** 2 * math.sqrt(EI / MR)
            assert np.all(bend < eb)  # shear and rotary inertia soften the rail
        else:
            eb = (np.arange(1, N + 1) * math.pi / L) ** 2 * math.sqrt(EI / MR)
            np.testing.assert_allclose(w[:N], eb, rtol=1e-3)


def test_moving_contact_rhs_with_explicit_time():
    """The penetration rate carries d/dt sin(k pi (x0 + V t)/L); the rail mode gets F sin(...)."""
    L, N, x0, V, kc, cc, mw = 5.0, 3, 1.0, 7.0, 2.0e7, 3.0e3, 500.0
    m = lg.Model("explicit_t")
    rail = EulerBernoulliRail(length=L, n_modes=N, EI=EI, mass=MR).add_to(m)
    zw = m.coordinate("z_w")
    m.kinetic_energy += mw / 2 * zw.diff(m.t) ** 2
    r = m.input("r")
    MovingContact("c", rail, wheel=zw, x0=x0, speed=V, law=lambda d, v: kc * d + cc * v, irregularity=r).add_to(m)
    eom = lg.derive(m)
    ev = NumpyEvaluator(eom)
    rng = np.random.default_rng(3)
    q, qd = rng.normal(scale=1e-3, size=N + 1), rng.normal(scale=1e-2, size=N + 1)
    t, w, wd = 0.123, np.array([2e-4]), np.array([-3e-3])
    acc = ev.rhs(t, np.concatenate([q, qd]), ev.param_vector(), w, wd, np.zeros(1))[N + 1:]
    b = np.arange(1, N + 1) * math.pi / L
    xc = x0 + V * t
    s, c = np.sin(b * xc), np.cos(b * xc)
    delta = q[N] - s @ q[:N] - w[0]
    ddelta = qd[N] - s @ qd[:N] - (b * V * c) @ q[:N] - wd[0]
    F = kc * delta + cc * ddelta
    mm = MR * L / 2
    expect_rail = (-EI * b ** 4 * L / 2 * q[:N] + F * s) / mm
    np.testing.assert_allclose(acc[:N], expect_rail, rtol=1e-10)
    np.testing.assert_allclose(acc[N], -F / mw, rtol=1e-10)
    out = ev.output_values(t, np.concatenate([q, qd]), ev.param_vector(), w, wd, np.zeros(1))
    names = list(ev.outputs)
    assert out[names.index("w_c")] == pytest.approx(s @ q[:N], rel=1e-12)
    assert out[names.index("F_c")] == pytest.approx(F, rel=1e-10)


# ------------------------------------------------------------------ compiled wheel on track
SPACING, LENGTH, X0, SPEED, LOAD, C_H = 0.6, 18.0, 2.5, 50.0, 8.0e4, 8.7e10


def _wheel_on_track(n_modes: int):
    """A 900 kg wheel under a static load on a discretely supported rail; speed is a parameter."""
    m = lg.Model(f"wheel_track_n{n_modes}")
    rail = EulerBernoulliRail(length=LENGTH, n_modes=n_modes, EI=EI, mass=MR).add_to(m)
    DiscreteSupports(uniform_positions(LENGTH, SPACING), k_pad=6.0e7, c_pad=4.0e4).add_to(m, rail)
    zw = m.coordinate("z_w")
    m.kinetic_energy += 900.0 / 2 * zw.diff(m.t) ** 2
    contact = MovingContact("c1", rail, wheel=zw, x0=X0, speed=m.parameter("V", SPEED), law=components.Hertz(C_H=C_H))
    contact.add_to(m)
    m.load("W", along=zw, force=LOAD)
    return m, rail, contact


def _run(n_modes: int):
    m, rail, contact = _wheel_on_track(n_modes)
    system = lg.build(lg.derive(m), jacobian=False)
    t = np.arange(0.0, 0.24, 2.5e-4)
    contact.check_run(t[-1])
    guess = np.zeros(system.n)
    guess[list(system.coordinates).index("z_w")] = 1e-3  # in contact: the Hertz law has a tangent
    q0 = static_equilibrium(system, q0=guess)
    res = lg.simulate(system, t, y0=np.concatenate([q0, np.zeros_like(q0)]), rtol=1e-7, atol=1e-10)
    return res, rail, contact


@pytest.fixture(scope="module")
def runs():
    return {n: _run(n) for n in (30, 60, 90)}  # 30 sleeper bays on the rail


def _force_spectrum(res):
    keep = res.t >= 0.04
    F = res.outputs["F_c1"][keep]
    F = (F - F.mean()) * np.hanning(F.size)
    nfft = 8 * F.size
    freq = np.fft.rfftfreq(nfft, res.t[1] - res.t[0])
    return freq, np.abs(np.fft.rfft(F, nfft))


def _passing_amplitude(res) -> float:
    """Amplitude (N) of the contact force's component at the sleeper-passing frequency V / a."""
    keep = res.t >= 0.04
    F = res.outputs["F_c1"][keep]
    return float(2 * abs(np.mean((F - F.mean()) * np.exp(-2j * np.pi * SPEED / SPACING * res.t[keep]))))


@pytest.mark.slow
def test_sleeper_passing_frequency_in_contact_force(runs):
    res, rail, contact = runs[90]
    F = res.outputs["F_c1"]
    assert np.all(F > 0)  # stays in contact
    assert F.mean() == pytest.approx(LOAD, rel=0.02)
    freq, amp = _force_spectrum(res)
    band = (freq > 20) & (freq < 400)
    f_peak = freq[band][np.argmax(amp[band])]
    assert f_peak == pytest.approx(SPEED / SPACING, abs=3.0)  # 83.3 Hz
    # the rail deflection output under the wheel matches the modal sum recomputed after the run
    np.testing.assert_allclose(res.outputs["w_c1"], contact.rail_deflection_from(res), atol=1e-12)


@pytest.mark.slow
def test_contact_force_converges_with_modes(runs):
    """The force history converges as N grows; the sleeper-passing part needs N > 2 L / a."""
    keep = runs[90][0].t >= 0.04
    ref = runs[90][0].outputs["F_c1"][keep]
    errs = {n: float(np.sqrt(np.mean((runs[n][0].outputs["F_c1"][keep] - ref) ** 2))) for n in (30, 60)}
    assert errs[60] < 0.35 * errs[30], errs
    amps = {n: _passing_amplitude(runs[n][0]) for n in (30, 60, 90)}
    # N = 30 (one mode per sleeper bay) cannot bend the rail between the sleepers: the passing
    # component is several times too small; N = 60 (2 L / a) is within 30 % of N = 90
    assert amps[90] > 5 * amps[30], amps
    assert abs(amps[60] / amps[90] - 1) < 0.3, amps
    # the quasi-static deflection under the wheel converges fast (modal series ~ N^-3)
    w = {n: float(np.mean(runs[n][0].outputs["w_c1"][keep])) for n in (30, 60, 90)}
    assert abs(w[60] - w[90]) < 0.5 * abs(w[30] - w[90]), w


# ------------------------------------------------------------------ defects and bad inputs
def test_defects_closed_forms():
    R, Lf, V = 0.46, 0.05, 20.0
    d = flat_depth(Lf, R)
    assert d == pytest.approx(Lf ** 2 / (16 * R))
    t = np.linspace(0, 0.2, 200001)
    r = wheel_flat(t, V, R, Lf, t_first=0.01)
    assert r.max() == pytest.approx(d, rel=1e-6)
    period = 2 * math.pi * R / V
    hits = t[1:][(r[1:] > 0) & (r[:-1] == 0)]
    assert np.diff(hits) == pytest.approx(np.full(hits.size - 1, period), abs=2e-6)
    sharp = wheel_flat(t, V, R, Lf, shape="sharp", repeat=False)
    assert sharp.max() == pytest.approx(d, rel=1e-6)
    assert abs(np.count_nonzero(sharp) - Lf / V / 1e-6) <= 2  # once, over L_f / V
    H, Lb, tau = 0.01, 0.5, 0.02
    y = bump(t, V, H, Lb, delay=tau, positive_down=False)
    assert y.max() == pytest.approx(H, rel=1e-6)
    assert t[np.argmax(y)] == pytest.approx(tau + Lb / (2 * V), abs=2e-6)
    assert np.all(y[(t < tau) | (t > tau + Lb / V)] == 0)
    np.testing.assert_array_equal(bump(t, V, H, Lb, delay=tau), -y)
    np.testing.assert_allclose(axle_delays([0.0, 2.5], V), [0.0, 2.5 / V])
    j = dipped_joint(t, V, x_joint=1.0, depth=2e-3, length=0.4)
    assert j.max() == pytest.approx(2e-3, rel=1e-6) and t[np.argmax(j)] == pytest.approx(1.0 / V, abs=2e-6)
    assert linearised_hertz_stiffness(8.7e10, 8e4) == pytest.approx(1.5 * 8.7e10 ** (2 / 3) * 8e4 ** (1 / 3))


def test_bad_inputs_raise_track_error():
    with pytest.raises(TrackError, match="n_modes"):
        EulerBernoulliRail(length=10, n_modes=0, EI=EI, mass=MR)
    with pytest.raises(TrackError, match="length"):
        EulerBernoulliRail(length=-1, n_modes=3, EI=EI, mass=MR)
    m = lg.Model("bad")
    rail = EulerBernoulliRail(length=10.0, n_modes=3, EI=EI, mass=MR)
    with pytest.raises(TrackError, match="add_to"):
        rail.deflection(1.0)
    rail.add_to(m)
    with pytest.raises(TrackError, match="outside rail"):
        rail.deflection(12.0)
    with pytest.raises(TrackError, match="outside rail"):
        DiscreteSupports([1.0, 10.5], k_pad=1e8).add_to(m, rail)
    with pytest.raises(TrackError, match="increase"):
        DiscreteSupports([2.0, 1.0], k_pad=1e8)
    with pytest.raises(TrackError, match="k_ballast"):
        DiscreteSupports([2.0], k_pad=1e8, sleeper_mass=100.0)
    zw = m.coordinate("z_w")
    with pytest.raises(TrackError, match="speed"):
        MovingContact("c", rail, wheel=zw, x0=1.0, speed=-3.0, law=OneSidedLinear(1e9))
    with pytest.raises(TrackError, match="outside rail"):
        MovingContact("c", rail, wheel=zw, x0=11.0, speed=3.0, law=OneSidedLinear(1e9))
    c = MovingContact("c", rail, wheel=zw, x0=1.0, speed=3.0, law=OneSidedLinear(1e9)).add_to(m)
    with pytest.raises(TrackError, match="leaves rail"):
        c.check_run(5.0)
    c.check_run(2.0)
    with pytest.raises(TrackError, match="radius"):
        wheel_flat([0.0], 10.0, -0.4, 0.05)
    with pytest.raises(TrackError, match="shorter than the wheel diameter"):
        flat_depth(1.0, 0.4)


def test_shared_contact_force_rows_equal_plain_derivation(monkeypatch):
    """derive's shared-force path (a force acting on > 16 coordinates) gives the same equations."""
    import importlib

    derive_mod = importlib.import_module("lagrange_gen.derivation.derive")  # the module, not lg.derive

    def build(threshold):
        monkeypatch.setattr(derive_mod, "_SHARED_FORCE_ROWS", threshold)
        m = lg.Model("shared_rows")
        rail = EulerBernoulliRail(length=6.0, n_modes=20, EI=EI, mass=MR).add_to(m)
        DiscreteSupports(uniform_positions(6.0, 0.6), k_pad=6e7, c_pad=4e4).add_to(m, rail)
        zw = m.coordinate("z_w")
        m.kinetic_energy += 900.0 / 2 * zw.diff(m.t) ** 2
        MovingContact("c", rail, wheel=zw, x0=1.0, speed=m.parameter("V", 30.0),
                      law=lambda d, v: C_H * sp.Max(0, d) ** sp.Rational(3, 2) + 1e3 * v).add_to(m)
        return lg.derive(m).forcing

    shared, plain = build(16), build(10 ** 9)
    assert list(shared) == list(plain)


def test_three_layer_support_static_springs_in_series():
    """One support under a one-mode rail: the load sees k_modal + (1/k_p + 1/k_b + 1/k_f)^-1."""
    L, P, kp, kb, kf, ms, mb, g = 4.0, 5.0e4, 1.2e8, 1.8e8, 6.5e7, 125.0, 400.0, 9.81
    k_modal = EI * (math.pi / L) ** 4 * L / 2
    k_series = 1 / (1 / kp + 1 / kb + 1 / kf)
    for gravity in (False, True):
        m = lg.Model(f"three_layer_{int(gravity)}")
        rail = EulerBernoulliRail(length=L, n_modes=1, EI=EI, mass=MR).add_to(m)
        sup = DiscreteSupports([L / 2], k_pad=kp, c_pad=5e4, sleeper_mass=ms, k_ballast=kb, c_ballast=6e4,
                               ballast_mass=mb, k_subgrade=kf, c_subgrade=3e4, gravity=gravity).add_to(m, rail)
        assert sup.layers == 3 and sup.n_coordinates() == 2
        m.load("P", along=rail.deflection(L / 2), force=P)
        eom = lg.derive(m)
        Mm, _, K = linear_matrices(eom)
        ev = NumpyEvaluator(eom)
        f0 = Mm @ ev.rhs(0.0, np.zeros(ev.nx), ev.param_vector(), np.zeros(0), np.zeros(0), np.zeros(0))[ev.n:]
        q = np.linalg.solve(K, f0)
        w_rail, zs, zb = rail.static_deflection_from(q[:1], L / 2)[0], q[1], q[2]
        if not gravity:
            assert w_rail == pytest.approx(P / (k_modal + k_series), rel=1e-9)
        else:  # the sleeper and ballast weights load the springs below them
            assert kb * (zs - zb) == pytest.approx(kp * (w_rail - zs) + ms * g, rel=1e-9)
            assert kf * zb == pytest.approx(kp * (w_rail - zs) + (ms + mb) * g, rel=1e-9)


def test_pad_elements_and_expanded_pad_energy_agree():
    """pad_elements=True (one element per pad) and the expanded quadratic forms give the same M, C, K."""
    mats = []
    for elements in (True, False):
        m = lg.Model(f"pads_{int(elements)}")
        rail = EulerBernoulliRail(length=3.0, n_modes=6, EI=EI, mass=MR).add_to(m)
        DiscreteSupports(uniform_positions(3.0, 0.6), k_pad=1.2e8, c_pad=5e4, sleeper_mass=125.0, k_ballast=1.8e8,
                         c_ballast=6e4, pad_elements=elements).add_to(m, rail)
        mats.append(linear_matrices(lg.derive(m)))
    for a, b in zip(*mats):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-6 * np.abs(b).max())


def test_ballast_shear_couples_neighbouring_blocks():
    m = lg.Model("shear")
    rail = EulerBernoulliRail(length=2.4, n_modes=3, EI=EI, mass=MR).add_to(m)
    kw, kf = 7.8e7, 6.5e7
    DiscreteSupports(uniform_positions(2.4, 0.6), k_pad=1.2e8, sleeper_mass=125.0, k_ballast=1.8e8, ballast_mass=400.0,
                     k_subgrade=kf, k_shear=kw).add_to(m, rail)
    eom = lg.derive(m)
    K = linear_matrices(eom)[2]
    names = [c.func.__name__ for c in eom.q]
    b1, b2, b4 = names.index("zb_s1"), names.index("zb_s2"), names.index("zb_s4")
    assert K[b1, b2] == pytest.approx(-kw) and K[b1, b4] == 0.0
    assert K[b1, b1] == pytest.approx(1.8e8 + kf + kw)  # end block: one neighbour
    assert K[b2, b2] == pytest.approx(1.8e8 + kf + 2 * kw)


def test_shared_force_levers_read_off_the_deflection():
    """derive's levers -dd/dq_i of a large element, read off the terms of d: the derivative where d is
    linear in q_i, None (the backend's derivative is used) where it is not or the coefficient is non-smooth."""
    from lagrange_gen.derivation.derive import _linear_levers, _put_in

    a, b, c, x, y, z, V, t = sp.symbols("a b c x y z V t")
    d = 3 * x - sp.sin(0.5 * V * t + 1.0) * y + c + sp.Abs(a) * b + z ** 2
    levers = _linear_levers(d, [x, y, b, z])
    assert levers[:2] == [-3, sp.sin(0.5 * V * t + 1.0)] and levers[2] is None and levers[3] is None
    for s, lev in zip([x, y], levers):
        assert sp.simplify(lev + d.diff(s)) == 0
    # the unevaluated Max of _put_in is sympy's own Max when nothing simplifies
    dd = sp.Symbol("dd")
    law = 2 * sp.Max(dd, 0) ** sp.Rational(3, 2)
    pen = x - sp.sin(V * t) * y
    assert _put_in(law, {dd: pen}) == law.xreplace({dd: pen})
