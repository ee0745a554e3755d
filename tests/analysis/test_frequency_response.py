"""Frequency response (lagrange_gen.analysis.frequency): closed forms, the wheelbase filter, the
response PSD against time-domain simulation, ride indices from the PSD, bad input."""
from __future__ import annotations

import numpy as np
import pytest

import lagrange_gen as lg
from lagrange_gen.analysis import ride
from lagrange_gen import track
from lagrange_gen.analysis import frequency as fq
from lagrange_gen.common.errors import DataError, LagrangeGenError, ModelError

MASS, K, C = 2.0, 800.0, 3.0          # the 1-DOF oscillator
V, L = 20.0, 2.5                      # speed (m/s) and wheelbase (m) of the pitch-plane model


def _oscillator(force: bool = False) -> lg.Model:
    m = lg.Model("lg_freq_oscillator" + ("_force" if force else ""))
    t = m.t
    mass, k, c = m.parameters(mass=MASS, k=K, c=C)
    z = m.coordinates("z")
    m.kinetic_energy = mass * z.diff(t) ** 2 / 2
    if force:
        F = m.input("F")
        m.element("spring", deflection=z, stiffness=k, damping=c)
        m.load("push", along=z, force=F)
    else:
        w = m.input("w")
        m.element("spring", deflection=z - w, stiffness=k, damping=c)
    m.output("acc", z.diff(t, 2))
    return m


def _pitch_plane() -> lg.Model:
    """Two-axle pitch-plane body: bounce z and pitch theta on two suspensions at +-a (a = L/2)."""
    m = lg.Model("lg_freq_pitch_plane")
    t = m.t
    M, J, k, c, a = m.parameters(M=1200.0, J=900.0, k=3.0e4, c=2.0e3, a=L / 2)
    z, th = m.coordinates("z theta")
    w1, w2 = m.inputs("w1 w2")
    m.kinetic_energy = (M * z.diff(t) ** 2 + J * th.diff(t) ** 2) / 2
    m.element("front", deflection=z + a * th - w1, stiffness=k, damping=c)
    m.element("rear", deflection=z - a * th - w2, stiffness=k, damping=c)
    m.output("acc", z.diff(t, 2))
    m.output("acc_front", (z + a * th).diff(t, 2))
    m.output("defl_front", z + a * th - w1)
    return m


@pytest.fixture(scope="module")
def pitch_eom():
    return lg.derive(_pitch_plane())


@pytest.fixture(scope="module")
def excitation():
    return fq.wheel_excitation("german-low", ["w1", "w2"], [0.0, L])


# ----------------------------------------------------------------------------- closed forms
def test_force_frf_of_oscillator_matches_closed_form():
    eom = lg.derive(_oscillator(force=True))
    f = np.geomspace(0.1, 50.0, 400)
    s = 2j * np.pi * f
    H = fq.frf(eom, "F", ["z", "acc", "spring"], f)
    assert H.shape == (3, 1, f.size)
    Hz = 1.0 / (MASS * s ** 2 + C * s + K)
    np.testing.assert_allclose(H[0, 0], Hz, rtol=1e-8)
    np.testing.assert_allclose(H[1, 0], s ** 2 * Hz, rtol=1e-8)
    np.testing.assert_allclose(H[2, 0], (K + C * s) * Hz, rtol=1e-8)   # element force k d + c d'


def test_base_excitation_transmissibility_matches_closed_form():
    eom = _oscillator()                       # a Model is derived on the way
    fn = np.sqrt(K / MASS) / (2 * np.pi)
    zeta = C / (2 * np.sqrt(K * MASS))
    f = np.geomspace(0.05, 20.0, 600) * fn
    r = f / fn
    closed = np.sqrt((1 + (2 * zeta * r) ** 2) / ((1 - r ** 2) ** 2 + (2 * zeta * r) ** 2))
    T = fq.transmissibility(eom, "w", "z", f)
    np.testing.assert_allclose(T, closed, rtol=1e-8)
    # the resonance peak is where it should be, and the isolation starts above sqrt(2) f_n
    assert abs(f[np.argmax(T)] / fn - np.sqrt(1 - 2 * zeta ** 2) / 1) < 0.02
    assert np.all(T[r > np.sqrt(2) * 1.01] < 1.0) and np.all(T[r < np.sqrt(2) * 0.99] > 1.0)


