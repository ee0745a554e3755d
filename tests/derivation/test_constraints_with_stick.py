"""Implicit constraints and sticking DryFriction contacts in one model (issues 25 and 26): one solve.

A stuck contact is one more row ``v = 0`` of the implicit constraints' augmented system, there only
while the contact is stuck (``codegen.spec.ContactSpec``).  Checked against

- a closed form: the stick-slip oscillator (spring, belt at ``vb``) whose mass is two bodies joined
  by an implicit rigid link ``x2 - x1 = L``, friction on the first, spring on the second.  The
  cycle is the one of a single mass ``m1 + m2``; the link force is ``k x`` while stuck and
  ``(m1 k x + m2 F_k) / (m1 + m2)`` while slipping;
- an independent reference: a bead with dry friction on a swinging rod (the rod a compound
  pendulum of angle ``th``; the bead in Cartesian ``(xb, yb)`` held on the rod by the implicit
  constraint ``xb cos th + yb sin th = 0``, a spring along the rod).  The reference is the same
  mechanics reduced by hand to ``(th, r)`` and integrated by scipy's ``solve_ivp`` (DOP853, its own
  event location): stick/slip times, the motion, the friction force and the rod's normal force
  ``m (r th'' + 2 r' th') + m g sin th`` (the constraint's multiplier).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen import components
from lagrange_gen.codegen.sections import module_spec
from lagrange_gen.common.errors import ModelError

M1, M2, K, VB, FS, FK, L = 0.4, 0.6, 100.0, 0.1, 6.0, 4.0, 0.2


def link_belt_model() -> lg.Model:
    m = lg.Model("cs_link_belt")
    m1, m2, k, vb, ll = m.parameters(m1=M1, m2=M2, k=K, vb=VB, L=L)
    x1, x2 = m.coordinates("x1 x2")
    t = m.t
    m.kinetic_energy = m1 * x1.diff(t) ** 2 / 2 + m2 * x2.diff(t) ** 2 / 2
    m.constraint("link", x2 - x1 - ll)
    m.element("spring", deflection=x2 - ll, stiffness=k)
    m.element("belt", deflection=x1 - vb * t, force=components.DryFriction(static=FS, kinetic=FK))
    m.output("f_belt", m.force_of("belt"))
    m.output("n_link", m.constraint_force("link"))
    return m


def test_a_model_with_implicit_constraints_and_dry_friction_derives_with_both_row_sets():
    """Refused before (two separate solves); now the stuck row is a row of the constraints' system."""
    eom = lg.derive(link_belt_model())
    assert eom.constraints.names == ("link",)
    assert [c.name for c in eom.contacts] == ["belt"]
    (c,) = eom.contacts
    assert [sp.simplify(g) for g in c.G] == [1, 0]  # v = x1' - vb: the stuck row on x1 only
    spec = module_spec(eom, cse=True, jacobian=True, key="x")[0]
    # the stuck columns are solved with the augmented matrix: [q''; lambda], 2 + 1 entries
    assert spec.cons.size == 3 and spec.contacts.size == 3 and spec.contacts.vec == spec.cons.vec


def test_a_normal_force_from_a_constraint_force_is_refused():
    m = lg.Model("cs_bad_normal")
    x1, x2 = m.coordinates("x1 x2")
    m.kinetic_energy = (x1.diff(m.t) ** 2 + x2.diff(m.t) ** 2) / 2
    m.constraint("link", x2 - x1)
    with pytest.raises(ModelError, match="constraint forces .* may only be used in outputs"):
        m.element("belt", deflection=x1,
                  force=components.DryFriction(static=0.5, kinetic=0.4, normal=m.constraint_force("link")))


