"""Planar four-bar linkage held closed by two implicit loop constraints (sympy's manual-constraint four-bar).

Link 1 is the ground (length l1); links 2, 3 and 4 are uniform slender rods (mass rho*l, central
inertia rho*l**3/12) joined by pins.  q1 is the angle of link 2 to the ground, q2 and q3 the
relative angles of links 3 and 4.  The loop closes through the two implicit constraints
``loop_x``, ``loop_y`` (multipliers, no coordinate removed), so the motion passes the configuration
where links 3 and 4 fold (q1 ~ 2.747 rad), where q1 alone cannot parametrise the mechanism.
"""
import sympy as sp

from lagrange_gen import Model

model = Model("four_bar_implicit")
t = model.t
l1, l2, l3, l4, rho = model.parameters(l1=0.13, l2=0.24, l3=0.21, l4=0.34, rho=997.0)
q1, q2, q3 = model.coordinates("q1 q2 q3")
angles = [q1, q1 + q2, q1 + q2 + q3]
e = [sp.Matrix([sp.cos(a), sp.sin(a)]) for a in angles]
pivot = sp.Matrix([l1 / 2, 0])
centres = [pivot + l2 / 2 * e[0], pivot + l2 * e[0] + l3 / 2 * e[1], pivot + l2 * e[0] + l3 * e[1] + l4 / 2 * e[2]]
T = 0
for c, length, angle in zip(centres, (l2, l3, l4), angles):
    v = c.diff(t)
    T += rho * length * v.dot(v) / 2 + rho * length**3 / 12 * angle.diff(t)**2 / 2
model.kinetic_energy = T
loop = sp.Matrix([l1, 0]) + l2 * e[0] + l3 * e[1] + l4 * e[2]
model.output("lam_x", model.constraint("loop_x", loop[0]))
model.output("lam_y", model.constraint("loop_y", loop[1]))
