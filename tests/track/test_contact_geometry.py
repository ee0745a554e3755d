"""Rigid wheel-rail contact geometry: closed forms, symmetry, S1002/UIC60, bad input."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
from scipy.optimize import brentq

from lagrange_gen import track
from lagrange_gen.track import TrackError
from lagrange_gen.track.wheel_rail import data_file

R0, D = 0.46, 0.75          # wheel radius, taping-line offset (flange back 1.36 + 2 x 0.07)


@pytest.fixture(scope="module")
def geo():
    w = track.WheelProfile.read(data_file("MBench_S1002_v3.prw"))
    r = track.RailProfile.read(data_file("MBench_UIC60_v3.prr"))
    return track.ContactGeometry(w, r, gauge=1.435, gauge_height=0.014, flange_back=1.360, wheel_radius=R0)


@pytest.fixture(scope="module")
def table(geo):
    return geo.table(y_max=0.015, step=5e-5)


def _cone(lam: float):
    u = np.linspace(-0.05, 0.05, 11)
    return track.WheelProfile(u, -lam * u, name="cone", check=False, linear=True)


def _knife():
    y = np.array([-0.03, -0.02, -0.01, -0.002, 0.0, 0.002, 0.01, 0.02, 0.03])
    return track.RailProfile(y, 5.0 * np.abs(y), name="knife", check=False, linear=True)


def test_cylinder_on_cylinder():
    u = np.linspace(-0.05, 0.05, 101)
    wheel = track.WheelProfile(u, np.zeros_like(u), name="cylinder", check=False)
    Rr = 0.3
    y = np.linspace(-0.035, 0.035, 141)
    rail = track.RailProfile(y, Rr - np.sqrt(Rr ** 2 - y ** 2), name="crown", check=False)
    g = track.ContactGeometry(wheel, rail, gauge_height=0.001, wheel_radius=R0)
    Y0 = g.rail_offset                                  # the crown's top in the track axes
    for yy in (-0.006, 0.0, 0.0042):
        s = g.solve(yy)
        assert s.delta_r == pytest.approx(0.0, abs=1e-12) and s.roll == pytest.approx(0.0, abs=1e-12)
        assert s.z == pytest.approx(-R0, abs=1e-12)
        assert s.right.rail_y == pytest.approx(0.0, abs=1e-9) and s.left.rail_y == pytest.approx(0.0, abs=1e-9)
        assert s.right.wheel_y == pytest.approx(Y0 - D - yy, abs=1e-9)
        assert s.left.wheel_y == pytest.approx(Y0 - D + yy, abs=1e-9)
        assert s.right.contact_angle == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("lam", [0.05, 0.2])
def test_cone_on_knife_edge_roll_fixed_is_exactly_2_lambda_y(lam):
    g = track.ContactGeometry(_cone(lam), _knife(), gauge_height=0.002, wheel_radius=R0)
    for yy in (-0.008, -0.001, 0.003, 0.009):
        s = g.solve(yy, roll=0.0)
        assert s.delta_r == pytest.approx(2 * lam * yy, rel=1e-10, abs=1e-15)
        assert s.right.contact_angle == pytest.approx(math.atan(lam), abs=1e-12)


@pytest.mark.parametrize("lam", [0.05, 0.2])
def test_cone_on_knife_edge_with_roll_matches_closed_form(lam):
    g = track.ContactGeometry(_cone(lam), _knife(), gauge_height=0.002, wheel_radius=R0)
    Y0 = g.rail_offset

    def contact(yy, phi):
        c, s = math.cos(phi), math.sin(phi)
        uR = (Y0 - yy - c * D - s * R0) / (c - s * lam)
        uL = (Y0 + yy - c * D + s * R0) / (c + s * lam)
        zR = s * (D + uR) - c * (R0 - lam * uR)
        zL = -s * (D + uL) - c * (R0 - lam * uL)
        return uR, uL, zR - zL

    for yy in (-0.007, 0.002, 0.008):
        phi = brentq(lambda p: contact(yy, p)[2], -0.05, 0.05, xtol=1e-16)
        uR, uL, _ = contact(yy, phi)
        s = g.solve(yy)
        assert s.roll == pytest.approx(phi, abs=1e-11)
        assert s.delta_r == pytest.approx(-lam * (uR - uL), abs=1e-11)
        assert s.right.contact_angle == pytest.approx(math.atan(lam) + phi, abs=1e-9)


def test_symmetry_swaps_the_sides(geo):
    for yy in (0.0013, 0.0041, 0.0062, 0.0091):
        a, b = geo.solve(yy), geo.solve(-yy)
        assert b.roll == pytest.approx(-a.roll, abs=1e-10)
        assert b.delta_r == pytest.approx(-a.delta_r, abs=1e-9)
        assert b.right.rolling_radius == pytest.approx(a.left.rolling_radius, abs=1e-9)
        assert b.left.contact_angle == pytest.approx(a.right.contact_angle, abs=1e-7)
        assert b.right.rail_y == pytest.approx(a.left.rail_y, abs=1e-7)


@pytest.mark.parametrize("yy", [0.0, 0.003, 0.0055, 0.008])
def test_contact_touches_without_penetration(geo, yy):
    """An independent check on the smooth profiles: the solved wheelset touches both rails, nowhere inside them."""
    s = geo.solve(yy)
    w, r = geo.wheel, geo.rail
    u = np.linspace(w.y[0] + 1e-4, w.y[-1] - 1e-4, 200001)
    for side, ys, ph in (("right", yy, s.roll), ("left", -yy, -s.roll)):
        c, sn = math.cos(ph), math.sin(ph)
        A, R = D + u, R0 + w.height(u)
        Y, Z = ys + c * A + sn * R, s.z - sn * A + c * R
        ry = Y - geo.rail_offset
        ok = (ry > r.y[0]) & (ry < r.y[-1])
        gap = r.height(ry[ok]) - Z[ok]
        assert gap.min() > -2e-9, side
        assert gap.min() < 2e-9, side
        pt = getattr(s, side)
        # tangency: the rail's surface has the contact angle at the rail contact point
        assert pt.contact_angle == pytest.approx(-math.atan(float(r.slope(pt.rail_y))), abs=2e-3)


def test_s1002_uic60_reference_values(geo, table):
    """Values of this implementation (for regressions), with the physics they must show."""
    s0 = geo.solve(0.0)
    assert s0.delta_r == 0.0 and abs(s0.roll) < 1e-14
    assert 0.4595 < s0.right.rolling_radius < 0.4601
    assert geo.flangeway_clearance == pytest.approx(6.65e-3, abs=0.05e-3)
    onset = table.flange_contact_onset()
    assert 4.0e-3 < onset < 6.0e-3                       # jump to the flange root, two-point contact
    s = geo.solve(onset + 1e-6)
    assert math.degrees(s.right.contact_angle) > 15.0
    before = geo.solve(onset - 1e-6)
    assert math.degrees(before.right.contact_angle) < 10.0
    # delta_r grows with y and the flange makes it steep
    dr = table("delta_r", np.array([1e-3, 3e-3, 5e-3, 8e-3, 10e-3]))
    assert np.all(np.diff(dr) > 0) and dr[-1] > 10 * dr[1]
    lam3 = table.equivalent_conicity(3e-3)
    assert 0.1 < lam3 < 0.3


def test_two_point_contact_at_a_jump(geo, table):
    y_star = float(table.jumps[table.jumps > 1e-3][0])
    s = geo.solve(y_star)
    assert len(s.right.points) == 2
    tread, flange = s.right.points[1], s.right.points[0]  # sorted by wheel_y: the flange is at y < 0
    assert flange.wheel_y < tread.wheel_y - 5e-3
    assert flange.contact_angle > tread.contact_angle
    assert max(tread.gap, flange.gap) < geo.multi_point_gap


def test_table_fast_and_consistent(geo, table):
    t0 = time.process_time()
    geo.table(y_max=0.015, step=5e-5)
    assert time.process_time() - t0 < 2.0               # CPU time; ~0.7 s measured (docs/wheel_rail.md)
    assert table.y.size == 601
    rng = np.random.default_rng(7)
    ys = rng.uniform(-0.015, 0.015, 12)
    far = [yy for yy in ys if np.min(np.abs(table.jumps - yy)) > 1e-4]
    for yy in far:
        s = geo.solve(float(yy))
        assert table("delta_r", yy) == pytest.approx(s.delta_r, abs=3e-6)
        assert table("roll", yy) == pytest.approx(s.roll, abs=3e-6)
        assert table("angle_right", yy) == pytest.approx(s.right.contact_angle, abs=2e-3)


def test_splines_keep_the_jumps(geo, table):
    for y_star in table.jumps:
        lo, hi = table("delta_r", y_star - 1e-9), table("delta_r", y_star + 1e-9)
        a, b = geo.solve(y_star - 1e-9), geo.solve(y_star + 1e-9)
        # next to a jump delta_r changes by up to ~0.1 mm per um of y (a near-conformal flange root)
        assert lo == pytest.approx(a.delta_r, abs=1e-5) and hi == pytest.approx(b.delta_r, abs=1e-5)
    big = table.jumps[np.argmin(np.abs(table.jumps - table.flange_contact_onset()))]
    assert table("delta_r", big + 1e-9) - table("delta_r", big - 1e-9) > 1e-3   # the flange jump: > 1 mm


def test_bad_inputs(geo, table):
    w, r = geo.wheel, geo.rail
    with pytest.raises(TrackError, match="the wheel never touches the rail"):
        track.ContactGeometry(w, r, gauge=1.0)
    with pytest.raises(TrackError, match=r"flange_back = 1.4 m: .* the flanges would overlap the rails"):
        track.ContactGeometry(w, r, flange_back=1.40)
    with pytest.raises(TrackError, match=r"y = 0.016 mm|beyond the table"):
        table("delta_r", 0.016)
    with pytest.raises(TrackError, match=r"y = 5.0 m: .*mm given as m"):
        geo.solve(5.0)
    with pytest.raises(TrackError, match=r"gauge = 1435.0 m is out of range.*metres"):
        track.ContactGeometry(w, r, gauge=1435.0)
    with pytest.raises(TrackError, match="unknown quantity 'dr'"):
        table("dr", 0.0)
    with pytest.raises(TrackError, match="WheelProfile"):
        track.ContactGeometry(r, r)
