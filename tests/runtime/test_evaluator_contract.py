"""The Evaluator protocol: a contract test over every evaluator of lagrange_gen.runtime.evaluators.

Adding an evaluator is one module in lagrange_gen/runtime/evaluators/ defining ``EVALUATOR`` (a class
with ``from_eom(eom)``): it is then found by ``available()`` and checked here against the numpy
evaluator on every model below, with no change to this file.
"""
from __future__ import annotations

import numpy as np
import pytest

from lagrange_gen.runtime.evaluators import Evaluator, NumpyEvaluator, available

KINDS = sorted(available())
MODELS = ["oscillator", "quarter_car", "double_pendulum", "half_dof"]


def test_both_evaluators_are_found():
    assert {"compiled", "numpy_eval"} <= set(KINDS)


def _make(kind, key, systems, eoms):
    systems(key)  # built once per session: the compiled evaluator's from_eom is then a cache hit
    return available()[kind].from_eom(eoms(key))


def _points(ev, rng, k=3):
    nw = len(ev.inputs)
    for _ in range(k):
        yield (float(rng.uniform(0, 2)), 0.05 * rng.standard_normal(ev.nx), 0.01 * rng.standard_normal(nw),
               0.1 * rng.standard_normal(nw), rng.standard_normal(nw))


@pytest.mark.slow
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("key", MODELS)
def test_evaluator_contract(kind, key, systems, eoms):
    ev = _make(kind, key, systems, eoms)
    ref = NumpyEvaluator(eoms(key))
    assert isinstance(ev, Evaluator)
    for name in ("coordinates", "half_dof", "params", "inputs", "outputs", "elements", "state_names",
                 "full_index", "half_index"):
        assert tuple(getattr(ev, name)) == tuple(getattr(ref, name)), name
    assert (ev.n, ev.nx) == (ref.n, ref.nx)
    np.testing.assert_allclose(ev.defaults, ref.defaults)
    p = ev.param_vector({ev.params[0]: 1.1 * ev.defaults[0]})
    np.testing.assert_allclose(p, ref.param_vector({ev.params[0]: 1.1 * ev.defaults[0]}))
    rng = np.random.default_rng(11)
    for t, x, w, wd, wdd in _points(ev, rng):
        xd = ev.rhs(t, x, p, w, wd, wdd)
        np.testing.assert_allclose(xd, ref.rhs(t, x, p, w, wd, wdd), rtol=1e-9, atol=1e-9)
        u, a = ev.accelerations(t, x, p, w, wd, wdd)
        ur, ar = ref.accelerations(t, x, p, w, wd, wdd)
        np.testing.assert_allclose(u, ur, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(a, ar, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(ev.output_values(t, x, p, w, wd, wdd), ref.output_values(t, x, p, w, wd, wdd),
                                   rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(ev.element_forces(t, x, p, w, wd, wdd), ref.element_forces(t, x, p, w, wd, wdd),
                                   rtol=1e-9, atol=1e-9)
        J = ev.jacobian(t, x, p, w, wd, wdd)
        Jr = ref.jacobian(t, x, p, w, wd, wdd)
        assert J.shape == (ev.nx, ev.nx)
        assert np.abs(J - Jr).max() <= 1e-5 * max(1.0, np.abs(Jr).max())


def test_numpy_evaluator_batches_states_and_parameter_sets(eoms):
    ev = NumpyEvaluator(eoms("quarter_car"))
    rng = np.random.default_rng(5)
    B = 4
    X = 0.01 * rng.standard_normal((ev.nx, B))
    P = ev.defaults[:, None] * (1 + 0.1 * rng.random((len(ev.params), B)))
    w = np.full(1, 0.003)
    z = np.zeros(1)
    u, a = ev.rates(0.2, X, w, z, z, P)
    for b in range(B):
        np.testing.assert_allclose(np.concatenate([u[:, b], a[:, b]]), ev.rhs(0.2, X[:, b], P[:, b], w, z, z))


# ------------------------------------------------------------------ one input check, one builder
def test_one_input_check_for_compiled_and_reference(systems, eoms):
    import lagrange_gen as lg
    from lagrange_gen.runtime.reference import ReferenceSystem

    s, eom = systems("oscillator"), eoms("oscillator")
    t = np.linspace(0.0, 1.0, 11)
    for bad in ({}, {"w": np.zeros(11), "v": np.zeros(11)}, {"w": np.zeros(5)}, {"w": np.full(11, np.nan)}):
        with pytest.raises(lg.SimulationError) as a:
            lg.simulate(s, t, inputs=bad)
        with pytest.raises(lg.SimulationError) as b:
            ReferenceSystem(eom).simulate(t, inputs=bad)
        assert str(a.value) == str(b.value)


def test_one_parameter_vector_builder(systems, eoms):
    import lagrange_gen as lg

    s, eom = systems("quarter_car"), eoms("quarter_car")
    np.testing.assert_array_equal(s.param_vector({"ks": 3e4}), eom.parameter_vector({"ks": 3e4}))
    ks = next(p for p in eom.params if p.name == "ks")
    np.testing.assert_array_equal(s.param_vector({ks: 3e4}), eom.parameter_vector({ks: 3e4}))
    for bad in ({"kx": 1.0}, {"ks": float("nan")}, {"ks": "stiff"}, [1.0, 2.0]):
        with pytest.raises(lg.ModelError) as a:
            s.param_vector(bad)
        with pytest.raises(lg.ModelError) as b:
            eom.parameter_vector(bad)
        assert str(a.value) == str(b.value)
