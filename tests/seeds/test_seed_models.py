"""Seed vehicle models (examples/): DOF counts, half DOF, mass matrix, and published figures."""
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

# file: (coordinates after reduction, half DOF)
EXPECTED = {
    "dmu_trailer_vertical.py": (6, 0),
    "dmu_trailer_vertical_apu.py": (6, 0),
    "lateral_35dof.py": (35, 0),
    "air_spring_bayraktar.py": (19, 3),
}

_cache = {}


def load(name):
    if name not in _cache:
        model = lg.load_model(str(EXAMPLES / name))
        _cache[name] = (model, lg.derive(model))
    return _cache[name]


def numeric(eom, model):
    d = model.defaults
    M = np.array(eom.M.subs(d), dtype=float)
    C = np.array(eom.C.subs(d), dtype=float)
    K = np.array(eom.K.subs(d), dtype=float)
    return M, C, K


def input_matrices(eom, model):
    """B0, B1 with Q = B0 w + B1 w' at the defaults (inputs only)."""
    Q = eom.Q.subs(model.defaults)
    n, m = eom.n, len(eom.inputs)
    B0, B1 = np.zeros((n, m)), np.zeros((n, m))
    rate = sp.Symbol("rate_")
    for j, f in enumerate(eom.inputs):
        Qj = Q.subs(sp.Derivative(f, model.t), rate)
        zero = {g: 0 for g in eom.inputs}
        B1[:, j] = np.array(Qj.diff(rate).subs(rate, 0).subs(zero), dtype=float).ravel()
        B0[:, j] = np.array(Qj.subs(rate, 0).diff(f).subs(zero), dtype=float).ravel()
    return B0, B1


def full_index(eom):
    half = set(eom.half_dof)
    return [i for i, q in enumerate(eom.q) if q not in half]


def names(eom):
    return [q.func.__name__ for q in eom.q]


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_dof_counts(name):
    model, eom = load(name)
    n, n_half = EXPECTED[name]
    assert len(eom.q) == n
    assert len(eom.half_dof) == n_half


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_mass_matrix_spd(name):
    model, eom = load(name)
    M, C, K = numeric(eom, model)
    assert np.allclose(M, M.T)
    idx = full_index(eom)
    Mf = M[np.ix_(idx, idx)]
    assert np.linalg.eigvalsh(Mf).min() > 0
    # half DOF carry no inertia
    hidx = [i for i in range(eom.n) if i not in idx]
    assert np.allclose(M[hidx, :], 0) and np.allclose(M[:, hidx], 0)
    # stiffness symmetric and positive definite (all these models are grounded through the track)
    assert np.allclose(K, K.T, rtol=1e-9, atol=1e-6 * abs(K).max())
    assert np.linalg.eigvalsh(K).min() > 0


def test_air_spring_half_dof_is_damped():
    model, eom = load("air_spring_bayraktar.py")
    M, C, K = numeric(eom, model)
    assert names(eom)[-3:] == ["Zh1", "Zh2", "Zh3"]
    for q in eom.half_dof:
        i = eom.index(q)
        assert C[i, i] == pytest.approx(3.5e5)          # Bsr_i: the rate is in D
        assert M[i, i] == 0                              # ... and not in T
    # Nishimura unit: static stiffness kt+ks, reservoir spring ksr in series with the orifice
    i = eom.index("Zh1")
    assert K[i, i] == pytest.approx(4.88e5)


def test_published_bayraktar_body_displacement():
    """Paper: car body ~0.05 m for a 0.1 m, 20 m sine track at 60 km/h; bogie and wheelset ~ the input."""
    model, eom = load("air_spring_bayraktar.py")
    M, C, K = numeric(eom, model)
    B0, B1 = input_matrices(eom, model)
    V, lam, amp, L, La = 60 / 3.6, 20.0, 0.1, 3.2, 0.9
    om = 2 * np.pi * V / lam
    X = np.array([2*L + La, 2*L - La, La, -La, -2*L + La, -2*L - La])   # wheelset positions
    W = amp * np.exp(1j * om * X / V)
    x = np.linalg.solve(-om**2 * M + 1j * om * C + K, (B0 + 1j * om * B1) @ W)
    n = names(eom)
    zg1 = abs(x[n.index("Zg1")])
    assert 0.04 <= zg1 <= 0.07, zg1                      # "about 0.05 m" (model: 0.056 m)
    assert abs(x[n.index("Zb1")]) == pytest.approx(amp, rel=0.1)
    assert abs(x[n.index("Zt1")]) == pytest.approx(amp, rel=0.02)


def test_dmu_values_and_modes():
    model, eom = load("dmu_trailer_vertical.py")
    d = {s.name: v for s, v in model.defaults.items()}
    assert d["ks"] == pytest.approx(461629.0)            # Kez = 461.629 N/mm, SI
    assert d["kp"] == pytest.approx(2 * (682.77 + 71.9618) * 1e3)
    free = {s.name for s in model.free_parameters}
    assert {"ks", "cs", "kp", "cp"} <= free
    M, C, K = numeric(eom, model)
    f = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)) / (2 * np.pi)
    # no natural frequency is published; sanity band for an air-sprung coach body bounce
    assert 0.8 <= f[0] <= 1.5, f


def test_dmu_apu_variant():
    base, eb = load("dmu_trailer_vertical.py")
    apu, ea = load("dmu_trailer_vertical_apu.py")
    for A, B in zip(numeric(eb, base), numeric(ea, apu)):
        assert np.allclose(A, B)
    d = {s.name: v for s, v in apu.defaults.items()}
    assert d["f_apu"] == 50.0                            # paper: 50 Hz peak
    F0 = d["me_apu"] * (2 * np.pi * d["f_apu"]) ** 2
    Q = ea.Q.subs(apu.defaults)
    zero = {g: 0 for g in ea.inputs}
    q0 = Q[ea.index("z_c")].subs(zero)
    assert float(q0.subs(apu.t, 1 / 200)) == pytest.approx(F0)     # sin(pi/2) at t = 1/(4f)
    th0 = Q[ea.index("theta_c")].subs(zero)
    assert float(th0.subs(apu.t, 1 / 200)) == pytest.approx(F0 * d["x_apu"])


# seed 002 (vehicle_track_talebitooti.py, a 90-coordinate modal track) is tested in
# tests/seeds/test_vehicle_track_seeds.py on a small variant of the same builder.


def test_lateral_35dof_static_rail_deflection():
    """Paper: rail deflection up to ~1.5 mm (at 15 m/s). Static deflection under gravity here: 1.66 mm."""
    model, eom = load("lateral_35dof.py")
    M, C, K = numeric(eom, model)
    n = names(eom)
    r = np.array([1.0 if s.startswith("z_") else 0.0 for s in n])    # uniform vertical translation
    x = np.linalg.solve(K, -9.81 * M @ r)                            # static sag under gravity
    defl = -x[n.index("z_rail1")]
    assert defl == pytest.approx(1.5e-3, rel=0.2), defl
    # the model has the paper's DOF structure
    assert sum(s.startswith("z_rail") for s in n) == 4
    assert {"y_c", "z_c", "phi_c", "theta_c", "psi_c"} <= set(n)
