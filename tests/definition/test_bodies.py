"""Rigid bodies and markers (lagrange_gen.definition.bodies): kinematics, energies, elements, errors.

Closed forms: point kinematics by hand, the z-y-x rotation matrix and its angular velocity,
a bar on two springs written by hand, a compound pendulum ((I + m L^2) th'' + m g L th = 0),
and a free 3-D body under gravity against sympy.physics.mechanics (LagrangesMethod).
"""
from __future__ import annotations

import random

import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen.definition.bodies import Body, Point, angular_velocity, bodies_of, deflection, ground, rotation_matrix
from lagrange_gen.common.errors import ModelError

t = lg.Model("probe").t
SLOT_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")


def six_dof(name: str, small: bool, gravity: bool = False, products: bool = False):
    """A model with one free body on all six slots (full tensor when ``products``)."""
    model = lg.Model(name)
    m, Ixx, Iyy, Izz, Ixy, g = model.parameters(m=2.0, Ixx=0.3, Iyy=0.5, Izz=0.7, Ixy=0.05, g=9.81)
    q = model.coordinates("x y z th ph ps")
    J = sp.Matrix([[Ixx, Ixy, 0], [Ixy, Iyy, 0], [0, 0, Izz]]) if products else (Ixx, Iyy, Izz)
    body = Body(model, "b", m, J, dict(zip(SLOT_NAMES, q)), small_angles=small,
                gravity=(0, 0, -g) if gravity else None)
    return model, body, q, (m, Ixx, Iyy, Izz, Ixy, g)


# ---------------------------------------------------------------- kinematics
def test_small_angle_point_matches_hand_formula():
    model, body, (x, y, z, th, ph, ps), _ = six_dof("small_pt", small=True)
    a, b, c = sp.symbols("a b c")
    p = body.point(a, b, c)
    want = sp.Matrix([a + x + ph * c - ps * b, b + y + ps * a - th * c, c + z + th * b - ph * a])
    assert sp.expand(p.position - want) == sp.zeros(3, 1)
    assert sp.expand(p.displacement - (want - sp.Matrix([a, b, c]))) == sp.zeros(3, 1)
    assert sp.expand(p.velocity - want.diff(t)) == sp.zeros(3, 1)
    assert sp.expand(p.acceleration - want.diff(t, 2)) == sp.zeros(3, 1)
    assert p.translation["z"] == sp.expand(z + th * b - ph * a)


@pytest.mark.slow
def test_finite_rotation_is_z_y_x_and_omega_is_axial_of_RtRdot():
    model, body, (x, y, z, th, ph, ps), _ = six_dof("finite_pt", small=False)
    c, s = sp.cos, sp.sin
    Rz = sp.Matrix([[c(ps), -s(ps), 0], [s(ps), c(ps), 0], [0, 0, 1]])
    Ry = sp.Matrix([[c(ph), 0, s(ph)], [0, 1, 0], [-s(ph), 0, c(ph)]])
    Rx = sp.Matrix([[1, 0, 0], [0, c(th), -s(th)], [0, s(th), c(th)]])
    assert body.R == Rz * Ry * Rx
    assert sp.simplify(body.R.T * body.R) == sp.eye(3)
    W = sp.simplify(body.R.T * body.R.diff(t))
    assert sp.simplify(sp.Matrix([W[2, 1], W[0, 2], W[1, 0]]) - body.omega) == sp.zeros(3, 1)
    p = body.point(1, 0, 0)                      # yaw 90 deg: body x points along global y
    assert sp.simplify(p.position.subs({th: 0, ph: 0, ps: sp.pi / 2})) == sp.Matrix([x, y + 1, z])
    q = body.point(0, 0, 2)                      # pitch 90 deg: body z turns to global x
    assert sp.simplify(q.position.subs({th: 0, ph: sp.pi / 2, ps: 0})) == sp.Matrix([x + 2, y, z])


