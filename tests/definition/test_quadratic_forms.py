"""Model.quadratic_potential / quadratic_dissipation: constant matrix forms give exactly the equations of
the same energy written in sympy (forcing, M, C, K, simulated response), refuse bad input, and let the
track supports hand their pads over without sympy energy terms."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse
import sympy as sp

import lagrange_gen as lg
from lagrange_gen import components
from lagrange_gen.common.errors import ModelError
from lagrange_gen.runtime.linear import linear_matrices
from lagrange_gen.definition.quadratic import _canonical_sum, _term
from lagrange_gen.runtime.reference import ReferenceSystem
from lagrange_gen.track import DiscreteSupports, EulerBernoulliRail, MovingContact, uniform_positions

C_CHAIN = np.array([[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])


def _chain(form: str) -> lg.Model:
    """Three masses in a chain to the ground; springs by a parameter matrix, dampers by c * C_CHAIN.

    ``form``: "energy" (sympy V and D), "matrix" (sympy K, numpy C with factor c) or "sparse"
    (scipy.sparse C, K split into a numeric part with a factor and a parameter part).
    """
    m = lg.Model(f"qf_chain_{form}")
    x = m.coordinates("x1 x2 x3")
    t = m.t
    k1, k2, k3, c, ms = m.parameters(k1=1000.0, k2=2000.0, k3=1500.0, c=3.0, m=2.0)
    u = m.input("u")
    m.kinetic_energy = ms / 2 * sum(xi.diff(t) ** 2 for xi in x)
    K = sp.Matrix([[k1 + k2, -k2, 0], [-k2, k2 + k3, -k3], [0, -k3, k3]])
    q = sp.Matrix(x)
    v = q.diff(t)
    if form == "energy":
        m.potential_energy = (q.T * K * q)[0] / 2
        m.dissipation = c * (v.T * sp.Matrix(C_CHAIN) * v)[0] / 2
    elif form == "matrix":
        m.quadratic_potential(K, x)
        m.quadratic_dissipation(C_CHAIN, x, factor=c)
    else:
        m.quadratic_potential(sp.Matrix([[k1, 0], [0, 0]]), [x[0], x[2]])
        m.quadratic_potential(np.array([[1, -1], [-1, 1]]), ["x1", "x2"], factor=k2)
        m.quadratic_potential([[1.0, -1.0], [-1.0, 1.0]], x[1:], factor=k3)
        m.quadratic_dissipation(scipy.sparse.csr_matrix(C_CHAIN), x, factor=c)
    m.load("drive", along=x[2], force=50.0 * u)
    m.output("y3", x[2])
    return m


@pytest.fixture(scope="module")
def chains():
    return {f: lg.derive(_chain(f)) for f in ("energy", "matrix", "sparse")}


@pytest.mark.parametrize("form", ["matrix", "sparse"])
def test_matrix_forms_give_the_energy_forms_equations(chains, form):
    e, f = chains["energy"], chains[form]
    assert [c.func.__name__ for c in f.q] == [c.func.__name__ for c in e.q]
    assert (f.forcing - e.forcing).applyfunc(sp.expand) == sp.zeros(3, 1)
    assert f.mass == e.mass
    for a, b in ((f.M, e.M), (f.C, e.C), (f.K, e.K), (f.Q, e.Q)):
        assert (a - b).applyfunc(sp.expand) == sp.zeros(*b.shape)
    k1, k2, k3, c = sp.symbols("k1 k2 k3 c")
    assert sp.expand(f.K[1, 1] - (k2 + k3)) == 0 and sp.expand(f.K[0, 2]) == 0 and sp.expand(f.C[2, 1] + c) == 0
    for a, b in zip(linear_matrices(f), linear_matrices(e)):
        np.testing.assert_array_equal(a, b)


@pytest.mark.slow
def test_matrix_form_simulates_as_the_energy_form(chains):
    t = np.linspace(0.0, 0.5, 501)
    u = np.sin(40.0 * t)
    res = {}
    for form in ("energy", "matrix"):
        s = lg.build(chains[form], jacobian=True)
        res[form] = lg.simulate(s, t, inputs={"u": u}, rtol=1e-10, atol=1e-12)
    a, b = res["matrix"].outputs["y3"], res["energy"].outputs["y3"]
    assert np.abs(b).max() > 1e-3  # it moves
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * np.abs(b).max())
    # the closed form of the damped chain: the same eigenvalues as M^-1 K, M^-1 C
    Mm, Cm, Km = linear_matrices(chains["matrix"])
    assert np.allclose(Km, np.array([[3000.0, -2000, 0], [-2000, 3500, -1500], [0, -1500, 1500]]))
    assert np.allclose(Cm, 3.0 * C_CHAIN) and np.allclose(Mm, 2.0 * np.eye(3))


def test_canonical_sum_is_sympys_add():
    xs = sp.symbols("_q_a0:40") + sp.symbols("_u_b0:40")
    rng = np.random.default_rng(3)
    for trial in range(20):
        idx = rng.permutation(len(xs))[: rng.integers(2, len(xs))]
        vals = rng.normal(size=idx.size) * 10.0 ** rng.integers(-9, 9, size=idx.size)
        if trial % 2:
            vals = np.round(vals) + 0.5
        terms = [_term(sp.Float(float(v)), xs[i]) for v, i in zip(vals, idx)]
        a, b = _canonical_sum(terms), sp.Add(*terms)
        assert a == b and a.args == b.args and hash(a) == hash(b)
    mixed = [_term(sp.Integer(3), xs[0]), xs[1], _term(sp.Float(2.5), xs[2])]
    assert _canonical_sum(mixed) == sp.Add(*mixed)


def _track(pad_matrix: bool, layers: int = 2, gravity: bool = False, name: str = "") -> tuple:
    m = lg.Model(f"qf_track_{int(pad_matrix)}_{layers}{name}")
    L, N = 6.0, 8
    rail = EulerBernoulliRail(length=L, n_modes=N, EI=6.4e6, mass=60.0, damping=40.0).add_to(m)
    extra = {} if layers == 1 else dict(sleeper_mass=125.0, k_ballast=1.8e8, c_ballast=6.0e4)
    if layers == 3:
        extra.update(ballast_mass=400.0, k_subgrade=6.5e7, c_subgrade=3e4)
    sup = DiscreteSupports(uniform_positions(L, 0.6), k_pad=1.2e8, c_pad=5.0e4, gravity=gravity, pad_matrix=pad_matrix,
                           **extra).add_to(m, rail)
    zw = m.coordinate("z_w")
    m.kinetic_energy += 900.0 / 2 * zw.diff(m.t) ** 2
    MovingContact("c1", rail, wheel=zw, x0=2.0, speed=m.parameter("V", 30.0), law=components.Hertz(C_H=8.7e10)).add_to(m)
    m.load("W", along=zw, force=8.0e4)
    sup.output_pad_force(m, "F_pad3", 3)
    return m, rail, sup


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:q = q. = 0 is not an equilibrium")  # a gravity-loaded track: expected
@pytest.mark.parametrize("layers", [1, 2, 3])
def test_track_pad_matrix_matches_the_supports_energy_form(layers):
    (m1, _, sup), (m0, _, _) = _track(True, layers), _track(False, layers)
    assert len(m1.quadratic_forms) == 2 and not m0.quadratic_forms
    assert sp.Add.make_args(m1.potential_energy).__len__() < sp.Add.make_args(m0.potential_energy).__len__()
    e1, e0 = lg.derive(m1), lg.derive(m0)
    assert [c.func.__name__ for c in e1.q] == [c.func.__name__ for c in e0.q]
    for a, b in zip(linear_matrices(e1), linear_matrices(e0)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())
    r1, r0 = ReferenceSystem(e1), ReferenceSystem(e0)
    rng = np.random.default_rng(7)
    z = np.zeros(0)
    p = np.array(e1.parameter_vector())
    for _ in range(3):
        x = rng.normal(size=2 * e1.n) * 1e-5
        x[[c.func.__name__ for c in e1.q].index("z_w")] = 2e-4  # in contact
        tt = 0.05 * rng.random()
        a, b = r1.rhs(tt, x, p, z, z, z), r0.rhs(tt, x, p, z, z, z)
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12 * np.abs(b).max())
    # the pad form's matrix: [[G, -Phi^T], [-Phi, I]] times k_pad
    coords, A = sup.pad_matrix(sup.rail)
    assert np.allclose(A, A.T) and len(coords) == A.shape[0]
    if layers > 1:
        n = len(sup.sleepers)
        np.testing.assert_array_equal(A[-n:, -n:], np.eye(n))


@pytest.mark.slow
def test_track_pad_matrix_simulates_as_the_energy_form():
    """A compiled 0.05 s run of the wheel on the sleeper track: matrix and energy pads give the same contact force."""
    t = np.linspace(0.0, 0.05, 201)
    res = []
    for pm in (True, False):
        m, _, _ = _track(pm, 2, gravity=True, name="_sim")
        s = lg.build(lg.derive(m), jacobian=False)
        from lagrange_gen.runtime.simulate import static_equilibrium

        guess = np.zeros(s.n)
        guess[list(s.coordinates).index("z_w")] = 1e-3
        q0 = static_equilibrium(s, q0=guess)
        res.append(lg.simulate(s, t, y0=np.concatenate([q0, np.zeros(s.nf)]), rtol=1e-9, atol=1e-12))
    a, b = res[0].outputs["F_c1"], res[1].outputs["F_c1"]
    assert np.abs(b).max() > 1e4
    np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-6 * np.abs(b).max())
    np.testing.assert_allclose(res[0].outputs["F_pad3"], res[1].outputs["F_pad3"], rtol=1e-6,
                               atol=1e-6 * np.abs(res[1].outputs["F_pad3"]).max())


def test_pad_matrix_is_a_coupling_block():
    """The forms reach the code generator as linear coupling blocks (one per parameter factor k_pad, c_pad)."""
    from lagrange_gen.codegen import blocks as B
    from lagrange_gen.codegen import generate

    m, _, _ = _track(True, 2, name="_blk")
    old = B.BLOCK_MIN_NNZ
    try:
        B.BLOCK_MIN_NNZ = 50
        eom = lg.derive(m)
        g = generate(eom, jacobian=False)
    finally:
        B.BLOCK_MIN_NNZ = old
    names = [p.name for p in eom.params]
    factors = {str(b["factor"]) for b in g.info["linear_blocks"]}
    assert factors == {f"c->p[{names.index('s_kp')}]", f"c->p[{names.index('s_cp')}]"}
    n_s = len(uniform_positions(6.0, 0.6))
    # each block holds the modal-sleeper couplings of both signs: at least 2 N n_s non-zeros
    assert all(b["nnz"] >= 2 * 8 * n_s for b in g.info["linear_blocks"])


# ------------------------------------------------------------------ bad input
def _base():
    m = lg.Model("qf_bad")
    x = m.coordinates("a b")
    k = m.parameter("k", 10.0)
    w = m.input("w")
    return m, x, k, w


@pytest.mark.parametrize("call, match", [
    (lambda m, x, k, w: m.quadratic_potential([[1.0, 2.0], [0.5, 1.0]], x), r"quadratic_potential\(\.\.\.\) #1: the matrix is not symmetric: entry \(0, 1\)"),
    (lambda m, x, k, w: m.quadratic_potential(sp.Matrix([[k, k], [2 * k, k]]), x), r"not symmetric"),
    (lambda m, x, k, w: m.quadratic_dissipation(np.eye(3), x), r"quadratic_dissipation\(\.\.\.\) #1: the matrix is 3 x 3 but 2 coordinates"),
    (lambda m, x, k, w: m.quadratic_potential(np.ones((2, 3)), x), r"must be square"),
    (lambda m, x, k, w: m.quadratic_potential(np.ones(2), x), r"must be square"),
    (lambda m, x, k, w: m.quadratic_potential(np.eye(2), [x[0], sp.Function("zz")(m.t)]), r"'?zz\(t\)'? is not a declared coordinate"),
    (lambda m, x, k, w: m.quadratic_potential(np.eye(2), ["a", "nope"]), r"'nope' is not a declared coordinate"),
    (lambda m, x, k, w: m.quadratic_potential(np.eye(2), [x[0], x[0]]), r"coordinate 'a' is given twice"),
    (lambda m, x, k, w: m.quadratic_potential(np.eye(2), "a b"), r"coordinates must be a sequence"),
    (lambda m, x, k, w: m.quadratic_potential(np.eye(2), [x[0], x[1].diff(m.t)]), r"is not a declared coordinate"),
    (lambda m, x, k, w: m.quadratic_potential(sp.Matrix([[k * m.t, 0], [0, k]]), x), r"entry \(0, 0\) = k\*t depends on coordinates, inputs or t"),
    (lambda m, x, k, w: m.quadratic_potential(sp.Matrix([[k, x[0]], [x[0], k]]), x), r"entry \(0, 1\) = a\(t\) depends on"),
    (lambda m, x, k, w: m.quadratic_dissipation(np.eye(2), x, factor=k * w), r"factor = k\*w\(t\) depends on"),
    (lambda m, x, k, w: m.quadratic_potential(sp.Matrix([[sp.Symbol("kk"), 0], [0, 1]]), x), r"entry \(0, 0\) uses 'kk'"),
    (lambda m, x, k, w: m.quadratic_potential(np.array([[np.nan, 0], [0, 1]]), x), r"entry \(0, 0\) is nan"),
    (lambda m, x, k, w: m.quadratic_potential(np.array([[1j, 0], [0, 1]]), x), r"complex"),
    (lambda m, x, k, w: m.quadratic_potential(np.array([["a", "b"], ["c", "d"]]), x), r"numbers or parameter expressions"),
    (lambda m, x, k, w: m.quadratic_potential(np.eye(2, dtype=bool), x), r"numbers or parameter expressions"),
    (lambda m, x, k, w: m.quadratic_potential(np.array([[1.0, 0.0], [1e-3, 1.0]]), x), r"entry \(0, 1\) = 0 but \(1, 0\) = 0.001"),
])
def test_bad_input_is_refused_naming_the_call(call, match):
    m, x, k, w = _base()
    with pytest.raises(ModelError, match=match):
        call(m, x, k, w)
    assert not m.quadratic_forms


def test_rounding_asymmetry_is_accepted_and_symmetrised():
    m, x, k, w = _base()
    f = m.quadratic_potential(np.array([[2.0, 1.0 + 1e-14], [1.0, 3.0]]), x, factor=k)
    assert f.rows[0][1][1] == f.rows[1][0][1] and isinstance(f.rows[0][1][1], float)
    assert f.matrix() == sp.Matrix([[2.0 * k, f.rows[0][1][1] * k], [f.rows[0][1][1] * k, 3.0 * k]])


def test_form_on_a_constrained_coordinate_is_refused_at_derivation():
    m, x, k, w = _base()
    m.kinetic_energy = (x[0].diff(m.t) ** 2 + x[1].diff(m.t) ** 2) / 2
    m.constrain(x[1], 2 * x[0])
    m.quadratic_potential(np.eye(2), x, factor=k)
    with pytest.raises(ModelError, match=r"quadratic_potential\(\.\.\.\) #1 acts on coordinate 'b', which the constraint b = 2\*a"):
        lg.derive(m)


def test_form_on_a_massless_coordinate_makes_a_half_dof():
    """A damper given as a matrix on a coordinate without inertia: the same half DOF as with the energy form."""
    eoms = []
    for matrix in (True, False):
        m = lg.Model(f"qf_half_{int(matrix)}")
        x, y = m.coordinates("x y")
        k, c, ms = m.parameters(k=100.0, c=5.0, m=1.0)
        m.kinetic_energy = ms * x.diff(m.t) ** 2 / 2
        m.potential_energy = k * (x - y) ** 2 / 2
        if matrix:
            m.quadratic_dissipation([[1]], [y], factor=c)
        else:
            m.dissipation = c * y.diff(m.t) ** 2 / 2
        eoms.append(lg.derive(m))
    a, b = eoms
    assert [q.func.__name__ for q in a.half_dof] == ["y"] == [q.func.__name__ for q in b.half_dof]
    assert (a.forcing - b.forcing).applyfunc(sp.expand) == sp.zeros(2, 1)