@pytest.mark.slow
def test_linked_masses_on_a_belt_follow_the_closed_form_cycle_and_link_force():
    s = lg.build(lg.derive(link_belt_model()))
    t = np.linspace(0.0, 3.0, 30001)
    r = lg.simulate(s, t, y0=[0.0, L, 0.0, 0.0], rtol=1e-10, atol=1e-12)
    mt = M1 + M2
    w = math.sqrt(K / mt)
    xs, xk = FS / K, FK / K
    period = 2 * (xs - xk) / VB + (math.pi + 2 * math.atan2(VB / w, xs - xk)) / w
    kinds = [e.kind for e in r.events]
    assert kinds[:4] == ["stick", "slip", "stick", "slip"] and {e.name for e in r.events} == {"belt"}
    st = np.array([e.t for e in r.events if e.kind == "stick"])
    np.testing.assert_allclose(np.diff(st[1:]), period, rtol=1e-8)
    x, v = r.q[0], r.qd[0]
    np.testing.assert_allclose(r.q[1] - x, L, atol=1e-10)  # the link holds
    stuck = np.abs(v - VB) < 1e-9
    slip = v < VB - 1e-6
    assert stuck.sum() > 1000 and slip.sum() > 1000
    # stuck: the friction holds the spring, the link carries the spring's force
    np.testing.assert_allclose(r["f_belt"][stuck], -K * x[stuck], atol=1e-8)
    np.testing.assert_allclose(r["n_link"][stuck], K * x[stuck], atol=1e-8)
    # slipping: the kinetic force; the link accelerates the second mass with the first
    np.testing.assert_allclose(r["f_belt"][slip], -FK)
    np.testing.assert_allclose(r["n_link"][slip], (M1 * K * x[slip] + M2 * FK) / mt, atol=1e-8)


BEAD = dict(m=0.5, mr=2.0, lr=1.0, g=9.81, k=50.0, r0=0.5, Fs=3.5, Fk=3.0)
TH0 = 1.2
R_START = BEAD["r0"] + BEAD["m"] * BEAD["g"] * math.cos(TH0) / BEAD["k"]  # the spring balances gravity: at rest


def bead_model() -> lg.Model:
    md = lg.Model("cs_bead_rod")
    m, mr, lr, g, k, r0 = md.parameters(**{n: BEAD[n] for n in ("m", "mr", "lr", "g", "k", "r0")})
    th, xb, yb = md.coordinates("th xb yb")
    t = md.t
    md.kinetic_energy = mr * lr ** 2 / 3 * th.diff(t) ** 2 / 2 + m * (xb.diff(t) ** 2 + yb.diff(t) ** 2) / 2
    md.potential_energy = -mr * g * lr / 2 * sp.cos(th) + m * g * yb
    md.constraint("rod", xb * sp.cos(th) + yb * sp.sin(th))
    r = xb * sp.sin(th) - yb * sp.cos(th)  # the bead's distance along the rod
    md.element("spring", deflection=r - r0, stiffness=k)
    md.element("slide", deflection=r, force=components.DryFriction(static=BEAD["Fs"], kinetic=BEAD["Fk"]))
    md.output("r", r)
    md.output("f_slide", md.force_of("slide"))
    md.output("normal", md.constraint_force("rod"))
    return md


