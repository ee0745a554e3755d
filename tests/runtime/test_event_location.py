"""The event location of the compiled integrators: an Anderson-Bjorck iteration on the step's interpolant.

- which models need the right-hand side to evaluate their event functions: a one-sided stop's gap
  is a function of the state alone (``EventSpec.rhs`` false: the location evaluates ``lg_events``
  at interpolated states, no right-hand side but the one at the located point); a stuck friction
  contact's event reads its force, a multiplier of ``lg_rhs`` (``rhs`` true);
- with fixed-step RK4 every step costs 4 stages and 1 event check, so the right-hand sides beyond
  ``5 nsteps`` are the location's: 1 per event for the stop, a few iterations per event
  for the belt (the bisection took about 25 for dt = 2e-5 down to the 1e-12 s resolution); with DOPRI5
  a stick (the rate reaching zero) costs no location right-hand side (per relation:
  ``EventSpec.rhs_each``), and the
  located times still agree with the closed forms (tests/runtime/test_events.py,
  tests/components/test_dry_friction.py check them to 1e-9 s).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen import components
from lagrange_gen.codegen.sections import module_spec

M, K, KS, G0, V0 = 1.0, 100.0, 1.0e5, 0.01, 0.5
VB, FS, FK = 0.1, 6.0, 4.0


def stop_model() -> lg.Model:
    """Mass on a spring, a one-sided stop at g0 (k_s max(0, x - g0)), a zero-force gap on the input w."""
    m = lg.Model("evl_stop")
    mass, k, ks, g0, kz = m.parameters(mass=M, k=K, ks=KS, g0=G0, kz=1.0e3)
    x = m.coordinates("x")
    w = m.inputs("w")
    m.kinetic_energy = mass * x.diff(m.t) ** 2 / 2
    m.element("spring", deflection=x, stiffness=k)
    m.element("stop", deflection=x - g0, force=lambda d, v: ks * sp.Max(0, d))
    m.element("gap", deflection=x, force=lambda d, v: kz * sp.Max(0, w) * d)
    return m


def belt_model() -> lg.Model:
    """Mass on a spring on a belt at vb, dry friction with static FS > kinetic FK."""
    m = lg.Model("evl_belt")
    mass, k, vb = m.parameters(mass=M, k=K, vb=VB)
    x = m.coordinates("x")
    m.kinetic_energy = mass * x.diff(m.t) ** 2 / 2
    m.element("spring", deflection=x, stiffness=k)
    m.element("belt", deflection=x - vb * m.t, force=components.DryFriction(static=FS, kinetic=FK))
    return m


def closed_form_times() -> tuple[float, float]:
    """Contact onset and release of the mass started at x = 0 with V0 toward the stop."""
    w = math.sqrt(K / M)
    tc = math.asin(G0 * w / V0) / w
    vc = V0 * math.cos(w * tc)
    W = math.sqrt((K + KS) / M)
    th0 = math.atan2(-vc / W, G0 - KS * G0 / (K + KS))
    return tc, tc - 2 * th0 / W


def stick_slip_period() -> float:
    """The belt's limit cycle: stuck for 2 (x_s - x_k) / vb, slipping harmonically about x_k = FK / k."""
    w = math.sqrt(K / M)
    xs, xk = FS / K, FK / K
    return 2 * (xs - xk) / VB + (math.pi + 2 * math.atan2(VB / w, xs - xk)) / w


def test_event_functions_of_the_state_alone_need_no_right_hand_side():
    stop = module_spec(lg.derive(stop_model()), cse=True, jacobian=False, key="k")[0]
    belt = module_spec(lg.derive(belt_model()), cse=True, jacobian=False, key="k")[0]
    assert stop.nev == 2 and not stop.events.rhs
    assert belt.nev >= 1 and belt.events.rhs
    assert any("c->lam[" in line for line in belt.events.tmp + belt.events.g)


def test_each_relation_says_whether_it_needs_the_right_hand_side():
    """A friction contact's rate relation is a function of the state (its slip -> stick switch is located
    on ``lg_events`` alone); its stick relation reads the contact's force (``c->lam``)."""
    eom = lg.derive(belt_model())
    belt = module_spec(eom, cse=True, jacobian=False, key="k")[0]
    each = [int(v) for v in belt.events.rhs_each.split(",")]
    assert len(each) == belt.nev == len(eom.events)
    roles = [r.role for r in eom.events]
    assert {each[k] for k, role in enumerate(roles) if role == "rate"} == {0}
    assert {each[k] for k, role in enumerate(roles) if role == "stick"} == {1}
    stop = module_spec(lg.derive(stop_model()), cse=True, jacobian=False, key="k")[0]
    assert stop.events.rhs_each == "0, 0"


def _location_rhs_per_event(r) -> float:
    return (r.stats["nfev"] - 5 * r.stats["nsteps"]) / r.stats["nevents"]


@pytest.mark.slow
def test_state_only_events_are_located_without_right_hand_sides():
    s = lg.build(lg.derive(stop_model()))
    t = np.linspace(0.0, 0.2, 201)
    r = lg.simulate(s, t, inputs={"w": np.zeros_like(t)}, y0=[0.0, V0], method="rk4", dt=2e-5)
    tc, tr = closed_form_times()
    assert [e.kind for e in r.events[:2]] == ["close", "open"]
    assert abs(r.events[0].t - tc) < 5e-9 and abs(r.events[1].t - tr) < 5e-9
    assert _location_rhs_per_event(r) <= 1.0


@pytest.mark.slow
def test_stuck_contact_events_are_located_in_few_right_hand_sides():
    s = lg.build(lg.derive(belt_model()))
    t = np.linspace(0.0, 3.0, 301)
    r = lg.simulate(s, t, y0=[0.0, 0.0], method="rk4", dt=2e-5)
    st = np.array([e.t for e in r.events if e.kind == "stick"])
    assert len(st) >= 3
    assert np.diff(st)[1:] == pytest.approx(stick_slip_period(), rel=1e-6)
    assert _location_rhs_per_event(r) <= 10.0
    assert math.isfinite(r.q[0][-1])


@pytest.mark.slow
def test_dopri5_switches_cost_few_right_hand_sides_beyond_the_steps():
    """DOPRI5 on the belt, every switch resolved in compiled code: beyond the steps' own 6 stages, each
    event costs its location (none for a stick: the rate is a function of the state), the located point,
    the new mode's first evaluation (then the restart's first stage: first same as last) and nothing for
    the first step's cap (from its second stage).  Before: about 9.5 per event."""
    s = lg.build(lg.derive(belt_model()))
    t = np.linspace(0.0, 3.0, 301)
    r = lg.simulate(s, t, y0=[0.0, 0.0], method="dopri5", rtol=1e-8, atol=1e-10)
    st = np.array([e.t for e in r.events if e.kind == "stick"])
    assert len(st) >= 3
    assert np.diff(st)[1:] == pytest.approx(stick_slip_period(), rel=1e-8)
    extra = (r.stats["nfev"] - 6 * (r.stats["nsteps"] + r.stats["nrejected"])) / r.stats["nevents"]
    assert extra <= 5.0
