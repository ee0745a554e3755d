"""Events in the compiled integrators: switching relations located, restarted in the new mode.

A mass on a spring hits a one-sided stop (``k_s max(0, x - g0)``): contact onset and release
against the closed forms, with every method; a sign-law friction chatters (event storm
reported, never a hang); ``exact`` refuses; a relation that is identically zero on the run
never switches; a model without relations is left as it was.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen.common.errors import SimulationError

M, K, KS, G0, V0 = 1.0, 100.0, 1.0e5, 0.01, 0.5


def stop_model() -> lg.Model:
    """Mass on a spring, a one-sided stop at g0, and a spring on the input w behind a zero-force gap."""
    m = lg.Model("ev_stop")
    mass, k, ks, g0, kz = m.parameters(mass=M, k=K, ks=KS, g0=G0, kz=1.0e3)
    x = m.coordinates("x")
    w = m.inputs("w")
    t = m.t
    m.kinetic_energy = mass * x.diff(t) ** 2 / 2
    m.element("spring", deflection=x, stiffness=k)
    m.element("stop", deflection=x - g0, force=lambda d, v: ks * sp.Max(0, d))
    m.element("gap", deflection=x, force=lambda d, v: kz * sp.Max(0, w) * d)  # w = 0 on the runs: never switches
    return m


@pytest.fixture(scope="module")
def stop():
    return lg.build(lg.derive(stop_model()))


def closed_form_times() -> tuple[float, float]:
    """Contact onset and release of the mass started at x = 0 with V0 toward the stop."""
    w = math.sqrt(K / M)
    tc = math.asin(G0 * w / V0) / w
    vc = V0 * math.cos(w * tc)
    W = math.sqrt((K + KS) / M)
    xe = KS * G0 / (K + KS)
    th0 = math.atan2(-vc / W, G0 - xe)
    return tc, tc - 2 * th0 / W


def test_relations_become_event_functions_with_free_default_modes():
    eom = lg.derive(stop_model())
    rels = eom.events
    assert [r.name for r in rels] == ["stop", "gap"]
    assert all(r.frozen for r in rels)
    x = eom.qs[0]
    assert sp.simplify(rels[0].g - (x - eom.params[3])) == 0
    # the modes are trailing parameters defaulting to 0 (free): the laws are as before
    assert [p.name for p in eom.params[-2:]] == [r.mode.name for r in rels]
    assert all(eom.defaults[r.mode] == 0 for r in rels)
    free = eom.forcing[0].xreplace({r.mode: 0 for r in rels})
    for xv in (-0.02, 0.005, 0.03):
        f = float(free.xreplace({x: xv, **{p: eom.defaults[p] for p in eom.params[:5]}}).subs(eom.ws[0], 0))
        assert f == pytest.approx(-K * xv - KS * max(0.0, xv - G0))


@pytest.mark.slow
@pytest.mark.parametrize("method", ["dopri5", "rk4", "rosenbrock", "rosw"])
def test_stop_contact_located_to_1e9_s(stop, method):
    tc, tr = closed_form_times()
    t = np.linspace(0.0, 0.2, 201)
    kw = {"dt": 2e-5} if method == "rk4" else {"rtol": 1e-11, "atol": 1e-13}
    r = lg.simulate(stop, t, inputs={"w": np.zeros_like(t)}, y0=[0.0, V0], method=method, **kw)
    ev = [(e.name, e.kind) for e in r.events]
    assert ev[:2] == [("stop", "close"), ("stop", "open")]
    assert all(e.name == "stop" for e in r.events)  # the zero-force gap on w = 0 never switches
    tol = 1e-9 if method != "rk4" else 5e-9
    assert abs(r.events[0].t - tc) < tol
    assert abs(r.events[1].t - tr) < tol
    assert r.stats["nevents"] == len(r.events)
    # in the open stretch before contact the motion is the free harmonic one
    pre = t < tc
    np.testing.assert_allclose(r.q[0][pre], V0 / math.sqrt(K / M) * np.sin(math.sqrt(K / M) * t[pre]), atol=1e-8)
    # the element forces follow each stretch's mode
    f = r.forces["stop"]
    assert np.all(f[(t > tc + 1e-6) & (t < tr - 1e-6)] > 0) and np.all(f[pre] == 0)


@pytest.mark.slow
def test_events_do_not_change_the_result_beyond_tolerance(stop):
    t = np.linspace(0.0, 0.5, 501)
    kw = dict(inputs={"w": np.zeros_like(t)}, y0=[0.0, V0], rtol=1e-10, atol=1e-12)
    a = lg.simulate(stop, t, **kw)
    b = lg.simulate(stop, t, events=False, **kw)
    assert b.events == [] and len(a.events) >= 2
    np.testing.assert_allclose(a.q, b.q, atol=1e-6)


def test_dopri5_continues_its_step_control_across_switches(stop):
    """200 switches of a relation that changes nothing (the gap's spring has ``kz = 0``; its relation is the
    input ``w = sin(20 pi t + 0.3)``): each restart continues the step-size control (the step DOPRI5 proposed
    after the step that crossed the switch, its controller's memory), so the run costs the free run's steps
    plus about half a step per switch (the step cut at the switch), not a new ramp of its step after each one
    (before: the stretch's mean step and a fresh controller, 802 steps against 512 + 200)."""
    t = np.linspace(0.0, 10.0, 10001)
    kw = dict(inputs={"w": np.sin(20.0 * np.pi * t + 0.3)}, params={"kz": 0.0, "g0": 1.0}, y0=[0.0, V0],
              rtol=1e-6, atol=1e-9)
    a = lg.simulate(stop, t, **kw)
    b = lg.simulate(stop, t, events=False, **kw)
    assert len(a.events) == 200 and {e.name for e in a.events} == {"gap"}
    assert a.stats["nsteps"] <= b.stats["nsteps"] + 0.75 * len(a.events)
    np.testing.assert_allclose(a.q, b.q, atol=2e-6)


@pytest.mark.slow
def test_exact_refuses_a_model_with_relations(stop):
    t = np.linspace(0.0, 0.1, 11)
    with pytest.raises(SimulationError, match=r"exact.*switching relation.*'stop'"):
        lg.simulate(stop, t, inputs={"w": np.zeros_like(t)}, method="exact")


@pytest.mark.slow
def test_sign_law_chatter_is_reported_as_an_event_storm():
    m = lg.Model("ev_chatter")
    mass, k, vb = m.parameters(mass=1.0, k=100.0, vb=0.1)
    x = m.coordinates("x")
    t = m.t
    m.kinetic_energy = mass * x.diff(t) ** 2 / 2
    m.element("spring", deflection=x, stiffness=k)
    m.element("belt", deflection=x - vb * t, force=lambda d, v: 4.0 * sp.sign(v))
    s = lg.build(lg.derive(m))
    with pytest.raises(SimulationError, match=r"event storm.*'belt'.*t = 0\.0"):
        lg.simulate(s, np.linspace(0.0, 1.0, 11), y0=[0.0, 0.0])


@pytest.mark.slow
def test_held_inputs_and_events_rk4_agrees_with_dopri5(stop):
    # zoh input: the gap's law switches at knots (w changes sign), the stop by the motion; rk4's event
    # state is interpolated on the step's own input segment (not past the jump at its end knot)
    t = np.linspace(0.0, 0.2, 41)
    w = np.where(np.arange(t.size) % 3 == 0, 1.0, -1.0)
    kw = dict(inputs={"w": w}, y0=[0.0, V0], intersample="zoh")
    a = lg.simulate(stop, t, method="rk4", dt=2e-5, **kw)
    b = lg.simulate(stop, t, method="dopri5", rtol=1e-11, atol=1e-13, **kw)
    assert {e.name for e in a.events} == {"stop", "gap"}
    assert [(e.name, e.kind) for e in a.events] == [(e.name, e.kind) for e in b.events]
    np.testing.assert_allclose(a.q[0], b.q[0], atol=2e-8)