def test_small_angles_are_the_linearisation_of_finite():
    _, fin, q, _ = six_dof("lin_f", small=False, products=True)
    _, sml, _, _ = six_dof("lin_s", small=True, products=True)
    zero = {c: 0 for c in q}
    rates = [c.diff(t) for c in q]
    H_f = sp.hessian(fin.kinetic_energy, rates).subs(zero)
    H_s = sp.hessian(sml.kinetic_energy, rates)
    assert sp.simplify(H_f - H_s) == sp.zeros(6, 6)
    pf, ps_ = fin.point(0.3, -0.2, 0.5).displacement, sml.point(0.3, -0.2, 0.5).displacement
    assert sp.simplify(pf.jacobian(q).subs(zero) - ps_.jacobian(q)) == sp.zeros(3, 6)
    R = rotation_matrix(*q[3:])
    first_order = sp.eye(3) + sum((R.diff(a).subs(zero) * a for a in q[3:]), sp.zeros(3))
    assert rotation_matrix(*q[3:], small_angles=True) == first_order
    assert angular_velocity(*q[3:], small_angles=True) == sp.Matrix([a.diff(t) for a in q[3:]])


# ---------------------------------------------------------------- energies, elements
def _bar(by_bodies: bool):
    model = lg.Model("bar_bodies" if by_bodies else "bar_hand")
    m, J, k1, k2, c1, a1, a2 = model.parameters(m=40.0, J=12.0, k1=1e4, k2=2e4, c1=50.0, a1=0.8, a2=1.2)
    w = model.input("w")
    z, th = model.coordinates("z th")
    if by_bodies:
        bar = Body(model, "bar", m, (0, J, 0), dict(z=z, pitch=th))      # z up, pitch about y
        model.element("front", between=(bar.point(a1, 0, 0), ground(a1, 0, 0)), direction="z",
                      stiffness=k1, damping=c1)
        model.element("rear", between=(bar.point(-a2, 0, 0), Point((-a2, 0, w))), direction="z", stiffness=k2)
        bar.acceleration_output("acc_front", (a1, 0, 0), "z")
    else:
        model.kinetic_energy = (m * z.diff(t)**2 + J * th.diff(t)**2) / 2
        model.element("front", z - a1 * th, stiffness=k1, damping=c1)
        model.element("rear", z + a2 * th - w, stiffness=k2)
        model.output("acc_front", (z - a1 * th).diff(t, 2))
    return model


def test_bar_on_two_springs_equals_hand_written_model():
    mb, mh = _bar(True), _bar(False)
    for n in ("front", "rear"):
        assert sp.expand(mb.elements[n].deflection - mh.elements[n].deflection) == 0
    assert sp.expand(mb.outputs["acc_front"] - mh.outputs["acc_front"]) == 0
    eb, eh = lg.derive(mb), lg.derive(mh)
    for X in ("M", "C", "K", "Q"):
        assert sp.simplify(getattr(eb, X) - getattr(eh, X)) == sp.zeros(*getattr(eh, X).shape), X
    assert list(bodies_of(mb)) == ["bar"]


def test_compound_pendulum_finite_rotation_closed_form():
    """Pendulum hinged at the origin, c.g. at distance L: (I + m L^2) th'' + m g L sin th = 0."""
    model = lg.Model("pendulum")
    m, I, L, g = model.parameters(m=3.0, I=0.2, L=0.6, g=9.81)
    th = model.coordinate("th")
    Body(model, "rod", m, (I, 0, 0), dict(y=L * sp.sin(th), z=-L * sp.cos(th), roll=th),
         small_angles=False, gravity=(0, 0, -g))
    eom = lg.derive(model)
    assert sp.simplify(eom.M[0, 0] - (I + m * L**2)) == 0
    assert sp.simplify(eom.K[0, 0] - m * g * L) == 0
    # the full equation: M q'' = f with f = -m g L sin th
    thq = eom.qs[0]
    assert sp.simplify(eom.forcing[0] + m * g * L * sp.sin(thq)) == 0


