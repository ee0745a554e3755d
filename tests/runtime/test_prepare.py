"""``runtime.simulate.prepare``: the per-model setup of a first run (sympy) done before it, once.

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
from lagrange_gen.runtime.simulate import prepare, run_cache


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
