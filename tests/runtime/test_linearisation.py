"""lagrange_gen.runtime.linear: the first-order state matrix, the static equilibrium and the linearisation."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen.runtime.evaluators import CompiledEvaluator, NumpyEvaluator
from lagrange_gen.runtime.linear import first_order_matrix, linear_matrices, linearize, state_space, static_equilibrium


@pytest.mark.parametrize("key", ["oscillator", "quarter_car", "chain", "half_dof"])
def test_first_order_matrix_is_the_compiled_jacobian_at_rest(key, systems, eoms):
    s, eom = systems(key), eoms(key)
    p = s.defaults
    M, C, K = linear_matrices(eom, p)
    A = first_order_matrix(M, C, K, s.half_index)
    z = np.zeros(len(s.inputs))
    J = s.module.jacobian(0.0, np.zeros(s.nx), p, z, z, z)
    assert A.shape == J.shape
    assert np.abs(A - J).max() <= 1e-9 * max(1.0, np.abs(J).max())


def test_first_order_matrix_refuses_inertia_on_a_half_dof():
    M = np.diag([1.0, 1.0])
    with pytest.raises(lg.SimulationError, match="half DOF carries inertia"):
        first_order_matrix(M, np.eye(2), np.eye(2), [1])
    with pytest.raises(lg.SimulationError, match="C_hh is singular"):
        first_order_matrix(np.diag([1.0, 0.0]), np.diag([1.0, 0.0]), np.eye(2), [1])


@pytest.mark.parametrize("key", ["quarter_car", "half_dof"])
def test_state_space_agrees_between_evaluators(key, systems, eoms):
    s = systems(key)
    ce, ne = CompiledEvaluator(s), NumpyEvaluator(eoms(key))
    rng = np.random.default_rng(2)
    x = 0.01 * rng.standard_normal(s.nx)
    w = 0.01 * rng.standard_normal(len(s.inputs))
    a, b = state_space(ce, s.defaults, x, w), state_space(ne, s.defaults, x, w)
    for k in ("A", "B0", "B1", "B2", "b0"):
        assert np.allclose(a[k], b[k], rtol=1e-6, atol=1e-6 * max(1.0, np.abs(a[k]).max())), k


def test_static_equilibrium_same_on_both_evaluators(systems, eoms):
    s = systems("half_dof")
    qc = static_equilibrium(CompiledEvaluator(s), s.defaults, np.array([0.01]))
    qn = static_equilibrium(NumpyEvaluator(eoms("half_dof")), s.defaults, np.array([0.01]))
    assert np.allclose(qc, qn, atol=1e-9)
    assert np.allclose(qc, 0.01, atol=1e-9)  # both coordinates follow the base at rest


def hanging_offset_pendulum() -> lg.Model:
    """A pendulum whose rest angle is th0 = 0.4 (q = 0 is not an equilibrium)."""
    m = lg.Model("lg_offset_pendulum")
    t = m.t
    mass, L, g, th0, c = m.parameters(mass=2.0, L=0.5, g=9.81, th0=0.4, c=0.3)
    th = m.coordinates("th")
    m.kinetic_energy = mass * L ** 2 * th.diff(t) ** 2 / 2
    m.potential_energy = -mass * g * L * sp.cos(th - th0)
    m.dissipation = c * th.diff(t) ** 2 / 2
    return m


def test_linearize_about_the_static_equilibrium():
    eom = lg.derive(hanging_offset_pendulum())
    lin = lg.linearize(eom)
    assert lin.states == ("th", "th_dot")
    assert lin.q0 == pytest.approx([0.4], abs=1e-8)
    # about th0: th'' = -(g/L) (th - th0) - c/(m L^2) th'  (eom.K at q = 0 would give cos(0.4) g/L)
    expect = np.array([[0.0, 1.0], [-9.81 / 0.5, -0.3 / (2.0 * 0.25)]])
    assert np.allclose(lin.A, expect, rtol=1e-6, atol=1e-6)
    lin2 = lg.linearize(eom, params={"L": 1.0})
    assert lin2.A[1, 0] == pytest.approx(-9.81, rel=1e-6)


def test_linearize_at_rest_uses_the_exact_matrices(eoms, systems):
    eom = eoms("half_dof")
    lin = linearize(eom)
    s = systems("half_dof")
    z = np.zeros(len(s.inputs))
    assert lin.states == tuple(s.state_names)
    J = s.module.jacobian(0.0, np.zeros(s.nx), s.defaults, z, z, z)
    assert np.abs(lin.A - J).max() <= 1e-9 * np.abs(J).max()


def test_freight_first_order_matrix_is_the_shared_one():
    """examples/freight_run.py builds its state matrix through lagrange_gen.runtime.linear (one copy)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "freight_run.py"
    spec = importlib.util.spec_from_file_location("freight_run_for_linear", path)
    fr = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fr)
    M, C, K = (np.array(a) for a in ([[1.0, 0.0], [0.0, 0.0]], [[0.5, 0.0], [0.0, 2.0]], [[3.0, -1.0], [-1.0, 1.0]]))

    class _Eom:
        n = 2
        half_dof = ("h",)
        q = ("f", "h")
        params = ()

        def index(self, c):
            return self.q.index(c)

    fr.linear_matrices = lambda eom, params=None: (M, C, K)
    assert np.array_equal(fr.first_order_matrix(_Eom()), first_order_matrix(M, C, K, [1]))