def test_free_body_matches_sympy_mechanics():
    """Mass matrix and gravity forcing of a 6-DOF body (z-y-x angles) equal LagrangesMethod's."""
    me = pytest.importorskip("sympy.physics.mechanics")
    model, body, q, (m, Ixx, Iyy, Izz, Ixy, g) = six_dof("free_body", small=False, gravity=True, products=True)
    x, y, z, th, ph, ps = q
    N = me.ReferenceFrame("N")
    B = me.ReferenceFrame("B")
    B.orient_body_fixed(N, (ps, ph, th), "ZYX")
    O = me.Point("O")
    O.set_vel(N, 0)
    P = O.locatenew("P", x * N.x + y * N.y + z * N.z)
    P.set_vel(N, x.diff(t) * N.x + y.diff(t) * N.y + z.diff(t) * N.z)
    rb = me.RigidBody("B", P, B, m, (me.inertia(B, Ixx, Iyy, Izz, Ixy, 0, 0), P))
    rb.potential_energy = m * g * z
    lm = me.LagrangesMethod(me.Lagrangian(N, rb), list(q))
    lm.form_lagranges_equations()
    rates = [c.diff(t) for c in q]
    M_ours = sp.hessian(body.kinetic_energy, rates)
    rng = random.Random(3)
    for _ in range(3):
        point = {c: rng.uniform(-1.2, 1.2) for c in list(q)[::-1]}
        point.update({r: rng.uniform(-2, 2) for r in rates})
        point.update({m: 2.0, Ixx: 0.3, Iyy: 0.5, Izz: 0.7, Ixy: 0.05, g: 9.81})
        def num(A):
            return sp.Matrix(A).subs({r: point[r] for r in rates}).subs(point).evalf()
        assert (num(M_ours) - num(lm.mass_matrix)).norm() < 1e-10
    T_mech = rb.kinetic_energy(N)
    assert sp.simplify(sp.expand(T_mech - body.kinetic_energy).subs({th: 0.4, ph: -0.3, ps: 1.1})) == 0
    assert sp.expand(body.potential_energy - m * g * z) == 0
    assert sp.expand(model.potential_energy - m * g * z) == 0


def test_body_fixed_direction_and_input_point():
    model = lg.Model("dirs")
    m, k, h = model.parameters(m=1.0, k=100.0, h=0.5)
    w = model.input("w")
    y, th = model.coordinates("y th")
    fin = Body(model, "fin", m, (1, 1, 1), dict(y=y, roll=th), small_angles=False)
    sml = Body(model, "sml", m, (1, 1, 1), dict(y=y, roll=th))
    track = Point((0, w, 0), "rail")
    d_fin = deflection(fin.point(0, 0, h), track, (fin, "y"))
    u = sp.Matrix([0, y + h * (-sp.sin(th)) - w, h * sp.cos(th) - h])
    n = sp.Matrix([0, sp.cos(th), sp.sin(th)])
    assert sp.simplify(d_fin - n.dot(u)) == 0
    assert sp.expand(deflection(sml.point(0, 0, h), track, (sml, "y")) - (y - h * th - w)) == 0
    assert sp.expand(deflection(sml.point(0, 0, h), track, (0, 2, 0)) - (y - h * th - w)) == 0
    assert sp.expand(deflection(sml.centre, (0, 0, 0), "-y") + y) == 0
    f = model.element("spring", between=(sml.centre, track), direction="y", stiffness=k)
    assert f == model.force_of("spring") and model.elements["spring"].deflection == y - w
    # energies are summed over the bodies and kept with hand-written terms
    assert sp.expand(model.kinetic_energy - fin.kinetic_energy - sml.kinetic_energy) == 0


# ---------------------------------------------------------------- bad input
def _base():
    model = lg.Model("bad")
    m, J, neg = model.parameters(m=1.0, J=2.0, neg=-3.0)
    z, th = model.coordinates("z th")
    return model, m, J, neg, z, th


