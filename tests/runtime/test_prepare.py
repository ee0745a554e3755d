"""``runtime.prepare.prepare``: the per-model setup of a first run (sympy) done before it, once; and
``post_t`` with the parameter sets of a run's stretches in one call (the outputs of an event-driven run).

After ``prepare(system)`` a run does no sympy work of its own (the parameter rules, the constraint
domain watch, the explicit-time flag and the friction contacts' lambdified rate rows are kept per
EOM), and its result is that of a run without it.
"""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen import components
from lagrange_gen.common.errors import SimulationError
from lagrange_gen.definition.params import rules_of
from lagrange_gen.runtime import eventloop
from lagrange_gen.runtime.prepare import prepare
from lagrange_gen.runtime.simulate import run_cache


def belt_model() -> lg.Model:
    """Mass on a spring on a belt (dry friction, static above kinetic): a stick-slip limit cycle."""
    m = lg.Model("prep_belt")
    mass, k, vb = m.parameters(mass=1.0, k=100.0, vb=0.1)
    x = m.coordinates("x")
    m.kinetic_energy = mass * x.diff(m.t) ** 2 / 2
    m.element("spring", deflection=x, stiffness=k)
    m.element("belt", deflection=x - vb * m.t, force=components.DryFriction(static=6.0, kinetic=4.0))
    return m


@pytest.fixture(scope="module")
def belt():
    return lg.build(lg.derive(belt_model()))


def test_prepare_keeps_the_first_run_setup(belt, monkeypatch):
    t = np.linspace(0.0, 2.0, 201)
    ref = lg.simulate(belt, t, params={"k": 100.0}, rtol=1e-8, atol=1e-10)   # does the setup itself
    eom = lg.derive(belt_model())   # a fresh EOM: nothing kept yet
    system = lg.build(eom)
    assert "parameter_rules" not in eom._cache and id(eom) not in eventloop._RATE_ROWS
    took = prepare(system)
    assert took > 0.0
    assert "parameter_rules" in eom._cache and rules_of(eom) is eom._cache["parameter_rules"]
    assert run_cache(system).explicit_time is True   # the belt's deflection x - vb t holds t itself
    assert id(eom) in eventloop._RATE_ROWS

    def no_sympy(*a, **kw):
        raise AssertionError("sympy work inside a prepared run")

    monkeypatch.setattr(sp, "lambdify", no_sympy)
    monkeypatch.setattr(sp, "Poly", no_sympy)
    res = lg.simulate(system, t, params={"k": 100.0}, rtol=1e-8, atol=1e-10)
    monkeypatch.undo()
    assert len(res.events) == len(ref.events) > 4
    assert [(e.name, e.kind) for e in res.events] == [(e.name, e.kind) for e in ref.events]
    np.testing.assert_allclose([e.t for e in res.events], [e.t for e in ref.events], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.x, ref.x, rtol=0, atol=1e-12)
    assert prepare(system) < took   # done once


def test_prepare_takes_a_system():
    with pytest.raises(SimulationError, match="prepare\\(\\) takes the System"):
        prepare("freight")


def test_prepare_builds_the_constraint_domain_watch():
    """A model with an explicit constraint (sqrt): its domain conditions are lambdified by prepare, not by
    the run; the run still stops at the singular configuration."""
    from lagrange_gen.derivation import constraints

    m = lg.Model("prep_sqrt_pendulum")
    mass, L, g = m.parameters(mass=1.0, L=1.0, g=9.81)
    q1, q2 = m.coordinates("q1 q2")
    m.constrain(q1, sp.sqrt(L ** 2 - q2 ** 2))
    m.kinetic_energy = mass * (q1.diff(m.t) ** 2 + q2.diff(m.t) ** 2) / 2
    m.potential_energy = -mass * g * q1
    eom = lg.derive(m)
    system = lg.build(eom)
    assert id(eom) not in constraints._WATCHES
    prepare(system)
    assert id(eom) in constraints._WATCHES and constraints._WATCHES[id(eom)][1].conditions
    t = np.linspace(0.0, 3.0, 3001)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sp, "lambdify", lambda *a, **k: (_ for _ in ()).throw(AssertionError("lambdify in the run")))
        with pytest.raises(SimulationError, match=r"constraint on 'q1' at t = "):
            lg.simulate(system, t, y0=[0.0, 6.0])


def test_post_t_takes_the_stretches_of_a_run_in_one_call(belt):
    """``post_t(..., P, starts)``: the times from starts[k] evaluated with P[k], as separate calls per stretch
    would (what an event-driven run's outputs use); bad starts are refused."""
    from lagrange_gen.runtime.simulate import _splines, _input_samples, run_modes

    mod = belt.module
    t = np.linspace(0.0, 2.0, 201)
    res = lg.simulate(belt, t, rtol=1e-8, atol=1e-10)
    tb, cf = _splines(belt, t, None, _input_samples(belt, t, None), 0.0, run_modes(belt, None))
    p0 = belt.param_vector()
    P = np.array([p0, p0, p0])
    P[1, mod.PARAM_INDEX["k"]] = 150.0
    P[2, mod.PARAM_INDEX["vb"]] = 0.3
    starts = [0, 70, 71]
    xT = np.ascontiguousarray(res.x)
    nxd, ny = belt.nx, len(belt.outputs) + len(belt.elements)
    XD, Y = np.empty((nxd, t.size)), np.empty((ny, t.size))
    assert mod.post_t(t, xT, p0, tb, cf, XD, Y, P, np.array(starts, dtype=float)) == (0, -1)
    for k, (a, b) in enumerate(zip(starts, starts[1:] + [t.size])):
        xd, yy = np.empty((nxd, b - a)), np.empty((ny, b - a))
        assert mod.post_t(np.ascontiguousarray(t[a:b]), np.ascontiguousarray(xT[:, a:b]), P[k], tb, cf, xd, yy)[0] == 0
        np.testing.assert_array_equal(XD[:, a:b], xd)
        np.testing.assert_array_equal(Y[:, a:b], yy)
    XD0, Y0 = np.empty((nxd, t.size)), np.empty((ny, t.size))
    assert mod.post_t(t, xT, p0, tb, cf, XD0, Y0) == (0, -1)   # one set: p
    np.testing.assert_array_equal(Y0[:, :70], Y[:, :70])
    assert not np.array_equal(Y0[:, 70:], Y[:, 70:])   # the spring force with k = 150, the belt's slip with vb = 0.3
    for bad in ([1, 70], [0, 70, 70], [0, t.size]):
        with pytest.raises(ValueError, match="starts must begin at 0"):
            mod.post_t(t, xT, p0, tb, cf, XD, Y, P[:len(bad)], np.array(bad, dtype=float))


def test_prepare_can_freeze_the_loaded_heap(belt):
    """``freeze_heap=True``: the objects alive (the model's sympy heap) moved out of the collector's
    generations (gc.freeze), so that a run's allocations cannot trigger a full collection through them."""
    import gc

    gc.unfreeze()
    assert gc.get_freeze_count() == 0
    try:
        prepare(belt)
        assert gc.get_freeze_count() == 0   # not by default: process-wide
        prepare(belt, freeze_heap=True)
        assert gc.get_freeze_count() > 1000
        res = lg.simulate(belt, np.linspace(0.0, 2.0, 201), rtol=1e-8, atol=1e-10)
        assert len(res.events) > 4
    finally:
        gc.unfreeze()