def test_linearised_about_the_static_equilibrium_under_gravity():
    """A quarter car with a cubic tyre under gravity: the FRF uses the tangent tyre stiffness
    kt + 3 k3 d0^2 at the static deflection d0, not the stiffness at q = 0."""
    m = lg.Model("lg_freq_quarter_gravity")
    t = m.t
    mb, mw, ks, cs, kt, k3, g = m.parameters(mb=300.0, mw=40.0, ks=2.0e4, cs=1500.0, kt=2.0e5, k3=1.0e9, g=9.81)
    zb, zw = m.coordinates("z_b z_w")
    w = m.input("w")
    m.kinetic_energy = (mb * zb.diff(t) ** 2 + mw * zw.diff(t) ** 2) / 2
    m.potential_energy = g * (mb * zb + mw * zw)
    m.element("susp", deflection=zb - zw, stiffness=ks, damping=cs)
    m.element("tyre", deflection=zw - w, stiffness=kt, force=lambda d, v: k3 * d ** 3)
    ss = fq.state_space_model(lg.derive(m), ["z_b", "tyre"])
    d0 = ss.q0[1]
    assert ss.q0[0] - ss.q0[1] == pytest.approx(-300 * 9.81 / 2.0e4, rel=1e-6)   # spring sag
    assert 2.0e5 * d0 + 1e9 * d0 ** 3 == pytest.approx(-340 * 9.81, rel=1e-8)     # tyre carries all
    kt_eff = 2.0e5 + 3e9 * d0 ** 2
    f = np.geomspace(0.3, 30.0, 40)
    H = fq.frf(ss, "w", "z_b", f)[0, 0]
    for fk, h in zip(f, H):
        s = 2j * np.pi * fk
        Z = np.array([[300 * s ** 2 + 1500 * s + 2e4, -(1500 * s + 2e4)],
                      [-(1500 * s + 2e4), 40 * s ** 2 + 1500 * s + 2e4 + kt_eff]])
        assert h == pytest.approx(np.linalg.solve(Z, [0.0, kt_eff])[0], rel=1e-6)


def test_half_dof_maxwell_element_matches_closed_form():
    """A mass on a spring k1 and a Maxwell element (k2 in series with c; the massless node y is a
    half DOF): H = (k1 + Km) / (M s^2 + k1 + Km), Km = k2 c s / (k2 + c s)."""
    m = lg.Model("lg_freq_maxwell")
    t = m.t
    M, k1, k2, c = m.parameters(M=10.0, k1=1000.0, k2=3000.0, c=50.0)
    z, y = m.coordinates("z y")
    w = m.input("w")
    m.kinetic_energy = M * z.diff(t) ** 2 / 2
    m.element("spring", deflection=z - w, stiffness=k1)
    m.element("series_spring", deflection=z - y, stiffness=k2)
    m.element("damper", deflection=y - w, damping=c)
    eom = lg.derive(m)
    assert [q.func.__name__ for q in eom.half_dof] == ["y"]
    f = np.geomspace(0.1, 30.0, 60)
    s = 2j * np.pi * f
    Km = 3000.0 * 50.0 * s / (3000.0 + 50.0 * s)
    H = fq.frf(eom, "w", ["z", "y"], f)
    np.testing.assert_allclose(H[0, 0], (1000.0 + Km) / (10.0 * s ** 2 + 1000.0 + Km), rtol=1e-8)
    # the node: damper force = series spring force, c s (y - w) = k2 (z - y)
    np.testing.assert_allclose(H[1, 0], (3000.0 * H[0, 0] + 50.0 * s) / (3000.0 + 50.0 * s), rtol=1e-8)


def test_frf_reuses_a_state_space_model(pitch_eom):
    ss = fq.state_space_model(pitch_eom, ["z", "acc"])
    f = np.array([0.5, 1.0, 3.0])
    np.testing.assert_allclose(fq.frf(ss, "w2", "acc", f), fq.frf(pitch_eom, "w2", "acc", f), rtol=1e-12)
    assert ss.A.shape == (4, 4) and ss.B.shape == (3, 4, 2) and ss.D.shape == (3, 2, 2)


