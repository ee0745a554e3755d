"""Malik et al. freight car (seed 001): reconstruction of section 2 and the example model file.

The first group is pure sympy: an independent transcription of the kinematics of the original
54-coordinate system, reduced by the 32 constraints, is compared with the paper's kinetic
energy (4) and its list of inertial coefficients. The second group goes through the public API
(`lg.load_model`, `lg.derive`, `lg.decouple`) on examples/freight_18_9996.py and is skipped
when the package is not importable.
"""
from __future__ import annotations

from pathlib import Path

import pytest
import sympy as sp

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "freight_18_9996.py"

R = dict(real=True)
(m, m1, m_b, m_K, J_x, J_y, J_z, J_x1, J_y1, J_z1, J_yb, J_zb, J_xK, J_yK, J_zK,
 h, l, l1, b_2, r) = sp.symbols(
    "m m1 m_b m_K J_x J_y J_z J_x1 J_y1 J_z1 J_yb J_zb J_xK J_yK J_zK h l l1 b_2 r", **R)
QD = sp.symbols("qd1:31", **R)          # generalised velocities qd[n-1] = dq_n/dt
qd = {n: QD[n - 1] for n in range(1, 31)}


def sgn(k: int) -> int:
    """Return (-1)**k."""
    return -1 if k % 2 else 1


def reduced_kinetic_energy() -> tuple[sp.Expr, int, int]:
    """2T of the original system with the 32 constraints substituted (velocity level).

    Returns
    -------
    (2T, number of original vehicle coordinates, number of constraints)
    """
    I = M = J = (1, 2)
    IM = [(i, k) for i in I for k in M]
    zW = {im: qd[14 + n] for n, im in enumerate(IM)}
    thW = {im: qd[18 + n] for n, im in enumerate(IM)}
    x = qd[30]
    psi = {1: qd[8], 2: qd[9]}
    psib = {1: qd[10], 2: qd[11]}
    yb = {1: qd[12], 2: qd[13]}
    coords, cons = [], []   # names of the original coordinates and of the constrained ones
    coords += ["z_K", "phi_K", "theta_K", "y_K", "psi_K", "x_K", "q_z", "q_y", "q_theta", "x"]
    cons += ["x_K", "q_z", "q_y", "q_theta"]
    coords += ["theta_1", "theta_2", "psi_1", "psi_2"]
    xK = x                                                         # x_K = x
    two_T = (m * ((xK - h * qd[2])**2 + qd[4]**2 + qd[1]**2)
             + J_x * qd[3]**2 + J_y * qd[2]**2 + J_z * qd[5]**2)
    for i in I:                                                    # bolsters follow the body
        two_T += (m1 * (xK**2 + (qd[4] - sgn(i) * l * qd[5] - h * qd[3])**2
                        + (qd[1] + sgn(i) * l * qd[2])**2)
                  + J_x1 * qd[6 + i - 1]**2 + J_y1 * qd[2]**2 + J_z1 * psi[i]**2)
    for i in I:                                                    # side frames
        for j in J:
            coords += [f"{c}_b{i}{j}" for c in ("x", "y", "z", "phi", "psi")]
            cons += [f"x_b{i}{j}", f"z_b{i}{j}", f"phi_b{i}{j}"] + ([f"y_b{i}2", f"psi_b{i}2"] if j == 2 else [])
            zbox = {k: zW[(i, k)] + sgn(j) * b_2 * thW[(i, k)] for k in M}
            two_T += (m_b * ((x - sgn(j) * b_2 * psi[i])**2 + yb[i]**2 + ((zbox[1] + zbox[2]) / 2)**2)
                      + J_yb * ((zbox[2] - zbox[1]) / (2 * l1))**2 + J_zb * psib[i]**2)
    for (i, k) in IM:                                              # wheelsets
        coords += [f"{c}_K{i}{k}" for c in ("x", "y", "z", "theta", "psi")]
        cons += [f"x_K{i}{k}", f"y_K{i}{k}", f"psi_K{i}{k}"]
        two_T += (m_K * (x**2 + (yb[i] - sgn(k) * l1 * psib[i])**2 + zW[(i, k)]**2)
                  + J_xK * thW[(i, k)]**2 + J_zK * psi[i]**2 + J_yK * (x / r)**2)
    return sp.expand(two_T), len(coords), len(cons)


