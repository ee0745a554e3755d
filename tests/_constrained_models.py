"""Small models with implicit constraints and their sympy.physics.mechanics references."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import sympy as sp

import lagrange_gen as lg

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: sympy's four-bar (test_four_bar_linkage_with_manual_constraints): a state on the constraints.
FOUR_BAR_Q0 = [2.1, 0.6655470375077588, 2.527408138024188]
FOUR_BAR_U0 = [0.2, -0.17963733938852067, 0.1309060540601612]
FOUR_BAR_P = {"l1": 0.13, "l2": 0.24, "l3": 0.21, "l4": 0.34, "rho": 997.0}


def pendulum(g: float = 9.8, name: str = "nonminimal_pendulum") -> lg.Model:
    """sympy's test_nonminimal_pendulum: a particle at (q1, q2) held at distance L (q1 along gravity)."""
    m = lg.Model(name)
    t = m.t
    L, mass = m.parameters(L=1.3, m=2.0)
    q1, q2 = m.coordinates("q1 q2")
    m.kinetic_energy = mass * (q1.diff(t) ** 2 + q2.diff(t) ** 2) / 2
    m.load("gravity", along=q1, force=mass * g)
    m.constraint("rod", q1 ** 2 + q2 ** 2 - L ** 2)
    m.output("lam", m.constraint_force("rod"))
    return m


def four_bar() -> lg.Model:
    """examples/four_bar_implicit.py."""
    return lg.load_model(EXAMPLES / "four_bar_implicit.py")


def four_bar_reference(t: np.ndarray, rtol: float = 1e-12) -> np.ndarray:
    """sympy's LagrangesMethod of the four-bar with hol_coneqs over q1..q3, integrated by solve_ivp:
    [q, q'] (6, nt)."""
    from scipy.integrate import solve_ivp
    from sympy.physics.mechanics import (LagrangesMethod, Lagrangian, Point, ReferenceFrame, RigidBody,
                                         dynamicsymbols, inertia)

    q1, q2, q3 = dynamicsymbols("q1:4")
    l1, l2, l3, l4, rho = sp.symbols("l1:5 rho")
    N = ReferenceFrame("N")
    A = N.orientnew("A", "Axis", [q1, N.z])
    B = A.orientnew("B", "Axis", [q2, A.z])
    C = B.orientnew("C", "Axis", [q3, B.z])
    O = Point("O")
    O.set_vel(N, 0)
    J1 = O.locatenew("J1", l1 / 2 * N.x)
    J1.set_vel(N, 0)
    bodies, prev, frames = [], J1, ((A, l2), (B, l3), (C, l4))
    for k, (F, length) in enumerate(frames):
        P = prev.locatenew(f"P{k}", length / 2 * F.x)
        P.v2pt_theory(prev, N, F)
        bodies.append(RigidBody(f"L{k}", P, F, rho * length, (inertia(F, 0, 0, rho * length ** 3 / 12), P)))
        nxt = prev.locatenew(f"J{k + 2}", length * F.x)
        nxt.v2pt_theory(prev, N, F)
        prev = nxt
    loop = prev.pos_from(O) + l1 / 2 * N.x
    LM = LagrangesMethod(Lagrangian(N, *bodies), [q1, q2, q3], hol_coneqs=sp.Matrix([loop.dot(N.x), loop.dot(N.y)]),
                         frame=N)
    LM.form_lagranges_equations()
    vals = {l1: 0.13, l2: 0.24, l3: 0.21, l4: 0.34, rho: 997.0}
    qs = [q1, q2, q3]
    us = [q.diff() for q in qs]
    MM = sp.lambdify([qs, us], LM.mass_matrix_full.subs(vals), "numpy")
    FF = sp.lambdify([qs, us], LM.forcing_full.subs(vals), "numpy")

    def f(_t, y):
        return np.linalg.solve(np.array(MM(y[:3], y[3:]), float), np.array(FF(y[:3], y[3:]), float).ravel())[:6]

    r = solve_ivp(f, (t[0], t[-1]), FOUR_BAR_Q0 + FOUR_BAR_U0, t_eval=t, rtol=rtol, atol=1e-12, method="DOP853")
    assert r.success
    return r.y


