"""Small contact models shared by the event and code-generation tests."""
from __future__ import annotations

import numpy as np
import sympy as sp

import lagrange_gen as lg
from lagrange_gen.components import Hertz

NM = 4


def plate_contact_model(name: str = "evd_plate") -> lg.Model:
    """A mass over one Hertz contact on a 4-mode plate: the deflection is a sum of five terms."""
    m = lg.Model(name)
    mass, g, ch, mq, kq, c = m.parameters(mass=10.0, grav=9.81, C_H=1e9, mq=5.0, kq=2e6, c=20.0)
    z = m.coordinates("z")
    q = m.coordinates(" ".join(f"q{k}" for k in range(1, NM + 1)))
    t = m.t
    m.kinetic_energy = mass * z.diff(t) ** 2 / 2 + sum(mq * qk.diff(t) ** 2 / 2 for qk in q)
    m.potential_energy = g * mass * z + sum(k ** 4 * kq * qk ** 2 / 2 for k, qk in enumerate(q, 1))
    m.element("dz", deflection=z, damping=c)
    for j, qk in enumerate(q):
        m.element(f"dq{j}", deflection=qk, damping=c)
    shape = [sp.Float(np.sin(k * np.pi * 0.37)) for k in range(1, NM + 1)]
    m.element("contact", deflection=-sum(s * qk for s, qk in zip(shape, q)) - z, force=Hertz(C_H=ch))
    return m