def paper_eq4() -> sp.Expr:
    """2T_B of the paper, eq. (4), as reconstructed (one correction: see the doc)."""
    s = lambda *ns: sum(qd[n]**2 for n in ns)  # noqa: E731
    return sp.expand(
        (m + 2 * m1) * s(1, 4) + (J_y + 2 * m1 * l**2 + 2 * J_y1 + m * h**2) * s(2)
        + (J_x + 2 * m1 * h**2) * s(3) + (J_z + 2 * m1 * l**2) * s(5) + J_x1 * s(6, 7)
        + (J_z1 + 2 * m_b * b_2**2 + 2 * J_zK) * s(8, 9)
        + 2 * (J_zb + m_K * l1**2) * s(10, 11)      # printed in (4) as 2(J_zb + 2 m_K l1^2)
        + 2 * (m_b + m_K) * s(12, 13)
        + (m_K + m_b / 2 + J_yb / (2 * l1**2)) * s(14, 15, 16, 17)
        + (J_xK + m_b * b_2**2 / 2 + J_yb * b_2**2 / (2 * l1**2)) * s(18, 19, 20, 21)
        + (m + 2 * m1 + 4 * m_b + 4 * m_K + 4 * J_yK / r**2) * s(30)
        - 2 * m * h * qd[2] * qd[30] - 4 * m1 * h * qd[3] * qd[4]
        + (m_b - J_yb / l1**2) * (qd[14] * qd[15] + qd[16] * qd[17]
                                  + b_2**2 * qd[18] * qd[19] + b_2**2 * qd[20] * qd[21]))


def paper_coefficients() -> dict[tuple[int, int], sp.Expr]:
    """The paper's list of inertial coefficients a_ij (i <= j), reconstructed."""
    a = {(1, 1): m + 2 * m1, (4, 4): m + 2 * m1,
         (2, 2): J_y + 2 * m1 * l**2 + 2 * J_y1 + m * h**2,
         (3, 3): J_x + 2 * m1 * h**2, (5, 5): J_z + 2 * m1 * l**2,
         (6, 6): J_x1, (7, 7): J_x1,
         (30, 30): m + 2 * m1 + 4 * m_b + 4 * m_K + 4 * J_yK / r**2,
         (2, 30): -m * h,
         (3, 4): -2 * m1 * h}   # in (4) but dropped from the paper's equations of motion
    for n in (8, 9):
        a[(n, n)] = J_z1 + 2 * m_b * b_2**2 + 2 * J_zK
    for n in (10, 11):
        a[(n, n)] = 2 * (J_zb + m_K * l1**2)
    for n in (12, 13):
        a[(n, n)] = 2 * (m_b + m_K)
    for n in (14, 15, 16, 17):
        a[(n, n)] = m_K + m_b / 2 + J_yb / (2 * l1**2)
    for n in (18, 19, 20, 21):
        a[(n, n)] = J_xK + m_b * b_2**2 / 2 + J_yb * b_2**2 / (2 * l1**2)
    for n in (14, 16):
        a[(n, n + 1)] = (m_b - J_yb / l1**2) / 2
    for n in (18, 20):
        a[(n, n + 1)] = (m_b - J_yb / l1**2) * b_2**2 / 2
    return a


def inertia_from(two_T: sp.Expr, i: int, j: int) -> sp.Expr:
    """a_ij = d^2 T / dqd_i dqd_j."""
    return sp.diff(two_T / 2, qd[i], qd[j])


def test_reduced_T_equals_eq4():
    two_T, _, _ = reduced_kinetic_energy()
    assert sp.simplify(two_T - paper_eq4()) == 0


def test_counts_54_32_22_plus_8():
    _, n_orig, n_cons = reduced_kinetic_energy()
    assert (n_orig, n_cons) == (54, 32)
    assert n_orig - n_cons == 22          # plus the 8 massless rail coordinates q22..q29


def test_inertial_coefficients_match_list():
    two_T, _, _ = reduced_kinetic_energy()
    a = paper_coefficients()
    for i in range(1, 31):
        for j in range(i, 31):
            got = sp.simplify(inertia_from(two_T, i, j))
            want = a.get((i, j), 0)
            assert sp.simplify(got - want) == 0, (i, j, got, want)
    for n in range(22, 30):               # half DOF: no inertia at all
        assert all(inertia_from(two_T, n, k) == 0 for k in range(1, 31))


def test_decoupling_q2_q30_by_hand():
    a = paper_coefficients()
    a22, a230, a3030 = a[(2, 2)], a[(2, 30)], a[(30, 30)]
    # q30 = qt30 - (a230/a3030) q2 removes the cross term; a~22 = a22 - a230^2/a3030
    qt30 = sp.Symbol("qt30")
    T2 = a22 * qd[2]**2 + 2 * a230 * qd[2] * qd[30] + a3030 * qd[30]**2
    T2 = sp.expand(T2.subs(qd[30], qt30 - a230 / a3030 * qd[2]))
    assert sp.simplify(T2.coeff(qd[2]).coeff(qt30)) == 0
    assert sp.simplify(T2.coeff(qd[2], 2) - (a22 - a230**2 / a3030)) == 0


def test_pair_elimination_n14_n15():
    """The paper's combination (a1414^2 - a1415^2) q14'' = ... decouples the pair."""
    a = paper_coefficients()
    A = sp.Matrix([[a[(14, 14)], a[(14, 15)]], [a[(14, 15)], a[(14, 14)]]])
    row = sp.Matrix([[a[(14, 14)], -a[(14, 15)]]]) * A
    assert sp.simplify(row[1]) == 0
    assert sp.simplify(row[0] - (a[(14, 14)]**2 - a[(14, 15)]**2)) == 0


