"""Equivalent conicity (EN 15302), Hertz ellipse and FASTSIM."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from lagrange_gen import track
from lagrange_gen.components.polach_creep import polach_force
from lagrange_gen.track import TrackError
from lagrange_gen.track.wheel_rail import data_file
from lagrange_gen.track.wheel_rail.tangential import STEEL, fastsim, hertz_at, hertz_ellipse, kalker_coefficients

R0, D = 0.46, 0.75
E, NU = STEEL
G = E / (2 * (1 + NU))


@pytest.fixture(scope="module")
def geo():
    w = track.WheelProfile.read(data_file("MBench_S1002_v3.prw"))
    r = track.RailProfile.read(data_file("MBench_UIC60_v3.prr"))
    return track.ContactGeometry(w, r)


def _cone_knife(lam):
    u = np.linspace(-0.05, 0.05, 11)
    wheel = track.WheelProfile(u, -lam * u, name="cone", check=False, linear=True)
    y = np.array([-0.03, -0.02, -0.01, -0.002, 0.0, 0.002, 0.01, 0.02, 0.03])
    rail = track.RailProfile(y, 5.0 * np.abs(y), name="knife", check=False, linear=True)
    return track.ContactGeometry(wheel, rail, gauge_height=0.002, wheel_radius=R0)


def test_conicity_of_a_cone_on_a_knife_edge_against_quadrature():
    lam = 0.15
    g = _cone_knife(lam)
    Y0 = g.rail_offset

    def delta_r(yy):
        def f(p):
            c, s = math.cos(p), math.sin(p)
            uR = (Y0 - yy - c * D - s * R0) / (c - s * lam)
            uL = (Y0 + yy - c * D + s * R0) / (c + s * lam)
            return (s * (D + uR) - c * (R0 - lam * uR)) - (-s * (D + uL) - c * (R0 - lam * uL)), uR, uL
        p = brentq(lambda q: f(q)[0], -0.05, 0.05, xtol=1e-16)
        _, uR, uL = f(p)
        return -lam * (uR - uL)

    table = g.table(y_max=0.008, step=1e-4)
    for A in (1e-3, 3e-3, 7e-3):
        ref = quad(lambda th: delta_r(A * math.sin(th)) * math.sin(th), -math.pi / 2, math.pi / 2,
                   epsabs=1e-15)[0] / (math.pi * A)
        assert table.equivalent_conicity(A) == pytest.approx(ref, rel=1e-7)
        # the roll moves the contact on the wheel by r0 phi: about 1 / (1 - lambda r0 / d) above lambda
        assert ref / lam - 1 == pytest.approx(lam * R0 / D, rel=0.25)


def test_conicity_of_a_linear_law_is_exact():
    """The quadrature alone: a table whose delta_r is exactly 2 lambda y gives lambda."""
    g = _cone_knife(0.1)
    table = g.table(y_max=0.006, step=1e-4)
    lam = 0.1
    table._splines["delta_r"] = [(lambda yy, nu=0: 2 * lam * np.asarray(yy))] * len(table._splines["delta_r"])
    assert table.equivalent_conicity(np.array([1e-3, 4e-3])) == pytest.approx([lam, lam], rel=1e-13)


def test_s1002_uic60_conicity_curve(geo):
    amps = np.array([1e-3, 2e-3, 3e-3, 4e-3, 6e-3])
    lam = geo.equivalent_conicity(amps)
    assert lam.shape == amps.shape
    assert 0.1 < lam[2] < 0.3                          # the 3 mm value (docs/wheel_rail.md has it)
    assert lam[-1] > lam[3]                            # the flange raises it at large amplitudes
    assert geo.equivalent_conicity(3e-3) == pytest.approx(lam[2], rel=1e-12)
    with pytest.raises(TrackError, match="amplitude must be > 0"):
        geo.equivalent_conicity(-1e-3)


# ------------------------------------------------------------------ Hertz
def test_hertz_sphere_closed_form():
    R, N = 0.3, 2.0e4
    h = hertz_ellipse(1 / (2 * R), 1 / (2 * R), N)
    Es = E / (2 * (1 - NU ** 2))
    a = (3 * N * R / (4 * Es)) ** (1 / 3)
    assert h.a == pytest.approx(a, rel=1e-12) and h.b == pytest.approx(a, rel=1e-12)
    assert h.delta == pytest.approx(a * a / R, rel=1e-12)
    assert h.p0 == pytest.approx(3 * N / (2 * math.pi * a * a), rel=1e-12)


@pytest.mark.parametrize("ratio", [0.2, 0.5, 2.0, 8.0])
def test_hertz_ellipse_against_the_closed_form_approximation(ratio):
    """Brewe & Hamrock (1977): k = a'/b' ~ (R_long/R_short)^0.636 ... 1.0339 (R_y/R_x)^0.636 within 2 %."""
    A, N = 1.0, 1.0e4
    B = ratio * A
    h = hertz_ellipse(A, B, N)
    k = max(h.a, h.b) / min(h.a, h.b)
    assert k == pytest.approx(1.0339 * max(ratio, 1 / ratio) ** 0.636, rel=0.02)
    assert (h.a > h.b) == (A < B)                      # the longer axis along the smaller curvature
    # the two defining equations hold exactly
    from scipy.special import ellipe, ellipk
    a1, b1 = max(h.a, h.b), min(h.a, h.b)
    m = 1 - (b1 / a1) ** 2
    Es = E / (2 * (1 - NU ** 2))
    pre = 3 * N / (2 * math.pi * Es * a1 ** 3 * m)
    assert min(A, B) == pytest.approx(pre * (ellipk(m) - ellipe(m)), rel=1e-9)
    assert max(A, B) == pytest.approx(pre * (ellipe(m) / (1 - m) - ellipk(m)), rel=1e-9)


def test_hertz_at_the_s1002_uic60_contact(geo):
    s = geo.solve(0.002)
    h = hertz_at(geo, 0.002, 1.0e4)
    assert h.A == pytest.approx(0.5 * math.cos(s.right.contact_angle) / s.right.rolling_radius, rel=1e-12)
    assert 1e-3 < h.a < 1e-2 and 5e-4 < h.b < 2e-2    # mm-sized patch under 10 kN
    with pytest.raises(TrackError, match="side must be"):
        hertz_at(geo, 0.0, 1e4, side="middle")
    with pytest.raises(TrackError, match="not Hertzian"):
        hertz_ellipse(1.0, -0.5, 1e4)


# ------------------------------------------------------------------ FASTSIM
@pytest.mark.parametrize("ab", [(6e-3, 4e-3), (3e-3, 7e-3)])
def test_fastsim_small_creepage_is_kalker_linear(ab):
    a, b = ab
    N, mu = 1.0e5, 0.3
    c11, c22, c23, _ = kalker_coefficients(a, b, NU)
    xi = 1e-6
    fx, fy, stick = fastsim(a, b, xi, 0, 0, N, mu)
    assert fx == pytest.approx(-G * a * b * c11 * xi, rel=2e-3) and fy == pytest.approx(0.0, abs=1e-9)
    assert stick > 0.99
    fx, fy, _ = fastsim(a, b, 0, xi, 0, N, mu)
    assert fy == pytest.approx(-G * a * b * c22 * xi, rel=2e-3)
    phi = 1e-5
    fx, fy, _ = fastsim(a, b, 0, 0, phi, N, mu)
    assert fy == pytest.approx(-G * (a * b) ** 1.5 * c23 * phi, rel=2e-3)


def test_fastsim_saturates_at_mu_n():
    a, b, N, mu = 6e-3, 4e-3, 1.0e5, 0.3
    for xi, eta in ((0.05, 0.0), (0.02, 0.03), (0.0, -0.1)):
        fx, fy, stick = fastsim(a, b, xi, eta, 0, N, mu, nx=80, ny=80)
        assert math.hypot(fx, fy) == pytest.approx(mu * N, rel=3e-3)
        assert stick == 0.0
        if xi or eta:           # direction opposite to the creepage
            assert fx * xi <= 0 and fy * eta <= 0


def test_fastsim_beside_polach():
    a, b, N, mu = 6e-3, 4e-3, 1.0e5, 0.3
    c11 = kalker_coefficients(a, b, NU)[0]
    f11 = G * a * b * c11
    xs = np.array([1e-4, 5e-4, 1e-3, 2e-3, 5e-3])
    fs = np.array([-fastsim(a, b, x, 0, 0, N, mu)[0] for x in xs])
    ps = np.array([float(polach_force(x, N, mu, f11)) for x in xs])
    assert np.all(np.diff(fs) > 0) and np.all(fs < mu * N * 1.001)
    # same slope at zero and same limit; in between both within 25 % of each other
    assert np.all(np.abs(fs / ps - 1) < 0.25)
