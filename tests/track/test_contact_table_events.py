"""The jumps of two-point contact in the contact tables as located events (issue 29, item 4/7)."""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from lagrange_gen import track
from lagrange_gen.track import TrackError
from lagrange_gen.track.wheel_rail import data_file
from lagrange_gen.track.wheel_rail.model_contact import ProfileContact


@pytest.fixture(scope="module")
def pc():
    w = track.WheelProfile.read(data_file("MBench_S1002_v3.prw"))
    r = track.RailProfile.read(data_file("MBench_UIC60_v3.prr"))
    return ProfileContact(track.ContactGeometry(w, r, wheel_radius=0.475).table(0.015, 5e-5))


def test_expr_is_a_piecewise_over_the_segments(pc):
    y = sp.Symbol("y")
    e = pc.expr("r_right", y)
    segs = pc.table.segments()
    assert isinstance(e, sp.Piecewise) and len(e.args) == len(segs) == len(pc.table.jumps) + 1
    for (f, cond), (_, hi) in zip(e.args[:-1], segs[:-1]):
        assert isinstance(cond, sp.StrictLessThan) and cond.lhs == y and float(cond.rhs) == hi
    assert e.args[-1][1] == sp.true
    f = sp.lambdify(y, e)
    T = pc.table
    for j in T.jumps:                           # each side of every jump: the table's value
        for d in (-1e-9, 1e-9):
            assert f(j + d) == pytest.approx(T("r_right", j + d), abs=3e-6)
    ys = np.random.default_rng(3).uniform(-0.015, 0.015, 500)
    assert np.max(np.abs(np.array([f(v) for v in ys]) - T("r_right", ys))) < 3e-6
    assert math.isnan(f(0.0151)) and math.isnan(f(-0.0151))
    # without located jumps: one function over the table, as before
    assert not isinstance(ProfileContact(pc.table, located=False).expr("r_right", y), sp.Piecewise)
    with pytest.raises(TrackError, match="located must be"):
        ProfileContact(pc.table, located="yes")


def test_segment_functions_continue_linearly_and_differentiate(pc):
    y = sp.Symbol("y")
    T = pc.table
    k = 3                                        # the central segment, between -0.209 and +0.209 mm
    lo, hi = T.segments()[k]
    F = pc.function("tan_right", 0, k)
    f = sp.lambdify(y, F(y))
    fd = sp.lambdify(y, sp.diff(F(y), y))
    assert sp.diff(F(y), y).func is pc.function("tan_right", 1, k)
    v_hi, d_hi = T("tan_right", hi - 1e-12), T("tan_right", hi - 1e-12, derivative=1)
    for h in (1e-6, 1e-4, 2e-3):                # beyond the segment: its end value and slope, linearly
        assert f(hi + h) == pytest.approx(v_hi + d_hi * h, abs=1e-6)
        assert fd(hi + h) == pytest.approx(d_hi, rel=1e-6)
    for y0 in (lo + 1e-5, 0.0, hi - 1e-5):
        assert fd(y0) == pytest.approx((f(y0 + 1e-8) - f(y0 - 1e-8)) / 2e-8, rel=1e-4, abs=1e-6)
    assert math.isnan(f(0.0151))
    with pytest.raises(TrackError, match="segment"):
        pc.function("tan_right", 0, 7)


@pytest.mark.slow
def test_a_wheelset_driven_across_the_jumps_switches_at_them(pc):
    """Constant drive ``x = x0 + v0 t + a t^2 / 2``: an event at each jump crossed, at the closed-form
    time, and the tabulated quantity on each side of it as the table has it (the mode switched)."""
    import lagrange_gen as lg

    model = lg.Model("wr_jump_drive")
    x = model.coordinate("x")
    m, F = 2.0, 0.01
    model.kinetic_energy = m * x.diff(model.t) ** 2 / 2
    model.load("drive", along=x, force=sp.Float(F))
    model.output("r", pc.expr("r_right", x))
    model.output("tan", pc.expr("tan_right", x))
    eom = lg.derive(model)
    assert len(eom.events) == len(pc.table.jumps)            # r and tan share each jump's relation
    system = lg.build(eom)
    x0, v0, a = -1e-3, 4e-3, F / m
    crossed = [j for j in pc.table.jumps if x0 < j < x0 + v0 + a / 2]
    t_jump = [(-v0 + math.sqrt(v0 * v0 + 2 * a * (j - x0))) / a for j in crossed]
    assert len(crossed) == 3                                   # -0.209, +0.209, +4.84 mm in 1 s
    grid = np.linspace(0.0, 1.0, 11)
    res = lg.simulate(system, grid, y0=[x0, v0], rtol=1e-10, atol=1e-13)
    assert [e.t for e in res.events] == pytest.approx(t_jump, abs=1e-10)
    # the outputs just before and after each located jump: the table's values on that side
    d = 1e-6
    t = np.unique(np.concatenate([grid, np.array(t_jump) - d, np.array(t_jump) + d]))
    res = lg.simulate(system, t, y0=[x0, v0], rtol=1e-10, atol=1e-13)
    xt = x0 + v0 * t + a * t * t / 2
    assert np.max(np.abs(res.q[0] - xt)) < 1e-12
    T = pc.table
    assert np.max(np.abs(res.outputs["r"] - T("r_right", xt))) < 3e-6
    assert np.max(np.abs(res.outputs["tan"] - T("tan_right", xt))) < 3e-3
    for tj, j in zip(t_jump, crossed):                         # the jump itself is kept (not smoothed)
        i0, i1 = np.searchsorted(t, tj - d), np.searchsorted(t, tj + d)
        step = T("r_right", j + 1e-9) - T("r_right", j - 1e-9)
        assert res.outputs["r"][i1] - res.outputs["r"][i0] == pytest.approx(step, abs=3e-6)
