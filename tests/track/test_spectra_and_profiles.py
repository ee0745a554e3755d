"""Tests of lagrange_gen.track: spectra, profile synthesis, vehicle inputs."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from lagrange_gen import track


# ----------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------
def welch_rad(z, dx, nperseg):
    """Welch estimate converted to one-sided rad/m units: (Omega, S in m^2/(rad/m))."""
    f, p = signal.welch(z, fs=1.0 / dx, nperseg=nperseg, detrend=False)
    return 2 * np.pi * f, p / (2 * np.pi)


def band_ratios(omega, est, psd, lo, hi, n_groups=8):
    """Ratio estimate/target averaged in log-spaced groups of wavenumbers in [lo, hi]."""
    edges = np.geomspace(lo, hi, n_groups + 1)
    out = []
    for a, b in zip(edges[:-1], edges[1:]):
        m = (omega >= a) & (omega < b)
        assert m.sum() >= 5
        out.append(est[m].sum() / psd(omega[m]).sum())
    return np.array(out)


# ----------------------------------------------------------------------------
# spectra: formulas, units, ordering
# ----------------------------------------------------------------------------
def test_fra_formula_and_units():
    # class 6 vertical at Omega = 1 rad/m, by hand (A_v = 0.0339 cm^2 rad/m = 0.0339e-4 m^2 rad/m)
    oc = 0.8245
    expected = 0.25 * 0.0339e-4 * oc**2 / (1.0 * (1.0 + oc**2))
    assert track.fra_psd(6)(1.0) == pytest.approx(expected, rel=1e-12)
    a = track.fra_psd(1, "alignment")(np.array([0.5, 2.0]))
    assert a == pytest.approx(0.25 * 3.3634e-4 * oc**2 / (np.array([0.5, 2.0]) ** 2
                                                          * (np.array([0.5, 2.0]) ** 2 + oc**2)))
    # cross-level uses Omega_s
    p = track.FRA_PARAMETERS[3]
    w = 0.7
    assert track.fra_psd(3, "crosslevel")(w) == pytest.approx(
        4 * 0.25 * p["A_v"] * oc**2 / ((w**2 + oc**2) * (w**2 + p["Omega_s"] ** 2)))
    assert track.fra_psd(3).default_band == pytest.approx((2 * np.pi / 304.8, 2 * np.pi / 1.524))


def test_german_formula_and_units():
    w = np.array([0.1, 1.0, 3.0])
    oc, orr = 0.8246, 0.0206
    base = oc**2 / ((w**2 + orr**2) * (w**2 + oc**2))
    assert track.german_psd("low")(w) == pytest.approx(4.032e-7 * base)
    assert track.german_psd("high", "alignment")(w) == pytest.approx(6.125e-7 * base)
    assert np.all(track.german_psd("high")(w) > track.german_psd("low")(w))
    cl = track.german_psd("low", "crosslevel")(w)
    assert cl == pytest.approx(4.032e-7 / 0.75**2 * base * w**2 / (w**2 + 0.438**2))


@pytest.mark.parametrize("direction", ["vertical", "alignment"])
def test_fra_higher_class_is_smoother(direction):
    w = np.geomspace(0.03, 4.0, 50)
    values = [track.fra_psd(c, direction)(w) for c in range(1, 7)]
    stds = [track.fra_psd(c, direction).std() for c in range(1, 7)]
    for worse, better in zip(values[:-1], values[1:]):
        assert np.all(better < worse)
    assert all(b < a for a, b in zip(stds[:-1], stds[1:]))


def test_track_psd_names():
    assert track.track_psd("FRA class 4") == track.fra_psd(4)
    assert track.track_psd("fra-2", "alignment") == track.fra_psd(2, "alignment")
    assert track.track_psd("fra5:alignment") == track.fra_psd(5, "alignment")
    assert track.track_psd("German high") == track.german_psd("high")
    assert track.track_psd("db_low", "y") == track.german_psd("low", "alignment")
    assert isinstance(track.track_psd("paper"), track.PaperPSD)
    custom = track.track_psd(lambda w: 1e-7 / (1 + w**2))
    assert custom(0.0) == pytest.approx(1e-7)


def test_paper_spectrum_temporal_round_trip():
    n0, chi, c = 2e-8, 1e-4, 25.0
    psd = track.PaperPSD.from_temporal(n0, chi, c)
    assert psd.corner == pytest.approx(1.0 / (c * math.sqrt(chi)))
    omega_t = np.array([0.0, 10.0, 300.0])
    assert psd.temporal(omega_t, c) == pytest.approx(n0 / (1.0 + chi * omega_t**2))
    assert psd.temporal_parameters(c) == pytest.approx((n0, chi))
    # total variance is the same computed in space or time
    var_t = n0 * math.pi / (2 * math.sqrt(chi))
    assert psd.variance((0.0, np.inf)) == pytest.approx(var_t)
    assert track.paper_psd(1.5e-3).sigma == pytest.approx(1.5e-3)
    # analytic and numerical band variance agree
    band = (0.1, 5.0)
    num = track.TrackPSD._integrate(psd, *band)
    assert psd.variance(band) == pytest.approx(num, rel=1e-8)


def test_scaled_to_sigma():
    s = track.german_psd("low").scaled_to(1e-3, track.wavelength_band(2.0, 50.0))
    assert s.std(track.wavelength_band(2.0, 50.0)) == pytest.approx(1e-3, rel=1e-8)


# ----------------------------------------------------------------------------
# deterministic irregularity, eq. (11)
# ----------------------------------------------------------------------------
def test_joint_dip_period_depth_shape():
    d, lb, lam = 10e-3, 25.0, 3.0
    x = np.linspace(-60.0, 90.0, 150_001)
    eta = track.deterministic_irregularity(x, d, lb, lam)
    # period L_B
    assert track.deterministic_irregularity(x + lb, d, lb, lam) == pytest.approx(eta, abs=1e-15)
    # depth: max d at the dip centres lambda/2 + k L_B, >= 0 everywhere
    assert eta.max() == pytest.approx(d, rel=1e-9)
    centres = lam / 2 + lb * np.arange(-2, 4)
    assert track.deterministic_irregularity(centres, d, lb, lam) == pytest.approx(d)
    assert eta.min() == 0.0
    # zero outside the dips, continuous at the dip ends
    s = np.mod(x, lb)
    assert np.all(eta[s >= lam] == 0.0)
    assert track.deterministic_irregularity([lam - 1e-9, 1e-9], d, lb, lam) == pytest.approx(0, abs=1e-18)
    # the dip is a raised cosine of length lambda
    xs = np.array([0.75, 1.5, 2.25])
    assert track.deterministic_irregularity(xs, d, lb, lam) == pytest.approx(
        d / 2 * (1 - np.cos(2 * np.pi * xs / lam)))
    # mean over one period: d/2 * lambda / L_B
    xp = np.arange(0.0, lb, 1e-4)
    assert track.deterministic_irregularity(xp, d, lb, lam).mean() == pytest.approx(d / 2 * lam / lb, rel=1e-4)
    # elevation convention
    assert track.deterministic_irregularity(1.5, d, positive_down=False) == pytest.approx(-d)


def test_joint_dip_literal_two_joints_and_slope():
    d = 5e-3
    prof = track.JointDipProfile(d, n_joints=2)
    assert prof(np.array([1.5, 26.5, 51.5, -23.5])) == pytest.approx([d, d, 0.0, 0.0])
    x = np.linspace(0.1, 2.9, 57)
    h = 1e-6
    fd = (prof(x + h) - prof(x - h)) / (2 * h)
    assert prof.derivative(x) == pytest.approx(fd, rel=1e-6, abs=1e-12)


# ----------------------------------------------------------------------------
# random irregularity: std and PSD
# ----------------------------------------------------------------------------
@pytest.mark.parametrize("spec,sigma", [("fra4", 1e-3), ("german-low", 0.5e-3), ("paper", 2e-3)])
def test_random_profile_std_matches_sigma(spec, sigma):
    x = np.arange(0.0, 5000.0, 0.1)
    z = track.random_irregularity(x, spec, sigma=sigma, seed=11)
    assert z.shape == x.shape
    assert z.std() == pytest.approx(sigma, rel=0.03)
    assert abs(z.mean()) < 0.2 * sigma


def test_random_profile_std_matches_spectrum_without_sigma():
    psd = track.german_psd("high")
    band = track.wavelength_band(1.0, 50.0)
    x = np.arange(0.0, 2 ** 16 * 0.05, 0.05)
    z = track.random_irregularity(x, psd, seed=5, band=band)
    assert z.std() == pytest.approx(psd.std(band), rel=0.05)


@pytest.mark.parametrize("psd", [track.paper_psd(1e-3), track.german_psd("low", "alignment"),
                                 track.fra_psd(5)])
def test_random_profile_welch_matches_target(psd):
    dx = 0.05
    x = np.arange(2 ** 18) * dx
    band = (0.05, 2 * np.pi / 1.0)
    z = track.random_irregularity(x, psd, seed=123, band=band)
    omega, est = welch_rad(z, dx, nperseg=4096)
    ratios = band_ratios(omega, est, psd, 0.3, 5.0, n_groups=6)
    assert np.all(np.abs(ratios - 1.0) < 0.15), ratios
    # nothing outside the band
    above = omega > 2 * np.pi * 1.3
    assert est[above].max() < 1e-3 * psd(2 * np.pi)


def test_sum_of_harmonics_method():
    psd = track.german_psd("low")
    dx = 0.05
    x = np.arange(2 ** 15) * dx
    z = track.random_irregularity(x, psd, sigma=1e-3, seed=2, method="harmonics",
                                  n_harmonics=800, band=(0.1, 6.0))
    assert z.std() == pytest.approx(1e-3, rel=0.1)
    omega, est = welch_rad(z, dx, nperseg=2048)
    target = psd.scaled_to(1e-3, (0.1, 6.0))
    ratios = band_ratios(omega, est, target, 0.4, 5.0, n_groups=4)
    assert np.all(np.abs(ratios - 1.0) < 0.25), ratios


def test_rayleigh_amplitudes_and_profile_object():
    prof = track.random_profile("fra6", (0.0, 3000.0), sigma=1e-3, seed=9, amplitudes="rayleigh")
    assert isinstance(prof, track.GridProfile)
    z = prof(np.arange(0.0, 3000.0, 0.1))
    assert 0.7e-3 < z.std() < 1.3e-3
    # exact at the grid nodes, periodic outside
    assert prof(prof.x[:100]) == pytest.approx(prof.values[:100], abs=1e-15)
    assert prof(prof.x[:50] + prof.period) == pytest.approx(prof.values[:50], abs=1e-13)
    # slope: the spectral derivative agrees with a central difference on the nodes
    # (16 nodes per shortest wavelength, so the difference is a good approximation)
    xi = prof.x[200:300]
    fd = (prof(xi + prof.dx) - prof(xi - prof.dx)) / (2 * prof.dx)
    assert np.corrcoef(prof.derivative(xi), fd)[0, 1] > 0.99


def test_reproducible_seed_and_generator():
    x = np.linspace(0.0, 500.0, 10_001)
    a = track.random_irregularity(x, "german-low", sigma=1e-3, seed=42)
    b = track.random_irregularity(x, "german-low", sigma=1e-3, seed=42)
    c = track.random_irregularity(x, "german-low", sigma=1e-3, seed=43)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    g1, g2 = np.random.default_rng(7), np.random.default_rng(7)
    np.testing.assert_array_equal(track.random_irregularity(x, "paper", seed=g1),
                                  track.random_irregularity(x, "paper", seed=g2))


def test_nonuniform_x_uses_interpolated_profile():
    rng = np.random.default_rng(0)
    x = np.sort(rng.uniform(0.0, 1000.0, 20_000))
    z = track.random_irregularity(x, "german-low", sigma=1e-3, seed=3)
    assert z.shape == x.shape
    assert z.std() == pytest.approx(1e-3, rel=0.15)


# ----------------------------------------------------------------------------
# vehicle inputs: delays, sides, names
# ----------------------------------------------------------------------------
WHEELS = np.array([0.0, 1.85, 12.87, 14.72])


def test_delays_shift_wheel_signals():
    dt = 1e-3
    c = 20.0  # m/s; choose xi multiples of C dt = 0.02 m so the delays are whole steps
    xi = np.array([0.0, 1.86, 12.88, 14.74])
    t = np.arange(0.0, 4.0, dt)
    names = {(j, s, d): f"{d}_{j}_{s}" for j in range(4) for s in ("left", "right")
             for d in ("vertical", "alignment")}
    inp = track.vehicle_inputs(t, c, xi, names, depth=10e-3, vertical_psd="paper",
                               alignment_psd="paper", sigma_vertical=1e-3,
                               sigma_alignment=1e-3, seed=1)
    assert set(inp) == set(names.values())
    for j in range(1, 4):
        m = int(round(xi[j] / c / dt))
        for s in ("left", "right"):
            for d in ("vertical", "alignment"):
                u0, uj = inp[f"{d}_0_{s}"], inp[f"{d}_{j}_{s}"]
                assert uj.shape == t.shape
                np.testing.assert_allclose(uj[m:], u0[:-m], rtol=0, atol=1e-12)
    # non-integer delay: compare with the delayed, interpolated signal of wheel 0
    xi2 = np.array([0.0, 1.8537])
    t2 = np.arange(0.0, 2.0, 1e-4)
    inp2 = track.vehicle_inputs(t2, c, xi2, depth=5e-3, vertical_psd="german-low",
                                sigma_vertical=1e-3, seed=4, band=(0.1, 5.0))
    tau = xi2[1] / c
    ok = t2 >= tau
    shifted = np.interp(t2[ok] - tau, t2, inp2["eta_z_0_l"])
    np.testing.assert_allclose(inp2["eta_z_1_l"][ok], shifted, atol=2e-3 * 1e-3 + 1e-9)


def test_sides_equal_or_independent_and_alignment_rules():
    t = np.arange(0.0, 3.0, 1e-3)
    common = dict(depth=0.0, vertical_psd="german-low", alignment_psd="german-low",
                  sigma_vertical=1e-3, sigma_alignment=1e-3, seed=8)
    ind = track.vehicle_inputs(t, 25.0, WHEELS, **common)
    assert np.corrcoef(ind["eta_z_0_l"], ind["eta_z_0_r"])[0, 1] < 0.5
    assert np.corrcoef(ind["eta_y_0_l"], ind["eta_y_0_r"])[0, 1] < 0.5
    eq = track.vehicle_inputs(t, 25.0, WHEELS, vertical_mode="equal", alignment_mode="equal", **common)
    np.testing.assert_array_equal(eq["eta_z_2_l"], eq["eta_z_2_r"])
    np.testing.assert_array_equal(eq["eta_y_1_l"], eq["eta_y_1_r"])
    # switching vertical left/right coupling does not change the alignment draw
    np.testing.assert_array_equal(ind["eta_y_0_l"], track.vehicle_inputs(
        t, 25.0, WHEELS, vertical_mode="equal", **common)["eta_y_0_l"])
    # literal reading: alignment identical for all wheels of a side, no delay
    nod = track.vehicle_inputs(t, 25.0, WHEELS, delay_alignment=False, **common)
    for j in range(1, 4):
        np.testing.assert_array_equal(nod["eta_y_0_l"], nod[f"eta_y_{j}_l"])
    # paper's literal vertical: independent under every wheel
    pw = track.vehicle_inputs(t, 25.0, WHEELS, vertical_mode="per_wheel", **common)
    m = int(round(WHEELS[1] / 25.0 / 1e-3))
    assert np.corrcoef(pw["eta_z_1_l"][m:], pw["eta_z_0_l"][:-m])[0, 1] < 0.5


def test_deterministic_inputs_symmetric_and_delayed():
    c, dt = 10.0, 1e-3
    t = np.arange(0.0, 6.0, dt)
    inp = track.vehicle_inputs(t, c, [0.0, 2.0], "w{wheel1}{side_no}{d}", depth=5e-3, rates=True)
    np.testing.assert_array_equal(inp["w11z"], inp["w12z"])   # symmetric on both rails
    assert np.all(inp["w11y"] == 0.0)                          # no alignment requested
    expected = track.deterministic_irregularity(c * t - 2.0, 5e-3)
    np.testing.assert_allclose(inp["w21z"], expected, atol=1e-15)
    assert inp["w11z"].max() == pytest.approx(5e-3, rel=1e-3)
    # the rate is C * d eta / dx
    np.testing.assert_allclose(inp["w11dz"], np.gradient(inp["w11z"], t), atol=5e-3 * 0.02 * c)


def test_callable_names_and_wheel_inputs():
    t = np.linspace(0.0, 1.0, 101)
    prof = {("left", "vertical"): track.JointDipProfile(1e-3, wavelength=1.0)}
    out = track.wheel_inputs(t, 5.0, [0.0, 1.0], prof,
                             lambda j, s, d: f"z{j}" if (s == "left" and d == "vertical") else None)
    assert set(out) == {"z0", "z1"}
    np.testing.assert_allclose(out["z1"], track.JointDipProfile(1e-3, wavelength=1.0)(5.0 * t - 1.0))


def test_large_input_is_fast_and_memory_sane():
    t = np.arange(1_000_000) * 1e-3
    names = {(0, "left", "vertical"): "a", (1, "left", "vertical"): "b"}
    out = track.vehicle_inputs(t, 30.0, [0.0, 2.5], names, vertical_psd="fra5",
                               sigma_vertical=1e-3, seed=0)
    assert out["a"].shape == t.shape and out["a"].dtype == np.float64
    assert out["a"].std() == pytest.approx(1e-3, rel=0.1)


# ----------------------------------------------------------------------------
# bad input
# ----------------------------------------------------------------------------
T = np.linspace(0.0, 1.0, 11)


@pytest.mark.parametrize("call,match", [
    (lambda: track.vehicle_inputs(T, -10.0, [0.0]), r"speed must be > 0"),
    (lambda: track.vehicle_inputs(T, 0.0, [0.0]), r"speed must be > 0"),
    (lambda: track.vehicle_inputs(T[::-1], 10.0, [0.0]), r"t must be strictly increasing"),
    (lambda: track.vehicle_inputs(np.array([0.0, 1.0, 1.0]), 10.0, [0.0]), r"t must be strictly increasing"),
    (lambda: track.vehicle_inputs(T, 10.0, [0.0, np.nan]), r"wheel_positions must be finite"),
    (lambda: track.vehicle_inputs(T, 10.0, [0.0], vertical_psd="fra7"), r"vertical_psd.*FRA track class 7"),
    (lambda: track.vehicle_inputs(T, 10.0, [0.0], alignment_psd="german-medium"), r"alignment_psd.*unknown"),
    (lambda: track.vehicle_inputs(T, 10.0, [0.0], vertical_mode="both"), r"vertical_mode"),
    (lambda: track.vehicle_inputs(T, 10.0, [0.0], depth=-1e-3), r"depth must be >= 0"),
    (lambda: track.vehicle_inputs(T, 10.0, [0.0], names={(3, "left", "z"): "a"}), r"names: wheel index 3"),
    (lambda: track.vehicle_inputs(T, 10.0, [0.0], names={(0, "up", "z"): "a"}), r"names: unknown rail side"),
    (lambda: track.vehicle_inputs(T, 10.0, [0.0], names={(0, "l", "z"): "a", (0, "r", "z"): "a"}),
     r"names: input name 'a'"),
    (lambda: track.vehicle_inputs(T, 10.0, [0.0], names="eta_{foo}"), r"names: bad template"),
    (lambda: track.fra_psd(0), r"track_class must be an FRA track class 1\.\.6"),
    (lambda: track.fra_psd(3, "sideways"), r"direction must be one of"),
    (lambda: track.german_psd("medium"), r"level must be 'low' or 'high'"),
    (lambda: track.track_psd("iso8608"), r"spectrum 'iso8608' is unknown"),
    (lambda: track.deterministic_irregularity([0.0], 1e-3, rail_length=2.0, wavelength=3.0),
     r"wavelength .* must not exceed rail_length"),
    (lambda: track.deterministic_irregularity([0.0], 1e-3, rail_length=-25.0), r"rail_length must be > 0"),
    (lambda: track.random_irregularity([0.0, 1.0], "fra4", sigma=-1.0), r"sigma must be >= 0"),
    (lambda: track.random_irregularity([0.0, 1.0], "fra4", method="wavelet"), r"method must be"),
    (lambda: track.random_irregularity(np.arange(10.0), "fra4", band=(0.0, 3.0)), r"band: .*diverges at Omega = 0"),
    (lambda: track.random_irregularity(np.arange(10.0), "fra4", band=(3.0, 1.0)), r"band must satisfy"),
    (lambda: track.random_irregularity(np.arange(10.0), "paper", seed=-3), r"seed must be"),
    (lambda: track.fra_psd(4)(-1.0), r"omega must be >= 0"),
])
def test_bad_input_messages(call, match):
    with pytest.raises(ValueError, match=match):
        call()
