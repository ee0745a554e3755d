"""Simple switches resolved inside the compiled integrator (``lg_sw_try``, templates/integrator_switches.c.j2).

A located event that is one relation switching, whose natural new mode is consistent on one evaluation
(a slipping contact sticks within its static limit, a stuck one slips the way its force pushes, a force
law's relation goes to its other side), is resolved in compiled code: the modes are updated there, the
integrator restarts without returning to Python, and the switch is recorded in a buffer that
``run_segments`` replays.  The result must be exactly that of resolving every switch in Python
(``eventloop.SWITCH_ROOM = 0``: the buffer has no room, every event returns): the same events (time,
element, kind, relation), the same states and element forces, the same steps.  Storms are still
detected (the replay runs the checks), and a full buffer (room for 2) still gives the same run.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen import components
from lagrange_gen.codegen.sections import module_spec
from lagrange_gen.common.errors import SimulationError
from lagrange_gen.runtime import eventloop

M, K, KS, G0, V0 = 1.0, 100.0, 1.0e5, 0.01, 0.5
VB, FS, FK = 0.1, 6.0, 4.0


def belt_model() -> lg.Model:
    """Mass on a spring on a belt at vb, dry friction with static FS > kinetic FK (as test_event_location)."""
    m = lg.Model("evl_belt")
    mass, k, vb = m.parameters(mass=M, k=K, vb=VB)
    x = m.coordinates("x")
    m.kinetic_energy = mass * x.diff(m.t) ** 2 / 2
    m.element("spring", deflection=x, stiffness=k)
    m.element("belt", deflection=x - vb * m.t, force=components.DryFriction(static=FS, kinetic=FK))
    return m


def stop_model() -> lg.Model:
    """Mass on a spring, a one-sided stop at g0 (as test_event_location)."""
    m = lg.Model("evl_stop")
    mass, k, ks, g0, kz = m.parameters(mass=M, k=K, ks=KS, g0=G0, kz=1.0e3)
    x = m.coordinates("x")
    w = m.inputs("w")
    m.kinetic_energy = mass * x.diff(m.t) ** 2 / 2
    m.element("spring", deflection=x, stiffness=k)
    m.element("stop", deflection=x - g0, force=lambda d, v: ks * sp.Max(0, d))
    m.element("gap", deflection=x, force=lambda d, v: kz * sp.Max(0, w) * d)
    return m


def stick_slip_period() -> float:
    """The belt's limit cycle: stuck for 2 (x_s - x_k) / vb, slipping harmonically about x_k = FK / k."""
    w = math.sqrt(K / M)
    xs, xk = FS / K, FK / K
    return 2 * (xs - xk) / VB + (math.pi + 2 * math.atan2(VB / w, xs - xk)) / w


class _Calls:
    """Counts the calls of a module's compiled ``integrate`` (each a return to Python)."""

    def __init__(self, mod, monkeypatch) -> None:
        self.n = 0
        orig = mod.integrate

        def counted(*a, **kw):
            self.n += 1
            return orig(*a, **kw)

        monkeypatch.setattr(mod, "integrate", counted)


def _run(system, t, room, monkeypatch, **kw):
    monkeypatch.setattr(eventloop, "SWITCH_ROOM", room)
    calls = _Calls(system.module, monkeypatch)
    r = lg.simulate(system, t, **kw)
    monkeypatch.undo()
    return r, calls.n


def _same(a, b) -> None:
    assert [(e.t, e.name, e.kind, e.relation) for e in a.events] == [(e.t, e.name, e.kind, e.relation)
                                                                      for e in b.events]
    assert np.array_equal(a.q, b.q) and np.array_equal(a.qd, b.qd)
    assert a.forces.keys() == b.forces.keys()
    for name in a.forces:
        assert np.array_equal(a.forces[name], b.forces[name]), name
    assert a.stats["nsteps"] == b.stats["nsteps"]


