"""Implicit holonomic constraints held by multipliers, against sympy.physics.mechanics."""
from __future__ import annotations

import warnings

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen.common.errors import ModelError, SimulationError

from _constrained_models import FOUR_BAR_Q0, FOUR_BAR_U0, four_bar, four_bar_reference, pendulum


def _numpy(eom):
    from lagrange_gen.runtime.evaluators import NumpyEvaluator

    return NumpyEvaluator(eom)


def test_nonminimal_pendulum_equations_match_sympy():
    """sympy's test_nonminimal_pendulum: the same equations, with lambda = -lam_vec."""
    from sympy.physics.mechanics import LagrangesMethod, Lagrangian, Particle, Point, ReferenceFrame, dynamicsymbols

    q1, q2 = dynamicsymbols("q1:3")
    L, m = sp.symbols("L m")
    N = ReferenceFrame("N")
    pN = Point("N*")
    pN.set_vel(N, 0)
    P = pN.locatenew("P1", q1 * N.x + q2 * N.y)
    P.set_vel(N, P.pos_from(pN).dt(N))
    LM = LagrangesMethod(Lagrangian(N, Particle("pP", P, m)), [q1, q2], hol_coneqs=sp.Matrix([q1 ** 2 + q2 ** 2 - L ** 2]),
                         forcelist=[(P, m * 9.8 * N.x)], frame=N)
    LM.form_lagranges_equations()
    lam_s = LM.lam_vec[0, 0]

    eom = lg.derive(pendulum())
    rows = eom.constraints
    tab = eom.table
    lam = sp.Symbol("lam")
    acc = sp.Matrix([a for a in eom.accs])
    ours = (eom.mass * acc - eom.forcing - rows.G.T * sp.Matrix([lam])).applyfunc(tab.to_user)
    ours = ours.xreplace({sp.Symbol("L"): L, sp.Symbol("m"): m, lam: -lam_s})
    # the acceleration symbols of the table are the user's second derivatives after to_user
    assert sp.simplify(ours - LM.eom) == sp.zeros(2, 1)

    # the multiplier: sympy's lam_vec solves to lam_sol; ours (constraint_force) is its negative
    lam_sol = sp.simplify(LM.solve_multipliers(sol_type="Matrix")[0])
    ev = _numpy(eom)
    Lv, mv = 1.3, 2.0
    th, w = 0.7, -1.9
    x = np.array([Lv * np.cos(th), Lv * np.sin(th), -Lv * w * np.sin(th), Lv * w * np.cos(th)])
    p = ev.param_vector()
    y = ev.output_values(0.0, x, p, np.zeros(0), np.zeros(0), np.zeros(0))
    ref = float(lam_sol.subs({L: Lv, m: mv, q1: x[0], q2: x[1], q1.diff(): x[2], q2.diff(): x[3]}))
    assert y[0] == pytest.approx(-ref, rel=1e-12)


def test_rows_are_the_design_note_form():
    """G = dphi/dq, and gamma = -(phi'')_(q''=0) - 2 alpha phi' - alpha^2 phi."""
    eom = lg.derive(pendulum())
    rows = eom.constraints
    qx, qy = eom.qs
    ux, uy = eom.us
    L = sp.Symbol("L")
    a = rows.alpha[0]
    assert rows.G == sp.Matrix([[2 * qx, 2 * qy]])
    phi = qx ** 2 + qy ** 2 - L ** 2
    phid = 2 * qx * ux + 2 * qy * uy
    assert sp.expand(rows.gamma[0] - (-(2 * ux ** 2 + 2 * uy ** 2) - 2 * a * phid - a * a * phi)) == 0


def test_bad_constraints_are_refused():
    def base():
        m = lg.Model("bad")
        x, y = m.coordinates("x y")
        m.kinetic_energy = (x.diff(m.t) ** 2 + y.diff(m.t) ** 2) / 2
        return m, x, y

    m, x, y = base()
    m.constraint("c1", x + y - 1)
    m.constraint("c2", 2 * x + 2 * y - 2)
    with pytest.raises(ModelError, match=r"redundant or inconsistent.*rank 1 < 2.*'c2'"):
        lg.derive(m)
    m, x, y = base()
    m.constraint("c1", x - 1)
    m.constraint("c2", x - 2)
    with pytest.raises(ModelError, match=r"rank 1 < 2"):
        lg.derive(m)
    m, x, y = base()
    with pytest.raises(ModelError, match="may not use coordinate rates"):
        m.constraint("c1", x.diff(m.t) - y)
    with pytest.raises(ModelError, match="constrains no coordinate"):
        m.constraint("c1", sp.Integer(3))
    with pytest.raises(ModelError, match="already used"):
        m.constraint("x", x - y)
    m.output("bad_out", m.constraint_force("nope"))
    m.constraint("c1", x - y)
    with pytest.raises(ModelError, match=r"constraint_force\('nope'\).*implicit constraints: c1"):
        lg.derive(m)
    m, x, y = base()
    with pytest.raises(ModelError, match="stabilization must be a finite rate"):
        m.constraint("c1", x - y, stabilization=-1.0)


