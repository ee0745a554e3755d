"""A wheelset held on its rails by two implicit contact constraints; normal forces and Y/Q as outputs.

Cross-section model (lateral y, vertical z of the axle centre, z = 0 on level rails, and roll phi of the
wheelset; roll > 0 raises the right wheel).  Each wheel's tread is a circular arc of radius Rw in the cross-section, each rail head an
arc of radius Rr < Rw (conformal contact), both through the nominal contact point at the contact
angle ``delta`` (a 1:40 cone): the wheel touches its rail where the two arcs are internally tangent, ``|C_w - C_r| = Rw - Rr`` with ``C_w`` the tread arc's centre (fixed on the
wheelset) and ``C_r`` the rail head's (fixed in the track).  These are the implicit constraints
``contact_right`` and ``contact_left``; their multipliers give the contact forces: the force of the
rail on the wheel is ``2 lambda (C_w - C_r)`` (along the common normal, through both centres), so
``Q = 2 lambda (C_w - C_r)_z`` (vertical wheel load) and ``Y = 2 lambda (C_w - C_r)_y`` (lateral
force, positive toward +y).  The wheelset is tied laterally to the bogie (input ``w_bogie``) by the
primary suspension and carries its share of the car's weight, ``P``.
"""
import sympy as sp

from lagrange_gen import Model

model = Model("wheelset_contact")
t = model.t
m, I, g, P = model.parameters(m=1800.0, I=1000.0, g=9.81, P=(80.0, "kN"))
ky = model.parameter("ky", 1.0, unit="MN/m")
cy = model.parameter("cy", 20.0, unit="kN*s/m")
b, r0, Rw, Rr, delta = model.parameters(b=0.75, r0=0.46, Rw=0.5, Rr=0.3, delta=0.025)
y, z, phi = model.coordinates("y z phi")
w = model.inputs("w_bogie")

model.kinetic_energy = m * (y.diff(t)**2 + z.diff(t)**2) / 2 + I * phi.diff(t)**2 / 2
model.potential_energy = m * g * z
model.load("axle_load", along=z, force=-P)
model.element("primary_lateral", deflection=y - w, stiffness=ky, damping=cy)


def centre(side, radius):
    """The centre of an arc of ``radius`` through the nominal contact (side b, -r0) (r0 below the axle),
    on its normal (-side sin(delta), cos(delta)) (the wheel's profile rises toward its flange, inboard)."""
    return sp.Matrix([side * b + side * radius * sp.sin(delta), -r0 - radius * sp.cos(delta)])


def in_track(p):
    """A point ``p`` fixed in the wheelset, in the track: rolled by phi and carried by the axle centre (y, z)."""
    return sp.Matrix([y + p[0] * sp.cos(phi) - p[1] * sp.sin(phi), z + p[0] * sp.sin(phi) + p[1] * sp.cos(phi)])


for side, name in ((1, "right"), (-1, "left")):
    d = in_track(centre(side, Rw)) - centre(side, Rr)  # tread arc centre minus rail head centre
    lam = model.constraint(f"contact_{name}", d.dot(d) - (Rw - Rr)**2)
    model.output(f"Q_{name}", 2 * lam * d[1])
    model.output(f"Y_{name}", 2 * lam * d[0])
    model.output(f"YQ_{name}", d[0] / d[1])
