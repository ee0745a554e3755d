"""Linear coupling blocks of the code generator (lagrange_gen.codegen.blocks): found where they are,
absent where they are not, and the compiled right-hand side and Jacobian unchanged in value."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen import components
from lagrange_gen.codegen import blocks as B
from lagrange_gen.codegen import generate
from lagrange_gen.runtime.reference import ReferenceSystem
from lagrange_gen.track import DiscreteSupports, EulerBernoulliRail, MovingContact, uniform_positions

N_MODES, LENGTH = 16, 12.0


def _sleeper_track(name: str = "blk_sleeper_track") -> lg.Model:
    """A wheel on a modal rail over sleeper masses: every mode couples to every sleeper (dense Phi)."""
    m = lg.Model(name)
    rail = EulerBernoulliRail(length=LENGTH, n_modes=N_MODES, EI=6.4e6, mass=60.0, damping=50.0).add_to(m)
    DiscreteSupports(uniform_positions(LENGTH, LENGTH / N_MODES), k_pad=1.2e8, c_pad=5.0e4, sleeper_mass=125.0,
                     k_ballast=1.8e8, c_ballast=6.0e4).add_to(m, rail)
    zw = m.coordinate("z_w")
    m.kinetic_energy += 900.0 / 2 * zw.diff(m.t) ** 2
    MovingContact("c1", rail, wheel=zw, x0=3.0, speed=m.parameter("V", 30.0), law=components.Hertz(C_H=8.7e10)).add_to(m)
    m.load("W", along=zw, force=8.0e4)
    return m


@pytest.fixture(scope="module")
def track_eom():
    return lg.derive(_sleeper_track())


def test_find_blocks_splits_linear_terms_by_parameter_factor():
    x0, x1, y0, t = sp.symbols("x0 x1 y0 t", real=True)
    k, c = sp.symbols("k c", real=True)
    rows = [k * (2 * x0 - 3 * x1 + sp.sin(x0)) + c * y0 + x0 * x1 + t * x0, k * x1 + k ** 2 * x0 / 4]
    states = {x0: 0, x1: 1, y0: 2}
    new, blocks = B.find_blocks(rows, states, [k, c], min_nnz=1, min_row_nnz=0)
    by_factor = {b.factor: b for b in blocks}
    assert set(by_factor) == {k, c, k ** 2}
    bk = by_factor[k]
    assert bk.rows == (0, 1) and bk.indptr == (0, 2, 3) and bk.indices == (0, 1, 1) and bk.data == (2.0, -3.0, 1.0)
    assert by_factor[k ** 2].data == (0.25,) and by_factor[c].indices == (2,)
    # the rewritten rows, with the block values put in, are the original rows
    vals = {x0: 0.3, x1: -1.1, y0: 0.7, t: 0.2, k: 5.0, c: 0.4}
    xv = [vals[x0], vals[x1], vals[y0]]
    for b in blocks:
        for i, s in enumerate(b.symbols):
            vals[s] = sum(b.data[p] * xv[b.indices[p]] for p in range(b.indptr[i], b.indptr[i + 1]))
    for a, r in zip(rows, new):
        assert float(r.xreplace(vals)) == pytest.approx(float(a.xreplace(vals)), rel=1e-14)
    # the nonlinear and time-dependent terms stay in the rows
    assert new[0].has(sp.sin(x0)) and new[0].has(x0 * x1) and new[0].has(t)
    # below the thresholds nothing changes: the same row objects come back
    same, none = B.find_blocks(rows, states, [k, c])
    assert none == [] and all(a is b for a, b in zip(same, rows))


def test_no_block_on_a_banded_model():
    """A 100-mass chain with one spring constant: 300 linear terms of one factor, but three per row."""
    m = lg.Model("blk_chain100")
    k, c, mass = m.parameters(k=1.0e4, c=2.0, mass=1.0)
    zs = m.coordinates([f"z{i}" for i in range(100)])
    m.kinetic_energy = sum(mass * z.diff(m.t) ** 2 for z in zs) / 2
    m.element("e0", deflection=zs[0], stiffness=k, damping=c)
    for i in range(99):
        m.element(f"e{i + 1}", deflection=zs[i + 1] - zs[i], stiffness=k, damping=c)
    g = generate(lg.derive(m), jacobian=True)
    assert g.info["linear_blocks"] == [] and g.spec.blocks == ()
    assert "lg_data.c" not in g.c_sources and "lg_blk" not in g.body_source


def test_block_found_and_code_smaller(track_eom, monkeypatch):
    on = generate(track_eom, jacobian=False)
    nb = 2 * N_MODES * N_MODES + 2 * N_MODES  # Phi and Phi^T, and the diagonals (G, sleepers)
    assert [(b["rows"], b["nnz"]) for b in on.info["linear_blocks"]] == [(2 * N_MODES, nb)] * 2
    assert on.info["block_nnz"] == 2 * nb
    data = on.c_sources["lg_data.c"]
    assert f"const double lg_blk0_val[{nb}]" in data and f"const int lg_blk0_ptr[{2 * N_MODES + 1}]" in data
    assert "lg_blk0_val[j]" in on.c_sources["lg_rhs.c"]
    monkeypatch.setattr(B, "BLOCK_MIN_NNZ", 10 ** 9)
    off = generate(track_eom, jacobian=False)
    assert off.info["linear_blocks"] == [] and off.hash != on.hash
    # the straight-line code keeps only the non-linear contact and the diagonal terms
    assert on.ops_after < off.ops_after - 2 * nb


@pytest.mark.slow
@pytest.mark.parametrize("dense", [False, True])
def test_compiled_rhs_and_jacobian_with_blocks_match_reference(track_eom, dense, monkeypatch):
    if dense:
        monkeypatch.setattr(B, "BLOCK_DENSE_FILL", 0.0)
    s = lg.build(track_eom, jacobian=True)
    assert s.info["block_nnz"] > 0 and all(b["dense"] == dense for b in s.info["linear_blocks"])
    ref = ReferenceSystem(track_eom)
    rng = np.random.default_rng(4)
    z = np.zeros(0)
    names = list(s.params)
    for p in (s.defaults, s.defaults * (1.0 + 0.3 * rng.random(s.defaults.size))):
        assert p[names.index("s_kp")] != 0.0
        for _ in range(3):
            x = rng.normal(size=s.nx) * 1e-5
            x[list(s.coordinates).index("z_w")] = 2e-4  # in contact
            t = 0.05 * rng.random()
            a, b = s.module.rhs(t, x, p, z, z, z), ref.rhs(t, x, p, z, z, z)
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-11 * np.abs(b).max())
            J = s.module.jacobian(t, x, p, z, z, z)
            Jc = np.empty_like(J)
            for j in range(s.nx):
                h = 1e-6 * (1e-4 + abs(x[j]))
                xp, xm = x.copy(), x.copy()
                xp[j] += h
                xm[j] -= h
                Jc[:, j] = (s.module.rhs(t, xp, p, z, z, z) - s.module.rhs(t, xm, p, z, z, z)) / (2 * h)
            assert np.max(np.abs(J - Jc)) <= 1e-6 * np.max(np.abs(J))