# ----------------------------------------------------------------- through the public API
@pytest.fixture(scope="module")
def api():
    lg = pytest.importorskip("lagrange_gen")
    if not hasattr(lg, "derive") or not hasattr(lg, "decouple"):
        pytest.skip("lagrange_gen.derivation.derive/decouple not available yet")
    model = lg.load_model(str(EXAMPLE))
    eom = lg.derive(model)
    return lg, model, eom


def _q(eom, name):
    return next(c for c in eom.q if c.func.__name__ == name)


def _mine(expr: sp.Expr) -> sp.Expr:
    """Rename the package's parameter symbols to this file's (same names, any assumptions)."""
    expr = sp.sympify(expr)
    return expr.xreplace({s: sp.Symbol(s.name, real=True) for s in expr.free_symbols})


def test_api_counts(api):
    lg, model, eom = api
    assert len(model.q) == 62 and len(model.constraints) == 32
    assert [c.func.__name__ for c in eom.q] == [f"q{n}" for n in range(1, 31)]
    assert len(eom.q) == 30
    assert [c.func.__name__ for c in eom.half_dof] == [f"q{n}" for n in range(22, 30)]


def test_api_inertia_matches_paper(api):
    lg, model, eom = api
    a = paper_coefficients()
    for i in range(1, 31):
        for j in range(i, 31):
            got = _mine(eom.inertia(_q(eom, f"q{i}"), _q(eom, f"q{j}")))
            assert sp.simplify(got - a.get((i, j), 0)) == 0, (i, j, got)
    assert sp.simplify(_mine(eom.inertia(_q(eom, "q2"), _q(eom, "q30"))) + m * h) == 0


def test_api_decouple_q2_q30(api):
    lg, model, eom = api
    q2, q30 = _q(eom, "q2"), _q(eom, "q30")
    dec = lg.decouple(eom, q2, q30)
    a = paper_coefficients()
    assert [c.func.__name__ for c in dec.q] == [c.func.__name__ for c in eom.q]
    assert sp.simplify(dec.inertia(q2, q30)) == 0
    want = a[(2, 2)] - a[(2, 30)]**2 / a[(30, 30)]
    assert sp.simplify(_mine(dec.inertia(q2, q2)) - want) == 0


def test_api_track_half_dof_terms(api):
    """Rail q22 (wheel 111): eq. (5) stiffness, eq. (9) damping chi*D, creep F_0/V."""
    lg, model, eom = api
    p = {s.name: s for s in model.defaults}
    k = eom.index("q22")
    D_1y, D_1z, chi, gamma, F_0, V = (p[n] for n in ("D_1y", "D_1z", "chi", "gamma", "F_0", "V"))
    # the flange contact adds K_fl * [delta_fl < 0] to this entry: zero for any
    # non-negative track clearance, so delta_fl is taken positive before comparing with eq. (5)
    pos = {p["delta_fl"]: sp.Symbol("delta_fl", positive=True)}
    assert sp.simplify(eom.K[k, k].subs(pos) - (D_1y + D_1z * gamma**2)) == 0
    assert sp.simplify(eom.C[k, k] - (chi * D_1y + chi * D_1z * gamma**2 + F_0 / V)) == 0
    assert all(eom.M[k, j] == 0 for j in range(eom.n))


@pytest.mark.slow
def test_api_linear_critical_speed_near_paper(api):
    """The smoothed-friction car's linearisation (its M, C, K: the friction as the viscous slope
    F / v_f) is stable at 80 km/h and has lost stability by 140 km/h (paper: ~100).  The default car
    on true dry friction has no friction in its M, C, K (a stuck contact is a constraint, held by
    lg.linearize: tests/seeds/test_freight_stuck_linearization.py): they are the sliding state, which
    is unstable from 55.9 km/h, so already at 80."""
    np = pytest.importorskip("numpy")
    sl = pytest.importorskip("scipy.linalg")
    lg, model, eom = api
    smooth = lg.load_model(str(EXAMPLE.with_name("freight_18_9996_smooth.py")))
    assert len(eom.contacts) == 10

    def osc_max(model, eom, kmh):
        d = dict(model.defaults)
        d[next(s for s in d if s.name == "V")] = kmh / 3.6
        n = eom.n
        Mn, Cn, Kn = (np.array(X.subs(d), dtype=float) for X in (eom.M, eom.C, eom.K))
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Kn, -Cn]])
        B = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), Mn]])
        w = sl.eig(A, B, right=False)
        w = w[np.isfinite(w) & (np.abs(w.imag) > 1.0)]
        return w.real.max()

    eom_s = lg.derive(smooth)
    assert osc_max(smooth, eom_s, 80.0) < 0 < osc_max(smooth, eom_s, 140.0)
    assert osc_max(model, eom, 50.0) < 0 < osc_max(model, eom, 80.0)