def sleigh() -> lg.Model:
    """The Chaplygin sleigh: contact point (x, y), heading theta, centre of mass a ahead of the blade."""
    m = lg.Model("chaplygin_sleigh")
    t = m.t
    mass, I, a = m.parameters(m=1.5, I=0.2, a=0.3)
    x, y, th = m.coordinates("x y theta")
    xc, yc = x + a * sp.cos(th), y + a * sp.sin(th)
    m.kinetic_energy = mass * (xc.diff(t) ** 2 + yc.diff(t) ** 2) / 2 + I * th.diff(t) ** 2 / 2
    m.output("lam", m.velocity_constraint("blade", -sp.sin(th) * x.diff(t) + sp.cos(th) * y.diff(t)))
    return m


def _disc_kinematics(q1, q2, q3, r):
    from sympy.physics.mechanics import ReferenceFrame

    N = ReferenceFrame("N")
    Y = N.orientnew("Y", "Axis", [q1, N.z])
    L = Y.orientnew("L", "Axis", [q2, Y.x])
    R = L.orientnew("R", "Axis", [q3, L.y])
    return N, Y, L, R


def rolling_disc() -> lg.Model:
    """A thin disc rolling without slip: heading q1, lean q2, spin q3 and its contact point (x, y).

    Energies from sympy.physics.vector kinematics; the rolling condition (the contact point of the
    disc at rest) is two velocity constraints."""
    from sympy.physics.mechanics import Point, dot, inertia

    m = lg.Model("rolling_disc")
    r, mass, g = m.parameters(r=0.5, m=2.0, g=9.81)
    q1, q2, q3, x, y = m.coordinates("q1 q2 q3 x y")
    N, Y, L, R = _disc_kinematics(q1, q2, q3, r)
    O = Point("O")
    O.set_vel(N, 0)
    D = O.locatenew("D", x * N.x + y * N.y + r * L.z)
    vD = D.pos_from(O).dt(N)
    w = R.ang_vel_in(N)
    I = inertia(L, mass * r ** 2 / 4, mass * r ** 2 / 2, mass * r ** 2 / 4)
    m.kinetic_energy = mass * dot(vD, vD) / 2 + dot(w, dot(I, w)) / 2
    m.potential_energy = mass * g * dot(D.pos_from(O), N.z)
    vC = vD + w.cross(-r * L.z)
    m.output("Fx", m.velocity_constraint("roll_x", dot(vC, N.x)))
    m.output("Fy", m.velocity_constraint("roll_y", dot(vC, N.y)))
    return m