@pytest.fixture(scope="module")
def pendulum_system():
    return lg.build(lg.derive(pendulum()))


@pytest.mark.slow
def test_pendulum_multiplier_and_drift(pendulum_system):
    """The multiplier along a run equals sympy's solved lam_vec with the opposite sign; the residual
    stays below its tolerance at the default tolerances (drift controlled)."""
    t = np.linspace(0.0, 5.0, 501)
    Lv, th0 = 1.3, 0.9
    y0 = [Lv * np.cos(th0), Lv * np.sin(th0), 0.0, 0.0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = lg.simulate(pendulum_system, t, y0=y0)
    x, y, xd, yd = r.q[0], r.q[1], r.qd[0], r.qd[1]
    # sympy's lam_sol: (19.6 q1 + 2 q1'^2 + 2 q2'^2) / (4 q1^2/m + 4 q2^2/m)
    lam_sympy = (19.6 * x + 2 * xd ** 2 + 2 * yd ** 2) / (4 * x ** 2 / 2.0 + 4 * y ** 2 / 2.0)
    assert np.allclose(r.outputs["lam"], -lam_sympy, rtol=1e-5, atol=1e-6)
    res = r.constraint_residuals["rod"]
    assert np.abs(res).max() <= r.constraint_tolerances["rod"]
    # energy is conserved by the constraint force (it does no work)
    E = (xd ** 2 + yd ** 2) - 2.0 * 9.8 * x
    assert np.ptp(E) < 1e-4


@pytest.mark.slow
def test_initial_state_checked_and_projected(pendulum_system):
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(SimulationError, match=r"violates its constraints.*'rod': phi = -1\.69.*project=True"):
        lg.simulate(pendulum_system, t)  # y0 = 0: q1^2 + q2^2 - L^2 = -L^2
    with pytest.raises(SimulationError, match=r"'rod': phi' = 2\.6"):
        lg.simulate(pendulum_system, t, y0=[1.3, 0.0, 1.0, 0.0])  # on the circle, moving off it
    r = lg.simulate(pendulum_system, t, y0=[1.0, 0.5, 0.3, 0.0], project=True)
    assert abs(r.q[0, 0] ** 2 + r.q[1, 0] ** 2 - 1.3 ** 2) < 1e-10
    assert abs(r.q[0, 0] * r.qd[0, 0] + r.q[1, 0] * r.qd[1, 0]) < 1e-10
    with pytest.raises(SimulationError, match="has none"):
        lg.simulate(lg.build(lg.derive(_unconstrained())), t, project=True)


def _unconstrained() -> lg.Model:
    m = lg.Model("free_mass_h25")
    x = m.coordinates("x")
    m.kinetic_energy = x.diff(m.t) ** 2 / 2
    return m


@pytest.mark.slow
def test_singular_configuration_is_named():
    """Two constraints whose Jacobian loses rank at the start (a point held on two touching circles)."""
    m = lg.Model("tangent_circles")
    x, y = m.coordinates("x y")
    m.kinetic_energy = (x.diff(m.t) ** 2 + y.diff(m.t) ** 2) / 2
    m.constraint("c1", (x - 1) ** 2 + y ** 2 - 1)
    m.constraint("c2", (x + 1) ** 2 + y ** 2 - 1)
    s = lg.build(lg.derive(m))
    with pytest.raises(SimulationError, match=r"singular configuration of its constraints at the initial state.*rank 1 < 2"):
        lg.simulate(s, np.linspace(0, 1, 5), y0=[0.0, 0.0, 0.0, 0.0])


@pytest.mark.slow
def test_four_bar_through_the_fold_matches_sympy():
    """sympy's manual-constraint four-bar, all three angles with two loop constraints: through the
    configuration where links 3 and 4 fold (q1 ~ 2.747 rad), against LagrangesMethod with hol_coneqs."""
    s = lg.build(lg.derive(four_bar()))
    t = np.linspace(0.0, 8.0, 401)
    r = lg.simulate(s, t, y0=FOUR_BAR_Q0 + FOUR_BAR_U0, rtol=1e-12, atol=1e-12)
    ref = four_bar_reference(t)
    assert np.abs(np.vstack([r.q, r.qd]) - ref).max() < 1e-9
    k = int(np.argmax(r.q[0]))
    assert r.q[0, k] == pytest.approx(2.747, abs=1e-3) and 0 < k < t.size - 1  # reached, and came back
    assert abs(r.qd[0, k]) < 0.01  # q1 turns there: q1 alone cannot parametrise the mechanism
    for name in ("loop_x", "loop_y"):
        assert np.abs(r.constraint_residuals[name]).max() < 1e-11


@pytest.mark.slow
def test_constraint_driven_by_an_input():
    """A pendulum whose pivot follows the input w(t) = A sin(W t) (phi = (x - w)^2 + y^2 - L^2: gamma
    uses w' and w''), against the angle equation theta'' = -(g sin(theta) + w'' cos(theta)) / L."""
    from scipy.integrate import solve_ivp

    m = lg.Model("driven_pendulum")
    t = m.t
    L, mass, g = m.parameters(L=0.5, m=1.0, g=9.81)
    x, y = m.coordinates("x y")
    w = m.inputs("w")
    m.kinetic_energy = mass * (x.diff(t) ** 2 + y.diff(t) ** 2) / 2
    m.potential_energy = mass * g * y
    m.constraint("rod", (x - w) ** 2 + y ** 2 - L ** 2)
    s = lg.build(lg.derive(m))
    A, W = 0.05, 5.0
    tt = np.linspace(0.0, 3.0, 3001)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = lg.simulate(s, tt, inputs={"w": lambda tv: A * np.sin(W * tv)}, y0=[0.0, -0.5, A * W, 0.0],
                        rtol=1e-10, atol=1e-12)

    def f(tv, z):
        return [z[1], -(9.81 * np.sin(z[0]) - A * W ** 2 * np.sin(W * tv) * np.cos(z[0])) / 0.5]

    ref = solve_ivp(f, (0, 3), [0.0, 0.0], t_eval=tt, rtol=1e-12, atol=1e-13, method="DOP853")
    theta = np.arctan2(r.q[0] - A * np.sin(W * tt), -r.q[1])
    assert np.abs(theta - ref.y[0]).max() < 1e-8
    assert np.abs(r.constraint_residuals["rod"]).max() <= r.constraint_tolerances["rod"]


def _maxwell(implicit: bool) -> lg.Model:
    """A mass x on a spring through a massless lever coordinate x_a = 2 x (explicit or implicit) and a
    Maxwell branch (spring to the half DOF y, damper to ground), driven by the input F."""
    m = lg.Model("maxwell_lever_" + ("implicit" if implicit else "explicit"))
    t = m.t
    mass, k1, k2, c2 = m.parameters(m=10.0, k1=1e3, k2=2e3, c2=50.0)
    x, y, xa = m.coordinates("x y x_a")
    F = m.inputs("F")
    m.kinetic_energy = mass * x.diff(t) ** 2 / 2
    m.element("spr1", deflection=xa / 2, stiffness=k1)
    m.element("spr2", deflection=x - y, stiffness=k2)
    m.element("d2", deflection=y, damping=c2)
    m.load("push", along=x, force=F)
    if implicit:
        m.output("lam", m.constraint("lever", xa - 2 * x))
    else:
        m.constrain(xa, 2 * x)
    return m


@pytest.mark.slow
def test_half_dof_and_a_massless_coordinate_held_by_a_multiplier():
    """The same model with the lever constraint explicit and implicit: x_a has no inertia of its own
    (the multiplier carries it), y is a half DOF; the trajectories agree, and the multiplier balances
    the spring's generalised force on x_a, -k1 (x_a / 2) / 2: lambda = k1 x_a / 4."""
    t = np.linspace(0.0, 2.0, 401)
    F = 100 * np.sin(2 * np.pi * 1.3 * t)
    eom_i = lg.derive(_maxwell(True))
    assert [c.func.__name__ for c in eom_i.half_dof] == ["y"]
    ri = lg.simulate(lg.build(eom_i), t, inputs={"F": F}, rtol=1e-10, atol=1e-12)
    re = lg.simulate(lg.build(lg.derive(_maxwell(False))), t, inputs={"F": F}, rtol=1e-10, atol=1e-12)
    assert np.abs(ri["x"] - re["x"]).max() < 1e-9 * np.abs(re["x"]).max()
    assert np.abs(ri["y"] - re["y"]).max() < 1e-9 * np.abs(re["y"]).max()
    assert np.abs(ri["x_a"] - 2 * ri["x"]).max() < 1e-12
    assert np.allclose(ri.outputs["lam"], 1e3 * ri["x_a"] / 4, rtol=1e-8, atol=1e-9)