@pytest.mark.parametrize("make, msg", [
    (lambda M, m, J, n, z, th: Body(M, "b", m, (J, J, J), dict(heave=z)), "unknown coordinate slot(s) 'heave'"),
    (lambda M, m, J, n, z, th: Body(M, "b", m, [[J, 1, 0], [0, J, 0], [0, 0, J]], dict(z=z)), "not symmetric"),
    (lambda M, m, J, n, z, th: Body(M, "b", -m, (J, J, J), dict(z=z)), "mass -m is negative"),
    (lambda M, m, J, n, z, th: Body(M, "b", n, (J, J, J), dict(z=z)), "negative (-3 at the parameter defaults)"),
    (lambda M, m, J, n, z, th: Body(M, "b", m, (J, n, J), dict(z=z)), "moment of inertia about y"),
    (lambda M, m, J, n, z, th: Body(M, "b", m, [[1, 2, 0], [2, 1, 0], [0, 0, 1]], dict(z=z)), "positive semi-definite"),
    (lambda M, m, J, n, z, th: Body(M, "b", m, (J, J), dict(z=z)), "inertia must be"),
    (lambda M, m, J, n, z, th: Body(M, "b", m, (J, J, J), dict(z=z.diff(t))), "slot 'z'"),
    (lambda M, m, J, n, z, th: Body(M, "b", m, (J, J, J), dict(z=sp.Symbol("zz"))), "'zz'"),
    (lambda M, m, J, n, z, th: Body(M, "b", m, (J, J, z), dict(z=z)), "parameter expression"),
    (lambda M, m, J, n, z, th: Body(M, "2b", m, (J, J, J), dict(z=z)), "body name '2b'"),
    (lambda M, m, J, n, z, th: M.element("e", between=(Body(M, "b", m, (J, J, J), dict(z=z)).centre, (0, 0, 0)),
                                         direction="w", stiffness=m), "direction 'w'"),
    (lambda M, m, J, n, z, th: M.element("e", between=((0, 0, 0), (0, 0, 0)), stiffness=m), "needs direction="),
    (lambda M, m, J, n, z, th: M.element("e", z, between=((0, 0, 0), (0, 0, 0)), direction="z", stiffness=m),
     "not both"),
    (lambda M, m, J, n, z, th: deflection((0, 0, 0), (1, 0, 0), (0, 0, 0)), "direction vector is zero"),
    (lambda M, m, J, n, z, th: deflection((0, 0), (1, 0, 0), "x"), "three components"),
])
def test_bad_input_is_refused_clearly(make, msg):
    model, m, J, neg, z, th = _base()
    with pytest.raises(ModelError) as exc:
        make(model, m, J, neg, z, th)
    assert msg in str(exc.value), str(exc.value)


def test_duplicate_body_and_double_add_refused():
    model, m, J, neg, z, th = _base()
    b = Body(model, "b", m, (J, J, J), dict(z=z))
    with pytest.raises(ModelError, match="already used by another body"):
        Body(model, "b", m, (J, J, J), dict(z=th))
    with pytest.raises(ModelError, match="already been added"):
        b.add_to(model)
    late = Body(model, "late", m, (J, J, J), dict(pitch=th), add=False)
    assert not late.kinetic_energy.free_symbols - {m, J, t} and late.added is False
    T0 = model.kinetic_energy
    late.add_to()
    assert sp.expand(model.kinetic_energy - T0 - J * th.diff(t)**2 / 2) == 0


def test_small_angle_model_equals_linearised_finite_model():
    """Same springs on a 6-DOF body: M and K of lg.derive (at q = 0) agree for both forms."""
    eoms = []
    for small in (True, False):
        model, body, q, (m, *_rest) = six_dof(f"springs_{'s' if small else 'f'}", small=small, products=True)
        k = model.parameter("k", 1e3)
        for n, (pt, d) in enumerate([((0.5, 0.2, 0), "z"), ((-0.5, 0.3, 0), "z"), ((0, -0.4, 0.1), "z"),
                                     ((0.4, 0, 0.3), "y"), ((-0.4, 0, -0.2), "y"), ((0, 0.6, 0.2), "x")]):
            model.element(f"s{n}", between=(body.point(*pt), pt), direction=d, stiffness=k)
        eoms.append(lg.derive(model))
    es, ef = eoms
    assert sp.simplify(es.M - ef.M) == sp.zeros(6, 6)
    assert sp.simplify(es.K - ef.K) == sp.zeros(6, 6)
    assert es.K != sp.zeros(6, 6) and es.K[3, 3] != 0       # the springs do load the rotations