def rolling_disc_reference(t: np.ndarray, q0, qd0, rtol: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """sympy's KanesMethod rolling disc (generalised speeds: the disc's angular velocity in the lean
    frame), integrated by solve_ivp: heading, lean, spin (3, nt) and their rates (3, nt)."""
    from scipy.integrate import solve_ivp
    from sympy.physics.mechanics import KanesMethod, Point, RigidBody, dot, dynamicsymbols, inertia

    q1, q2, q3 = dynamicsymbols("q1:4")
    u1, u2, u3 = dynamicsymbols("u1:4")
    r, mass, g = sp.symbols("r m g")
    N, Y, L, R = _disc_kinematics(q1, q2, q3, r)
    wq = R.ang_vel_in(N)
    R.set_ang_vel(N, u1 * L.x + u2 * L.y + u3 * L.z)
    C = Point("C")
    C.set_vel(N, 0)
    D = C.locatenew("D", r * L.z)
    D.v2pt_theory(C, N, R)
    I = inertia(L, mass * r ** 2 / 4, mass * r ** 2 / 2, mass * r ** 2 / 4)
    KM = KanesMethod(N, q_ind=[q1, q2, q3], u_ind=[u1, u2, u3], kd_eqs=[dot(R.ang_vel_in(N) - wq, e) for e in L])
    KM.kanes_equations([RigidBody("disc", D, R, mass, (I, D))], [(D, -mass * g * Y.z)])
    vals = {r: 0.5, mass: 2.0, g: 9.81}
    qs, us = [q1, q2, q3], [u1, u2, u3]
    MM = sp.lambdify([qs, us], KM.mass_matrix_full.subs(vals), "numpy")
    FF = sp.lambdify([qs, us], KM.forcing_full.subs(vals), "numpy")

    def f(_t, z):
        return np.linalg.solve(np.array(MM(z[:3], z[3:]), float), np.array(FF(z[:3], z[3:]), float).ravel())

    sub = {**{q.diff(): v for q, v in zip(qs, qd0)}, **dict(zip(qs, q0))}
    u0 = [float(sp.sympify(dot(wq, e)).subs(sub)) for e in L]
    sol = solve_ivp(f, (t[0], t[-1]), list(q0) + u0, t_eval=t, rtol=rtol, atol=1e-12, method="DOP853")
    assert sol.success
    qd = np.array([f(0.0, z)[:3] for z in sol.y.T]).T
    return sol.y[:3], qd


def hoop_bead(omega: float = 4.0) -> lg.Model:
    """A bead on a hoop of radius R spinning at the constant rate omega about the vertical z axis:
    Cartesian coordinates, held on the sphere (``sphere``) and in the hoop's rotating plane (``plane``)."""
    m = lg.Model("hoop_bead")
    t = m.t
    R, mass, g = m.parameters(R=0.4, m=0.05, g=9.81)
    x, y, z = m.coordinates("x y z")
    m.kinetic_energy = mass * (x.diff(t) ** 2 + y.diff(t) ** 2 + z.diff(t) ** 2) / 2
    m.potential_energy = mass * g * z
    m.output("lam_sphere", m.constraint("sphere", x ** 2 + y ** 2 + z ** 2 - R ** 2))
    m.output("lam_plane", m.constraint("plane", -x * sp.sin(omega * t) + y * sp.cos(omega * t)))
    return m


def surface_particle(a: float = 0.8) -> lg.Model:
    """A particle sliding without friction in the bowl z = a (x^2 + y^2) / 2; N1 the normal force."""
    m = lg.Model("bowl_particle")
    t = m.t
    mass, g = m.parameters(m=0.7, g=9.81)
    x, y, z = m.coordinates("x y z")
    m.kinetic_energy = mass * (x.diff(t) ** 2 + y.diff(t) ** 2 + z.diff(t) ** 2) / 2
    m.potential_energy = mass * g * z
    lam = m.constraint("contact1", z - a * (x ** 2 + y ** 2) / 2)
    m.output("lam1", lam)
    # the normal force: lambda times the length of grad(phi) = (-a x, -a y, 1)
    m.output("N1", lam * sp.sqrt(1 + a ** 2 * (x ** 2 + y ** 2)))
    return m


def sleigh_reference(t: np.ndarray, v0: float, w0: float) -> np.ndarray:
    """sympy's KanesMethod of the sleigh (speeds x', y', theta'; y' dependent through the blade's
    velocity constraint), integrated by solve_ivp from x = y = theta = 0: x, y, theta (3, nt)."""
    from scipy.integrate import solve_ivp
    from sympy.physics.mechanics import KanesMethod, Point, ReferenceFrame, RigidBody, dot, dynamicsymbols, inertia

    x, y, th = dynamicsymbols("x y theta")
    u1, u2, u3 = dynamicsymbols("u1:4")
    m, I, a = sp.symbols("m I a")
    N = ReferenceFrame("N")
    B = N.orientnew("B", "Axis", [th, N.z])
    B.set_ang_vel(N, u3 * N.z)
    O = Point("O")
    O.set_vel(N, 0)
    P = O.locatenew("P", x * N.x + y * N.y)
    P.set_vel(N, u1 * N.x + u2 * N.y)
    C = P.locatenew("C", a * B.x)
    C.v2pt_theory(P, N, B)
    KM = KanesMethod(N, q_ind=[x, y, th], u_ind=[u1, u3], u_dependent=[u2],
                     kd_eqs=[x.diff() - u1, y.diff() - u2, th.diff() - u3], velocity_constraints=[dot(P.vel(N), B.y)])
    KM.kanes_equations([RigidBody("sleigh", C, B, m, (inertia(B, 0, 0, I), C))], [])
    rhs = sp.lambdify([[x, y, th], list(KM.u)], KM.rhs().subs({m: 1.5, I: 0.2, a: 0.3}), "numpy")
    u0 = {u1: v0, u3: w0, u2: 0.0}  # heading 0: the blade's forward speed is x'
    sol = solve_ivp(lambda _t, z: np.array(rhs(z[:3], z[3:]), float).ravel(), (t[0], t[-1]),
                    [0.0, 0.0, 0.0] + [u0[u] for u in KM.u], t_eval=t, rtol=1e-12, atol=1e-13, method="DOP853")
    assert sol.success
    return sol.y[:3]
