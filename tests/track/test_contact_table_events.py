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


def test_expr_selects_the_segment_by_a_piecewise_of_numbers(pc):
    y = sp.Symbol("y")
    T = pc.table
    assert pc.breaks("r_right") == pytest.approx([j for j in T.jumps if j > 0])   # the right wheel's own jumps
    assert pc.breaks("tan_left") == pytest.approx([j for j in T.jumps if j < 0])
    assert pc.breaks("delta_r") == pytest.approx(list(T.jumps))
    e = pc.expr("r_right", y)
    sel = e.args[1]
    assert e.args[0] == y and isinstance(sel, sp.Piecewise)
    assert not any(type(a).__name__.startswith("wr_") for a in sel.atoms(sp.Function))  # numbers only
    assert [float(c.rhs) for _, c in sel.args[:-1]] == pc.breaks("r_right")
    assert pc.expr("tan_right", y).args[1] == sel                       # one relation per jump for the side
    f = sp.lambdify(y, e)
    for j in T.jumps:                           # each side of every jump: the table's value
        for d in (-1e-9, 1e-9):
            assert f(j + d) == pytest.approx(T("r_right", j + d), abs=3e-6)
    ys = np.random.default_rng(3).uniform(-0.015, 0.015, 500)
    assert np.max(np.abs(np.array([f(v) for v in ys]) - T("r_right", ys))) < 3e-6
    assert np.array([f(v) for v in ys]) == pytest.approx(pc.evaluate("r_right", ys), abs=1e-15)
    assert math.isnan(f(0.0151)) and math.isnan(f(-0.0151))
    # without located jumps: one function of y over the table, as before
    assert ProfileContact(T, located=False).expr("r_right", y).args == (y,)
    with pytest.raises(TrackError, match="located must be"):
        ProfileContact(T, located="yes")
    with pytest.raises(TrackError, match="transfer"):
        ProfileContact(T, transfer=2e-4)                                # wider than a quarter of 0.42 mm


def test_groups_continue_linearly_and_the_band_blends_c1(pc):
    y = sp.Symbol("y")
    T = pc.table
    F = pc.function("tan_right", 0, True)
    j = pc.breaks("tan_right")[0]                                       # +0.209 mm
    fz = F(y, 0, pc.index("tan_right", y).func(y, 0))                  # the central group, frozen
    f = sp.lambdify(y, fz)
    assert sp.diff(fz, y).func is pc.function("tan_right", 1, True)
    v, d = T("tan_right", j - 1e-12), T("tan_right", j - 1e-12, derivative=1)
    for h in (1e-6, 1e-4, 2e-3):                # beyond the group: its end value and slope, linearly
        assert f(j + h) == pytest.approx(v + d * h, abs=1e-6)
    assert math.isnan(f(0.0151))
    w = 5e-6
    band = ProfileContact(T, transfer=w)
    e = band.expr("tan_right", y)
    fb = [sp.lambdify(y, sp.diff(e, y, k)) for k in range(3)]
    lo, hi = T("tan_right", j - w), T("tan_right", j + w)
    assert fb[0](j - w - 1e-9) == pytest.approx(lo, abs=1e-6) and fb[0](j + w + 1e-9) == pytest.approx(hi, abs=1e-6)
    for k in (0, 1):                            # C1 at the band's ends: value and slope continuous
        for edge in (j - w, j + w):
            assert fb[k](edge - 1e-14) == pytest.approx(fb[k](edge + 1e-14), rel=1e-4, abs=1e-6)
    free = ProfileContact(T, transfer=w, located=False).expr("tan_right", y)   # the selector in C: no relation
    assert not free.has(sp.Piecewise) and free.args[0] == y
    ff = sp.lambdify(y, free)
    for y0 in (j - 2 * w, j - 0.7 * w, j + 0.3 * w, j + 2 * w, 0.0, -0.005, 0.01):
        assert ff(y0) == pytest.approx(fb[0](y0), abs=1e-15)
    for y0 in (j - 0.7 * w, j - 0.2 * w, j + 0.3 * w):   # derivatives in the band (off y* itself)
        for k in (0, 1):
            h = 1e-10
            assert fb[k + 1](y0) == pytest.approx((fb[k](y0 + h) - fb[k](y0 - h)) / (2 * h), rel=1e-4)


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
    assert len(eom.events) == len(pc.breaks("r_right"))     # r and tan share each jump's relation
    system = lg.build(eom)
    x0, v0, a = -1e-3, 4e-3, F / m
    crossed = [j for j in pc.breaks("r_right") if x0 < j < x0 + v0 + a / 2]
    t_jump = [(-v0 + math.sqrt(v0 * v0 + 2 * a * (j - x0))) / a for j in crossed]
    assert len(crossed) == 2                                   # +0.209 and +4.84 mm in 1 s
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