# ----------------------------------------------------------------------------- wheelbase filter
def test_wheelbase_filter_nulls(pitch_eom, excitation):
    f = np.geomspace(0.3, 20.0, 3001)
    f = np.unique(np.concatenate([f, (2 * np.arange(5) + 1) * V / (2 * L)]))   # the bounce nulls
    res = fq.response_psd(pitch_eom, ["z", "theta"], excitation, V, f=f)
    H = fq.frf(pitch_eom, ["w1", "w2"], ["z", "theta"], f)
    w = 2 * np.pi * f
    delay = np.exp(-1j * w * L / V)
    # symmetric body: bounce sees both wheels alike, pitch sees them opposite
    tol = {"rtol": 1e-9, "atol": 1e-12 * np.abs(H).max()}
    np.testing.assert_allclose(res.transfer[0, 0], H[0, 0] * (1 + delay), **tol)
    np.testing.assert_allclose(res.transfer[0, 1], H[1, 0] * (1 - delay), **tol)
    np.testing.assert_allclose(H[0, 0], H[0, 1], **tol)
    np.testing.assert_allclose(H[1, 0], -H[1, 1], **tol)
    np.testing.assert_allclose(np.abs(res.transfer[0, 0]), np.abs(H[0, 0]) * np.abs(1 + delay), **tol)
    # bounce nulls at f = (2m+1) V / (2 L), pitch nulls at f = m V / L
    for fnull in (2 * np.arange(4) + 1) * V / (2 * L):
        i = int(np.argmin(np.abs(f - fnull)))
        assert res["z"][i] < 1e-20 * res["z"].max()
    for fnull in np.arange(1, 4) * V / L:
        i = int(np.argmin(np.abs(f - fnull)))
        assert res["theta"][i] < 1e-6 * res["theta"].max()


# ----------------------------------------------------------------------------- PSD vs time domain
@pytest.mark.slow
def test_response_rms_matches_time_domain_simulation(pitch_eom, excitation):
    outputs = ["acc", "acc_front", "defl_front", "front", "theta"]
    res = fq.response_psd(pitch_eom, outputs, excitation, V)
    rms_fd = res.rms()
    system = lg.build(pitch_eom)
    dt, T, settle = 0.002, 400.0, 20.0
    t = np.arange(0.0, T, dt)
    names = {(0, "left", "vertical"): "w1", (1, "left", "vertical"): "w2"}
    inputs = track.vehicle_inputs(t, V, [0.0, L], names, vertical_psd="german-low", seed=3)
    r = lg.simulate(system, t, inputs=inputs, method="exact")
    # the compiled evaluator (point-by-point path) gives the same linear model as the numpy one
    from lagrange_gen.runtime.evaluators import CompiledEvaluator
    ss_c = fq.state_space_model(pitch_eom, outputs, evaluator=CompiledEvaluator(system))
    ss_n = fq.state_space_model(pitch_eom, outputs)
    for a, b in ((ss_c.A, ss_n.A), (ss_c.B, ss_n.B), (ss_c.C, ss_n.C), (ss_c.D, ss_n.D)):
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-8 * np.abs(b).max())
    keep = t > settle
    sim = {"acc": r.outputs["acc"], "acc_front": r.outputs["acc_front"], "defl_front": r.outputs["defl_front"],
           "front": r.forces["front"], "theta": r.q[1]}
    for name in outputs:
        x = np.asarray(sim[name])[keep]
        rms_td = float(np.sqrt(np.mean((x - x.mean()) ** 2)))
        assert rms_td == pytest.approx(rms_fd[name], rel=0.05), name
    # ride indices from the PSD against the same indices from the time history
    fs = 1.0 / dt
    for name in ("acc", "acc_front"):
        ri = fq.ride_indices(pitch_eom, name, V, excitation)
        a = np.asarray(r.outputs[name])
        assert ri["weighting"] == "Wk"
        assert ri["a_w"] == pytest.approx(ride.weighted_rms("Wk", a, fs, settle=settle), rel=0.05)
        assert ri["sperling"] == pytest.approx(ride.sperling(a, fs, settle=settle), rel=0.02)
        assert ri["rms"] == pytest.approx(rms_fd[name], rel=1e-12)


