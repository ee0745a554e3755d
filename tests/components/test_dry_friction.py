"""DryFriction with true stick: closed forms and bad input.

- the stick-slip oscillator (mass, spring, belt at vb, static > kinetic): period, stuck share and
  amplitude of its limit cycle;
- a block on an incline: stuck below the static angle (exactly at rest, the friction force
  m g sin(theta)), sliding above it, and launched uphill stopping at the closed-form time and
  staying stuck; a normal force that changes sign: the friction vanishes, never reverses;
- several contacts: the same model with its contacts declared in the other order gives the same
  run; redundant stuck rows share the load (minimum norm); an initial state inconsistent with the
  contacts declared stuck (``stuck=``) is refused with the contact and the residual.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen import components
from lagrange_gen.common.errors import ModelError, SimulationError

MASS, K, VB, FS, FK = 1.0, 100.0, 0.1, 6.0, 4.0


def belt_model() -> lg.Model:
    m = lg.Model("df_belt")
    mass, k, vb = m.parameters(mass=MASS, k=K, vb=VB)
    x = m.coordinates("x")
    t = m.t
    m.kinetic_energy = mass * x.diff(t) ** 2 / 2
    m.element("spring", deflection=x, stiffness=k)
    m.element("belt", deflection=x - vb * t, force=components.DryFriction(static=FS, kinetic=FK))
    m.output("f_belt", m.force_of("belt"))
    return m


def limit_cycle() -> dict:
    """The closed-form limit cycle: stuck from x = x_k - (x_s - x_k) to x_s = F_s/k at the belt speed,
    then slipping about x_k = F_k/k (harmonic, omega = sqrt(k/m), amplitude A) back to belt speed:
    x swings between x_k - A and x_k + A."""
    w = math.sqrt(K / MASS)
    xs, xk = FS / K, FK / K
    A = math.hypot(xs - xk, VB / w)
    t_stick = 2 * (xs - xk) / VB
    t_slip = (math.pi + 2 * math.atan2(VB / w, xs - xk)) / w
    return dict(period=t_stick + t_slip, share=t_stick / (t_stick + t_slip), xmax=xk + A, xmin=xk - A)


@pytest.mark.slow
def test_stick_slip_oscillator_limit_cycle():
    s = lg.build(lg.derive(belt_model()))
    t = np.linspace(0.0, 6.0, 60001)
    r = lg.simulate(s, t, y0=[0.0, 0.0], rtol=1e-10, atol=1e-12)
    ref = limit_cycle()
    kinds = [e.kind for e in r.events]
    assert kinds[:4] == ["stick", "slip", "stick", "slip"] and {e.name for e in r.events} == {"belt"}
    st = np.array([e.t for e in r.events if e.kind == "stick"])
    sl = np.array([e.t for e in r.events if e.kind == "slip"])
    # on the cycle (after the first stick): period, stuck share
    period = np.diff(st[1:])
    np.testing.assert_allclose(period, ref["period"], rtol=1e-8)
    stuck = sl[1:len(st)] - st[1:len(sl)]
    np.testing.assert_allclose(stuck / ref["period"], ref["share"], rtol=1e-7)
    cyc = t > st[1]
    assert r.q[0][cyc].max() == pytest.approx(ref["xmax"], abs=1e-8)
    assert r.q[0][cyc].min() == pytest.approx(ref["xmin"], abs=1e-6)
    # stuck: the rate is the belt's, the friction force is what holds the mass (-k x), within F_s
    for a, b in zip(st[1:], sl[1:]):
        inside = (t > a + 1e-6) & (t < b - 1e-6)
        np.testing.assert_allclose(r.qd[0][inside], VB, atol=1e-9)
        np.testing.assert_allclose(r["f_belt"][inside], -K * r.q[0][inside], atol=1e-7)
        assert np.all(np.abs(r["f_belt"][inside]) <= FS + 1e-9)
    # slipping (mass slower than the belt): the kinetic force against the rate
    slip = (r.qd[0] < VB - 1e-6)
    np.testing.assert_allclose(r["f_belt"][slip], -FK)
    # the other integrators agree on the switching times
    for method in ("rosenbrock", "rosw"):
        r2 = lg.simulate(s, t, y0=[0.0, 0.0], method=method, rtol=1e-9, atol=1e-11)
        st2 = np.array([e.t for e in r2.events if e.kind == "stick"])
        np.testing.assert_allclose(st2[:len(st)], st[:len(st2)], atol=1e-6)


def incline_model() -> lg.Model:
    m = lg.Model("df_incline")
    mass, g, th, mus, muk = m.parameters(mass=2.0, g=9.81, theta=0.3, mu_s=0.5, mu_k=0.4)
    s = m.coordinates("s")  # down the slope
    lift = m.inputs("lift")  # an upward pull on the block (N)
    t = m.t
    m.kinetic_energy = mass * s.diff(t) ** 2 / 2
    m.potential_energy = -mass * g * sp.sin(th) * s
    m.element("contact", deflection=s,
              force=components.DryFriction(static=mus, kinetic=muk, normal=mass * g * sp.cos(th) - lift))
    m.output("f", m.force_of("contact"))
    return m


@pytest.fixture(scope="module")
def incline():
    return lg.build(lg.derive(incline_model()))


@pytest.mark.slow
def test_incline_stuck_below_the_static_angle_slides_above(incline):
    t = np.linspace(0.0, 2.0, 201)
    z = {"lift": np.zeros_like(t)}
    mg = 2.0 * 9.81
    # tan(0.3) = 0.309 < 0.5: stuck, at rest, the friction carries the slope's pull
    r = lg.simulate(incline, t, inputs=z, y0=[0.0, 0.0])
    assert r.events == []
    assert np.max(np.abs(r.q[0])) < 1e-12 and np.max(np.abs(r.qd[0])) < 1e-12
    np.testing.assert_allclose(r["f"], mg * math.sin(0.3), rtol=1e-12)
    # tan(0.5) = 0.546 > 0.5: slides from rest with a = g (sin - mu_k cos)
    r = lg.simulate(incline, t, inputs=z, params={"theta": 0.5}, y0=[0.0, 0.0], rtol=1e-10, atol=1e-12)
    a = 9.81 * (math.sin(0.5) - 0.4 * math.cos(0.5))
    np.testing.assert_allclose(r.q[0], a * t ** 2 / 2, atol=1e-9)
    np.testing.assert_allclose(r["f"], 0.4 * mg * math.cos(0.5))


@pytest.mark.slow
def test_incline_launched_uphill_stops_at_the_closed_form_time_and_sticks(incline):
    t = np.linspace(0.0, 1.0, 101)
    v0 = 2.0
    r = lg.simulate(incline, t, inputs={"lift": np.zeros_like(t)}, y0=[0.0, -v0], rtol=1e-10, atol=1e-12)
    t_stop = v0 / (9.81 * (math.sin(0.3) + 0.4 * math.cos(0.3)))
    assert [e.kind for e in r.events] == ["stick"]
    assert abs(r.events[0].t - t_stop) < 1e-9
    after = t > t_stop
    s_stop = -v0 * t_stop + 0.5 * v0 / t_stop * t_stop ** 2
    np.testing.assert_allclose(r.q[0][after], s_stop, atol=1e-9)
    np.testing.assert_allclose(r.qd[0][after], 0.0, atol=1e-9)


@pytest.mark.slow
def test_normal_force_through_zero_friction_vanishes_never_reverses(incline):
    # the pull grows through the normal load: stuck, then sliding, then lifted off (N < 0)
    t = np.linspace(0.0, 2.0, 2001)
    mg = 2.0 * 9.81
    lift = mg * math.cos(0.3) * t  # N = m g cos(theta) (1 - t): zero at t = 1
    r = lg.simulate(incline, t, inputs={"lift": lift}, y0=[0.0, 0.0], rtol=1e-10, atol=1e-12)
    kinds = [(e.name, e.kind) for e in r.events]
    assert ("contact", "slip") in kinds
    t_slip = next(e.t for e in r.events if e.kind == "slip")
    # slip starts where m g sin = mu_s N(t): 1 - tan(0.3) / 0.5
    assert t_slip == pytest.approx(1 - math.tan(0.3) / 0.5, abs=1e-6)
    f = r["f"]
    assert np.all(f >= -1e-12)  # never reverses
    np.testing.assert_allclose(f[t > 1.0 + 1e-6], 0.0, atol=1e-12)  # lifted off: no friction
    off = t > 1.0 + 1e-6
    np.testing.assert_allclose(np.gradient(r.qd[0][off], t[off])[5:-5], 9.81 * math.sin(0.3), rtol=1e-5)


def two_blocks(order: tuple[str, str]) -> lg.Model:
    m = lg.Model("df_two_" + "".join(order))
    m1, m2, k, P = m.parameters(m1=1.0, m2=1.5, k=400.0, P=12.0)
    x1, x2 = m.coordinates("x1 x2")
    t = m.t
    m.kinetic_energy = (m1 * x1.diff(t) ** 2 + m2 * x2.diff(t) ** 2) / 2
    m.element("link", deflection=x2 - x1, stiffness=k)
    m.load("pull", along=x2, force=P * sp.sin(3 * t))
    laws = {"f1": (x1, components.DryFriction(static=5.0, kinetic=3.0)),
            "f2": (x2, components.DryFriction(static=5.0, kinetic=3.0))}
    for name in order:
        d, law = laws[name]
        m.element(name, deflection=d, force=law)
    return m


@pytest.mark.slow
def test_several_contacts_resolved_independently_of_their_order():
    ra = lg.simulate(lg.build(lg.derive(two_blocks(("f1", "f2")))), np.linspace(0, 4, 401), rtol=1e-10, atol=1e-12)
    rb = lg.simulate(lg.build(lg.derive(two_blocks(("f2", "f1")))), np.linspace(0, 4, 401), rtol=1e-10, atol=1e-12)
    assert len(ra.events) >= 4 and {e.name for e in ra.events} == {"f1", "f2"}
    assert [(e.name, e.kind) for e in ra.events] == [(e.name, e.kind) for e in rb.events]
    np.testing.assert_allclose([e.t for e in ra.events], [e.t for e in rb.events], atol=1e-9)
    np.testing.assert_allclose(ra.q, rb.q, atol=1e-9)
    for name in ("f1", "f2"):
        assert np.all(np.abs(ra.forces[name]) <= 5.0 + 1e-9)


def test_bad_limits_are_refused():
    with pytest.raises(ModelError, match="static limit 3 is below the kinetic one 4"):
        components.DryFriction(static=3.0, kinetic=4.0)
    with pytest.raises(ModelError, match="kinetic must be non-negative"):
        components.DryFriction(static=3.0, kinetic=-1.0)
    with pytest.raises(ModelError, match="static must be finite"):
        components.DryFriction(static=float("nan"), kinetic=1.0)
    with pytest.raises(ModelError, match="static must be a number"):
        components.DryFriction(static="fast", kinetic=1.0)
    # parameters are checked at their defaults when derived
    m = belt_model()
    mus = m.parameter("mu_lo", 1.0)
    m.element("second", deflection=m.q[0], force=components.DryFriction(static=mus, kinetic=2.0))
    with pytest.raises(ModelError, match="'second'.*static limit 1 is below the kinetic one 2"):
        lg.derive(m)


@pytest.mark.slow
def test_redundant_stuck_contacts_share_the_load_and_bad_initial_states_are_refused():
    m = lg.Model("df_redundant")
    mass, P = m.parameters(mass=1.0, P=1.0)
    x = m.coordinates("x")
    t = m.t
    m.kinetic_energy = mass * x.diff(t) ** 2 / 2
    m.load("push", along=x, force=P)
    m.element("pad_a", deflection=x, force=components.DryFriction(static=5.0, kinetic=3.0))
    m.element("pad_b", deflection=x, force=components.DryFriction(static=5.0, kinetic=3.0))
    s = lg.build(lg.derive(m))
    tt = np.linspace(0, 1, 11)
    # statically indeterminate (two stuck rows on one deflection): the minimum-norm split, at rest
    r = lg.simulate(s, tt, stuck=["pad_a", "pad_b"])
    assert r.events == [] and np.max(np.abs(r.q[0])) < 1e-10  # the regularised rows: 1e-11 relative residual
    np.testing.assert_allclose(r.forces["pad_a"], 0.5, rtol=1e-9)
    np.testing.assert_allclose(r.forces["pad_b"], 0.5, rtol=1e-9)
    # sliding, both pads decelerate it (1 - 6 N) to rest at t = 0.2 s, where both stick
    r = lg.simulate(s, tt, y0=[0.0, 1.0], rtol=1e-10, atol=1e-12)
    assert sorted((e.name, e.kind) for e in r.events) == [("pad_a", "stick"), ("pad_b", "stick")]
    assert r.events[0].t == pytest.approx(0.2, abs=1e-9)
    np.testing.assert_allclose(r.q[0][tt > 0.25], 0.1, atol=1e-9)
    # an initial state inconsistent with the contacts declared stuck
    with pytest.raises(SimulationError, match=r"inconsistent with the stuck contact 'pad_a': its rate is 1"):
        lg.simulate(s, tt, y0=[0.0, 1.0], stuck="pad_a")
    with pytest.raises(SimulationError, match=r"inconsistent with the stuck contact 'pad_a': holding it needs a "
                                              r"friction force of 9 N, beyond its static limit 5 N"):
        lg.simulate(s, tt, params={"P": 12.0}, stuck=["pad_a"])
    with pytest.raises(SimulationError, match=r"stuck='pad_c'.*no DryFriction element 'pad_c'.*pad_a, pad_b"):
        lg.simulate(s, tt, stuck="pad_c")


def test_unsupported_uses_are_refused_at_derivation():
    m = lg.Model("df_half")
    mass, c = m.parameters(mass=1.0, c=10.0)
    x, h = m.coordinates("x h")
    t = m.t
    m.kinetic_energy = mass * x.diff(t) ** 2 / 2
    m.element("damper", deflection=x - h, damping=c)
    m.element("pad", deflection=h, force=components.DryFriction(static=2.0, kinetic=1.0))
    with pytest.raises(ModelError, match=r"'pad': DryFriction on a deflection that moves a half DOF \(h"):
        lg.derive(m)
    m = lg.Model("df_sum")
    mass, = m.parameters(mass=1.0)
    x = m.coordinates("x")
    m.kinetic_energy = mass * x.diff(m.t) ** 2 / 2
    law = components.DryFriction(static=2.0, kinetic=1.0)
    m.element("pad", deflection=x, force=lambda d, v: law(d, v) + 3 * d)
    with pytest.raises(ModelError, match="'pad': a DryFriction law cannot be combined"):
        lg.derive(m)


def test_contact_rows_are_the_deflection_gradient_and_its_rate():
    m = lg.Model("df_rows")
    mass, r = m.parameters(mass=1.0, r=0.5)
    x, th = m.coordinates("x th")
    w = m.inputs("w")
    t = m.t
    m.kinetic_energy = mass * (x.diff(t) ** 2 + th.diff(t) ** 2) / 2
    m.element("roll", deflection=x - r * sp.sin(th) - w, force=components.DryFriction(static=2.0, kinetic=1.0))
    eom = lg.derive(m)
    (c,) = eom.contacts
    qx, qt = eom.qs
    ux, ut = eom.us
    assert sp.simplify(c.G[0] - 1) == 0 and sp.simplify(c.G[1] + r * sp.cos(qt)) == 0
    # stuck: v' = G q'' - gamma = 0 with gamma = -(dv/dq q' + dv/dt): here -(r sin(th) th'^2) - w''
    assert sp.simplify(c.gamma - (-r * sp.sin(qt) * ut ** 2 + eom.wdds[0])) == 0
    rate_rel, stick_rel = eom.events[c.rate_relation], eom.events[c.stick_relation]
    assert rate_rel.role == "rate" and rate_rel.frozen and stick_rel.role == "stick" and not stick_rel.frozen


@pytest.mark.slow
def test_equal_static_and_kinetic_limits_run_and_slip_harmonically():
    """static = kinetic (plain Coulomb friction): at the switch the force needed to stay stuck is the
    limit itself (held within round-off), never an 'inconsistent stick/slip state'.  The mass, carried
    by the belt until k x = F, then slips about x_k = F/k with amplitude vb/omega, touching belt speed
    once a period."""
    m = lg.Model("df_belt_equal")
    mass, k, vb = m.parameters(mass=MASS, k=K, vb=VB)
    x = m.coordinates("x")
    m.kinetic_energy = mass * x.diff(m.t) ** 2 / 2
    m.element("spring", deflection=x, stiffness=k)
    m.element("belt", deflection=x - vb * m.t, force=components.DryFriction(static=FK, kinetic=FK))
    s = lg.build(lg.derive(m))
    t = np.linspace(0.0, 3.0, 30001)
    r = lg.simulate(s, t, y0=[0.0, 0.0], rtol=1e-10, atol=1e-12)
    w, xk = math.sqrt(K / MASS), FK / K
    after = t > xk / VB + 1e-3  # past the first stuck stretch
    assert r.q[0][after].max() == pytest.approx(xk + VB / w, abs=1e-6)
    assert r.q[0][after].min() == pytest.approx(xk - VB / w, abs=1e-6)
    assert r.qd[0].max() <= VB + 1e-9


@pytest.mark.slow
def test_a_rate_a_roundoff_past_zero_is_put_on_the_slip_side_before_a_restart():
    """A contact slipping from rest (direction s) whose rate is still a round-off on the other side of
    zero (a located stick leaves it just past zero) gets it moved just onto the slip side, by far less
    than atol: otherwise the restart sees the relation already switched, and with a near-zero slip
    acceleration that repeats at every restart (the freight car's lateral-wedge event storm)."""
    from lagrange_gen.runtime.eventloop import _Friction

    s = lg.build(lg.derive(belt_model()))
    mod = s.module
    p = np.array([float(s.eom.defaults[q]) for q in s.eom.params])
    fr = _Friction(s, p, np.zeros(0), np.zeros(0))
    fr.p = p
    (c,) = range(len(fr.cs))
    for dirn, v0 in ((-1.0, 3e-13), (1.0, -2e-12)):
        fr.stuck[c], fr.dirn[c] = False, dirn
        x = np.array([0.03, VB + v0])  # x' - vb = v0: the belt contact's rate
        g = np.asarray(mod.event_values(0.0, x, p, *fr.inp(0.0)))
        assert g[fr.kv[c]] == pytest.approx(v0, abs=1e-15)
        fr.settle(0.0, x, g, vtol=1e-9)
        v = x[1] - VB
        assert dirn * v > 0 and abs(v) < 1e-12  # on the slip side, within round-off of zero
    # a rate on its slip side, or beyond vtol, is left alone
    fr.dirn[c] = 1.0
    for v0 in (2e-13, -5e-9):
        x = np.array([0.03, VB + v0])
        g = np.asarray(mod.event_values(0.0, x, p, *fr.inp(0.0)))
        fr.settle(0.0, x, g, vtol=1e-9)
        assert x[1] == VB + v0
    # ... unless the contact slips from stuck at this switch: a stuck rate is held at zero only at the
    # acceleration level, so it drifts by the integrator's error (beyond vtol; the freight car's ramp-down
    # stormed on a wedge slipping from stuck with its rate 1.6e-8 on the far side at atol 1e-8)
    x = np.array([0.03, VB - 5e-9])
    g = np.asarray(mod.event_values(0.0, x, p, *fr.inp(0.0)))
    fr.settle(0.0, x, g, vtol=1e-9, fresh={c})
    assert 0 < x[1] - VB < 1e-12


def test_the_stick_relation_is_zero_at_the_edge_of_the_stuck_band():
    """A stuck contact holds while |lam| <= F_s (1 + STICK_RTOL) + STICK_ATOL (the consistency checks at a
    switch); its stick relation has its zero there, g = F_s (1 + STICK_RTOL) + STICK_ATOL - |lam|, so a
    contact stuck inside the band does not see its relation already switched at the restart (with
    g = F_s - |lam|, a wedge whose needed force crossed its limit slowly stuck and slipped every 1e-13 s:
    the freight car's ramp-down storms, issue 26)."""
    from lagrange_gen.derivation.nonsmooth import STICK_ATOL, STICK_RTOL

    eom = lg.derive(belt_model())
    (c,) = eom.contacts
    g = eom.events[c.stick_relation].g
    band = FS * (1 + STICK_RTOL) + STICK_ATOL
    assert float(g.subs(c.lam, 0.0)) == pytest.approx(band, rel=1e-15, abs=0)
    inside, outside = FS * (1 + 0.5 * STICK_RTOL), FS * (1 + 2 * STICK_RTOL)
    assert float(g.subs(c.lam, inside)) > 0 and float(g.subs(c.lam, -inside)) > 0
    assert float(g.subs(c.lam, outside)) < 0


@pytest.mark.slow
def test_the_box_of_contacts_at_rest_uses_the_static_limits_of_the_stuck_state():
    """The box QP that settles many contacts at rest at once bounds each force by ``F_s`` itself: a block pulled
    above its static limit slips, one below it stays stuck (on the main of 2026-12-24 the bound was taken as
    ``F_s + |lam|``, with ``F_s - |lam|`` evaluated in the slipping modes, and accepted both stuck)."""
    from lagrange_gen.runtime.eventloop import _Friction

    m = lg.Model("df_box_limits")
    m1, m2, P1, P2 = m.parameters(m1=1.0, m2=2.0, P1=8.0, P2=2.0)
    x1, x2 = m.coordinates("x1 x2")
    m.kinetic_energy = (m1 * x1.diff(m.t) ** 2 + m2 * x2.diff(m.t) ** 2) / 2
    m.load("pull1", along=x1, force=P1)
    m.load("pull2", along=x2, force=P2)
    m.element("f1", deflection=x1, force=components.DryFriction(static=5.0, kinetic=3.0))
    m.element("f2", deflection=x2, force=components.DryFriction(static=5.0, kinetic=3.0))
    system = lg.build(lg.derive(m))
    p = np.array(system.defaults, dtype=float)
    fr = _Friction(system, p, np.zeros(1), np.zeros((1, 0, 4)))
    modes = fr._box(0.0, np.zeros(system.nx), p, [0, 1])
    assert modes == [1, 0]