@pytest.mark.slow
def test_compiled_band_forms_match_their_numpy_form(pc):
    """The C of the transfer band, located (selector relations) and free (selector in C), against
    ``evaluate`` along a drive across the central jumps and into the band of each."""
    import lagrange_gen as lg

    w = 5e-6
    model = lg.Model("wr_band_forms")
    x = model.coordinate("x")
    model.kinetic_energy = x.diff(model.t) ** 2 / 2
    model.load("drive", along=x, force=sp.Float(0.0))
    forms = {"located": ProfileContact(pc.table, transfer=w), "free": ProfileContact(pc.table, transfer=w, located=False)}
    for k, f in forms.items():
        model.output(f"r_{k}", f.expr("r_right", x))
        model.output(f"dr_{k}", sp.diff(f.expr("rise_right", x), x))
    eom = lg.derive(model)
    assert len(eom.events) == 2 * len(pc.breaks("r_right"))   # the located band's two ends per jump
    system = lg.build(eom)
    t = np.linspace(0.0, 1.0, 4001)
    res = lg.simulate(system, t, y0=[-5e-4, 1e-3], rtol=1e-10, atol=1e-13)   # x = -0.5 .. +0.5 mm
    xt = -5e-4 + 1e-3 * t
    ref = forms["free"]
    for k in forms:
        assert np.max(np.abs(res.outputs[f"r_{k}"] - ref.evaluate("r_right", xt))) < 1e-12
        d = np.array([float(sp.diff(ref.expr("rise_right", sp.Symbol("y")), sp.Symbol("y")).subs(sp.Symbol("y"), v))
                      for v in xt[::100]])
        assert np.max(np.abs(res.outputs[f"dr_{k}"][::100] - d)) < 1e-9
    inside = np.abs(xt - pc.breaks("r_right")[0]) < w
    assert inside.sum() >= 30                                        # samples in the band itself


def test_rise_is_continuous_at_the_jumps_with_slope_tan(pc):
    """The wheel's rise over its rail: continuous where the rolling radius jumps; slope ~ tan(delta) near 0."""
    T = pc.table
    for side in ("right", "left"):
        for j in pc.breaks(f"r_{side}"):
            jump_r = T(f"r_{side}", j + 1e-9) - T(f"r_{side}", j - 1e-9)
            jump_h = T(f"rise_{side}", j + 1e-9) - T(f"rise_{side}", j - 1e-9)
            assert abs(jump_r) > 1e-5 and abs(jump_h) < 1e-8
        for y0 in (-0.001, 0.0, 0.001):           # near the centre its slope is the contact angle's tangent
            s = 1.0 if side == "right" else -1.0
            slope = T(f"rise_{side}", y0, derivative=1)
            assert slope == pytest.approx(s * T(f"tan_{side}", y0), abs=3e-3)
    y = sp.Symbol("y")
    assert float(pc.rise("right", y).subs(y, 0.0)) == pytest.approx(0.0, abs=1e-15)