def test_independent_profiles_add(pitch_eom):
    """Two independent profiles, one per wheel: the PSDs add (no cross term, no wheelbase filter)."""
    e1 = fq.TrackExcitation("german-low", {"w1": 0.0})
    e2 = fq.TrackExcitation("german-low", {"w2": 0.0})
    f = np.geomspace(0.3, 20.0, 500)
    both = fq.response_psd(pitch_eom, "z", [e1, e2], V, f=f)
    one = fq.response_psd(pitch_eom, "z", e1, V, f=f)
    np.testing.assert_allclose(both.psd, 2 * one.psd, rtol=1e-9)
    np.testing.assert_allclose(both.csd[0, 0].real, both.psd[0], rtol=1e-12)
    # a channel that is the profile's rate, scaled: factor gain (j w) exp(-j w xi / V)
    rate = fq.TrackExcitation("german-low", {"w1": (1.5, 2.0, 1)})
    H = fq.frf(pitch_eom, "w1", "z", f)[0, 0]
    w = 2 * np.pi * f
    got = fq.response_psd(pitch_eom, "z", rate, V, f=f)
    np.testing.assert_allclose(got.transfer[0, 0], H * 2.0 * 1j * w * np.exp(-1j * w * 1.5 / V), rtol=1e-12)


def test_input_psd_is_the_temporal_spectrum():
    """G(f) = 2 pi S(2 pi f / V) / V; its integral over the band is the profile variance."""
    exc = fq.TrackExcitation("fra4", {"w": 0.0})
    f = fq.frequency_grid(V, exc, n=20000)
    G = fq.input_psd(exc, f, V)
    var = np.trapezoid(G, f) if hasattr(np, "trapezoid") else np.trapz(G, f)
    assert var == pytest.approx(exc.spectrum.variance(exc.wavenumber_band), rel=1e-3)
    lo, hi = exc.wavenumber_band
    assert fq.input_psd(exc, [0.5 * lo * V / (2 * np.pi)], V)[0] == 0.0   # outside the band


# ----------------------------------------------------------------------------- bad input
def test_bad_input(pitch_eom, excitation):
    f = np.array([1.0, 2.0])
    with pytest.raises(ModelError, match="w9.*inputs are w1, w2"):
        fq.frf(pitch_eom, "w9", "acc", f)
    with pytest.raises(ModelError, match="'nope' is not an output.*acc"):
        fq.frf(pitch_eom, "w1", "nope", f)
    with pytest.raises(DataError, match="> 0 Hz"):
        fq.frf(pitch_eom, "w1", "acc", [0.0, 1.0])
    with pytest.raises(DataError, match="> 0 Hz"):
        fq.frf(pitch_eom, "w1", "acc", [-1.0])
    with pytest.raises(DataError, match="finite"):
        fq.frf(pitch_eom, "w1", "acc", [1.0, np.nan])
    with pytest.raises(DataError, match="needs the frequencies"):
        fq.frf(pitch_eom, "w1", "acc")
    with pytest.raises(LagrangeGenError, match="spectrum 'fra9'.*unknown FRA track class"):
        fq.TrackExcitation("fra9", {"w1": 0.0})
    with pytest.raises(LagrangeGenError, match="spectrum 'bumpy' is unknown"):
        fq.wheel_excitation("bumpy", ["w1"], [0.0])
    with pytest.raises(ModelError, match="'w7' is not an input"):
        fq.response_psd(pitch_eom, "acc", fq.TrackExcitation("german-low", {"w7": 0.0}), V)
    with pytest.raises(DataError, match="speed"):
        fq.response_psd(pitch_eom, "acc", excitation, -3.0)
    with pytest.raises(ModelError, match="2 input names but 1 wheel"):
        fq.wheel_excitation("german-low", ["w1", "w2"], [0.0])
    with pytest.raises(ModelError, match="TrackExcitation"):
        fq.response_psd(pitch_eom, "acc", "german-low", V)
    with pytest.raises(ModelError, match="derivative must be 0, 1 or 2"):
        fq.TrackExcitation("german-low", {"w1": (0.0, 1.0, 3)})
    with pytest.raises(ModelError, match="must be finite"):
        fq.TrackExcitation("german-low", {"w1": np.nan})
    with pytest.raises(ModelError, match="non-empty dict"):
        fq.TrackExcitation("german-low", {})
    with pytest.raises(ModelError, match="one input name and one output name"):
        fq.transmissibility(pitch_eom, ["w1", "w2"], "z", f)
    with pytest.raises(ModelError, match="takes an EOM"):
        fq.frf("model.py", "w1", "z", f)
    with pytest.raises(ModelError, match="already linearised"):
        fq.frf(fq.state_space_model(pitch_eom, ["z"]), "w1", "z", f, params={"k": 1.0})
    with pytest.raises(ModelError, match="direction"):
        fq.ride_indices(pitch_eom, "acc", V, excitation, direction="up")