def bead_reference(T: float) -> tuple[list, list]:
    """The bead on the rod in (th, r), by hand: ``(I + m r^2) th'' + 2 m r r' th' + (m_r g l_r / 2 + m g r) sin th
    = 0`` and ``m r'' = D - F`` with ``D = m r th'^2 + m g cos th - k (r - r0)``; stuck (``r' = 0``): ``F = D``,
    until ``|D| > F_s``; slipping: ``F = F_k sign(r')``, until ``r'`` is back at zero (then stuck if ``|D| <= F_s``).
    Returns the events ``(t, kind)`` and the stretches ``(t_a, t_b, mode, dense solution)``."""
    from scipy.integrate import solve_ivp

    m, mr, lr, g, k, r0, fs, fk = (BEAD[n] for n in ("m", "mr", "lr", "g", "k", "r0", "Fs", "Fk"))
    inertia = mr * lr ** 2 / 3

    def drive(th, w, r):
        return m * r * w * w + m * g * math.cos(th) - k * (r - r0)

    def rhs(t, y, mode):
        th, w, r, v = y
        thdd = -(2 * m * r * v * w + (mr * g * lr / 2 + m * g * r) * math.sin(th)) / (inertia + m * r * r)
        rdd = 0.0 if mode == 0 else (drive(th, w, r) - fk * mode) / m
        return [w, thdd, v if mode else 0.0, rdd]

    t, y, mode = 0.0, np.array([TH0, 0.0, R_START, 0.0]), 0
    events, stretches = [], []
    while t < T:
        if mode == 0:
            def ev(tt, yy, md):
                return abs(drive(yy[0], yy[1], yy[2])) - fs
        else:
            def ev(tt, yy, md):
                return yy[3]
            ev.direction = -mode  # the rate back through zero (it starts at zero)
        ev.terminal = True
        sol = solve_ivp(rhs, (t, T), y, args=(mode,), rtol=1e-12, atol=1e-13, events=ev, dense_output=True,
                        method="DOP853")
        stretches.append((t, float(sol.t[-1]), mode, sol.sol))
        if sol.status != 1:
            break
        t, y = float(sol.t_events[0][0]), sol.y_events[0][0].copy()
        if mode != 0:
            y[3] = 0.0
        d = drive(*y[:3])
        if mode != 0 and abs(d) <= fs:
            mode = 0
            events.append((t, "stick"))
        else:
            mode = 1 if d > 0 else -1
            events.append((t, "slip"))
    return events, stretches


@pytest.mark.slow
def test_bead_on_a_swinging_rod_matches_the_hand_reduced_reference():
    T = 2.5
    ref_events, stretches = bead_reference(T)
    assert [k for _, k in ref_events][:6] == ["slip", "stick", "slip", "stick", "slip", "stick"]
    s = lg.build(lg.derive(bead_model()))
    t = np.linspace(0.0, T, 2501)
    y0 = [TH0, R_START * math.sin(TH0), -R_START * math.cos(TH0), 0.0, 0.0, 0.0]
    r = lg.simulate(s, t, y0=y0, rtol=1e-10, atol=1e-12)
    assert [e.kind for e in r.events] == [k for _, k in ref_events]
    np.testing.assert_allclose([e.t for e in r.events], [tt for tt, _ in ref_events], atol=1e-8)
    m, g, fk = BEAD["m"], BEAD["g"], BEAD["Fk"]
    checked = 0
    for a, b, mode, sol in stretches:
        sel = (t > a + 1e-6) & (t < b - 1e-6)
        if not sel.any():
            continue
        th, w, rr, v = sol(t[sel])
        np.testing.assert_allclose(r.q[0][sel], th, atol=1e-8)
        np.testing.assert_allclose(r["r"][sel], rr, atol=1e-8)
        drive = m * rr * w * w + m * g * np.cos(th) - BEAD["k"] * (rr - BEAD["r0"])
        np.testing.assert_allclose(r["f_slide"][sel], drive if mode == 0 else fk * mode, atol=1e-7)
        # the rod's normal force on the bead, the multiplier of 'rod': m (r th'' + 2 r' th') + m g sin(th)
        inertia = BEAD["mr"] * BEAD["lr"] ** 2 / 3
        thdd = -(2 * m * rr * v * w + (BEAD["mr"] * g * BEAD["lr"] / 2 + m * g * rr) * np.sin(th)) / (inertia + m * rr ** 2)
        np.testing.assert_allclose(r["normal"][sel], m * (rr * thdd + 2 * v * w) + m * g * np.sin(th), atol=1e-7)
        checked += int(sel.sum())
    assert checked > 2000
    assert np.max(np.abs(r.constraint_residuals["rod"])) < 1e-9