@pytest.mark.slow
@pytest.mark.parametrize("method", ["dopri5", "rk4", "rosenbrock", "rosw"])
def test_stick_slip_switches_resolved_in_compiled_code_equal_the_python_resolution(method, monkeypatch):
    s = lg.build(lg.derive(belt_model()))
    t = np.linspace(0.0, 3.0, 301)
    kw = dict(y0=[0.0, 0.0], method=method, dt=2e-5, rtol=1e-10, atol=1e-12)
    fast, n_fast = _run(s, t, eventloop.SWITCH_ROOM, monkeypatch, **kw)
    slow, n_slow = _run(s, t, 0, monkeypatch, **kw)
    full, n_full = _run(s, t, 2, monkeypatch, **kw)
    assert len(fast.events) >= 6
    _same(fast, slow)
    _same(full, slow)
    # every switch returned to Python before; now only the start (the contact at rest) does
    assert n_slow == len(slow.events) + 1
    assert n_fast <= 2
    assert n_fast < n_full < n_slow
    st = np.array([e.t for e in fast.events if e.kind == "stick"])
    assert np.diff(st)[1:] == pytest.approx(stick_slip_period(), rel=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("held", [False, True])
def test_force_law_switches_resolved_in_compiled_code_equal_the_python_resolution(held, monkeypatch):
    s = lg.build(lg.derive(stop_model()))
    t = np.linspace(0.0, 0.5, 201)
    kw = dict(inputs={"w": np.zeros_like(t)}, y0=[0.0, V0], rtol=1e-10, atol=1e-12)
    if held:  # a zero-order hold: every step ends at a knot, its stages on one input segment
        kw.update(intersample="zoh", method="rk4", dt=2e-5)
    fast, n_fast = _run(s, t, eventloop.SWITCH_ROOM, monkeypatch, **kw)
    slow, _ = _run(s, t, 0, monkeypatch, **kw)
    assert [e.kind for e in fast.events[:4]] == ["close", "open", "close", "open"]
    _same(fast, slow)
    assert n_fast == 1


def test_stuck_block_factors_are_kept_only_for_constant_rows():
    belt = module_spec(lg.derive(belt_model()), cse=True, jacobian=False, key="k")[0]
    assert belt.contacts.cache
    # a contact whose rate row depends on the state (a pendulum's arc): no kept factors
    m = lg.Model("sw_arc")
    mass, k, ell = m.parameters(mass=M, k=K, ell=0.5)
    th = m.coordinates("th")
    m.kinetic_energy = mass * (ell * th.diff(m.t)) ** 2 / 2
    m.element("spring", deflection=th, stiffness=k)
    m.element("pad", deflection=ell * sp.sin(th), force=components.DryFriction(static=FS, kinetic=FK))
    arc = module_spec(lg.derive(m), cse=True, jacobian=False, key="k")[0]
    assert arc.nc == 1 and not arc.contacts.cache


@pytest.mark.slow
def test_a_storm_of_compiled_switches_is_reported_as_from_python(monkeypatch):
    # F sign(v) chatters from rest: its relation's switches are simple ones, resolved in compiled code
    # up to the buffer's room; the replay's storm check reports the same switch, time and count
    m = lg.Model("ev_chatter")
    mass, k, vb = m.parameters(mass=1.0, k=100.0, vb=0.1)
    x = m.coordinates("x")
    m.kinetic_energy = mass * x.diff(m.t) ** 2 / 2
    m.element("spring", deflection=x, stiffness=k)
    m.element("belt", deflection=x - vb * m.t, force=lambda d, v: 4.0 * sp.sign(v))
    s = lg.build(lg.derive(m))
    msgs = []
    for room in (eventloop.SWITCH_ROOM, 0):
        monkeypatch.setattr(eventloop, "SWITCH_ROOM", room)
        with pytest.raises(SimulationError, match=r"event storm.*'belt'.*t = 0\.0") as err:
            lg.simulate(s, np.linspace(0.0, 1.0, 11), y0=[0.0, 0.0])
        msgs.append(str(err.value))
    assert msgs[0] == msgs[1]


@pytest.mark.slow
def test_contact_columns_are_formed_once_and_follow_the_other_parameters():
    """``ContactSpec.keep``: every contact's column ``M^-1 G^T`` is formed once for the parameters other than
    the modes and stick flags (a switch only gathers and factors); a new mass re-forms them.  Stuck on the
    belt at x, the force is the spring's, k x, whatever the mass; columns of the old mass would scale it."""
    eom = lg.derive(belt_model())
    belt = module_spec(eom, cse=True, jacobian=False, key="k")[0]
    assert belt.contacts.keep
    flags = [int(f) for f in belt.contacts.pmove.split(",")]
    moving = {p for p, f in zip(eom.params, flags) if f}
    assert {c.stick for c in eom.contacts} <= moving and {r.mode for r in eom.events} <= moving
    assert not moving & set(eom.params[:3])  # mass, k, vb
    s = lg.build(eom)
    ist = list(eom.params).index(eom.contacts[0].stick)
    x = np.array([0.03, VB])  # at rest on the belt
    none = np.zeros(0)
    forces = []
    for mass in (M, 3.0 * M, M, 0.5 * M):
        p = s.param_vector({"mass": mass})
        p[ist] = 1.0
        forces.append(float(np.asarray(s.module.contact_forces(0.0, x, p, none, none, none))[0]))
    assert np.abs(np.abs(forces) - K * 0.03) == pytest.approx(0.0, abs=1e-12)