def test_vehicle_excitations_left_right():
    """Bounce and roll on four corner springs, inputs named as track.vehicle_inputs names them:
    equal rails excite no roll; independent rails give half the bounce PSD of equal ones."""
    m = lg.Model("lg_freq_roll")
    t = m.t
    M, J, k, c, b = m.parameters(M=1000.0, J=400.0, k=2.0e4, c=1.0e3, b=0.75)
    z, phi = m.coordinates("z phi")
    m.kinetic_energy = (M * z.diff(t) ** 2 + J * phi.diff(t) ** 2) / 2
    for j in range(2):
        for s, side in ((1, "l"), (-1, "r")):
            eta = m.input(f"eta_z_{j}_{side}")
            m.element(f"spring_{j}{side}", deflection=z + s * b * phi - eta, stiffness=k, damping=c)
    eom = lg.derive(m)
    f = np.geomspace(0.5, 15.0, 300)
    ind = fq.vehicle_excitations([0.0, L], vertical_psd="german-low", inputs=eom)
    eq = fq.vehicle_excitations([0.0, L], vertical_psd="german-low", vertical_mode="equal", inputs=eom)
    per = fq.vehicle_excitations([0.0, L], vertical_psd="german-low", vertical_mode="per_wheel", inputs=eom)
    assert len(ind) == 2 and len(eq) == 1 and len(per) == 4
    assert dict(ind[0].inputs) == {"eta_z_0_l": (0.0, 1.0, 0), "eta_z_1_l": (L, 1.0, 0)}
    r_ind = fq.response_psd(eom, ["z", "phi"], ind, V, f=f)
    r_eq = fq.response_psd(eom, ["z", "phi"], eq, V, f=f)
    np.testing.assert_allclose(r_ind["z"], 0.5 * r_eq["z"], rtol=1e-9, atol=1e-12 * r_eq["z"].max())
    assert r_eq["phi"].max() < 1e-20 * r_ind["phi"].max()
    # sigma rescales the spectrum over its band: the profile variance is sigma^2
    one = fq.vehicle_excitations([0.0], vertical_psd="german-low", sigma_vertical=1e-3, inputs=["eta_z_0_l"])
    assert one[0].spectrum.variance(one[0].wavenumber_band) == pytest.approx(1e-6, rel=1e-6)
    with pytest.raises(ModelError, match="no input is excited"):
        fq.vehicle_excitations([0.0, L], vertical_psd="german-low", inputs=["w1"])
    with pytest.raises(ModelError, match="vertical_mode"):
        fq.vehicle_excitations([0.0, L], vertical_psd="german-low", vertical_mode="same")


def test_rms_vs_speed(pitch_eom, excitation):
    """Reuses one linearisation across speeds; each value is response_psd's RMS at that speed."""
    sweep = fq.rms_vs_speed(pitch_eom, ["acc", "z"], excitation, [10.0, 20.0, 40.0])
    assert set(sweep) == {"acc", "z"} and sweep["acc"].shape == (3,)
    assert sweep["acc"][1] == pytest.approx(fq.response_rms(pitch_eom, "acc", excitation, 20.0)["acc"], rel=1e-12)
    assert np.all(np.diff(sweep["acc"]) > 0)          # rougher in time as the speed rises
    with pytest.raises(ModelError, match="unknown parameter 'V'"):
        fq.rms_vs_speed(pitch_eom, "acc", excitation, [10.0], speed_parameter="V")
    # a speed parameter: re-linearised at each speed (a damper whose coefficient grows with V)
    m = lg.Model("lg_freq_speed_damper")
    t = m.t
    mass, k, c, Vp = m.parameters(mass=MASS, k=K, c=C, V=1.0)
    z = m.coordinates("z")
    w = m.input("w")
    m.kinetic_energy = mass * z.diff(t) ** 2 / 2
    m.element("spring", deflection=z - w, stiffness=k, damping=c * Vp)
    eom = lg.derive(m)
    exc = fq.TrackExcitation("german-low", {"w": 0.0})
    got = fq.rms_vs_speed(eom, "z", exc, [5.0, 30.0], speed_parameter="V")["z"]
    for v, g in zip([5.0, 30.0], got):
        ref = fq.response_rms(fq.state_space_model(eom, "z", {"V": v}), "z", exc, v)["z"]
        assert g == pytest.approx(ref, rel=1e-12)
    assert got[0] != pytest.approx(fq.rms_vs_speed(eom, "z", exc, [5.0])["z"][0], rel=1e-3)
