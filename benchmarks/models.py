"""Synthetic benchmark models shared by the benchmark scripts."""
from __future__ import annotations

import sympy as sp

from lagrange_gen import Model


def linear_constrained(n_coords: int = 54, n_constraints: int = 32, implicit: bool = False) -> Model:
    """A linear rail-like chain: ``n_coords`` coordinates of which ``n_constraints`` ride on others.

    Independent coordinates are masses on a chain of springs and dampers; each dependent
    coordinate is the mean of two independent ones (as a side frame on two wheelsets) and
    carries its own mass and a spring to ground, so the constraints enter the kinetic and
    potential energy.  ``implicit=True`` writes the same constraints as implicit ones
    (``model.constraint(name, dep - expr)``, held by multipliers; model name suffixed ``_implicit``).
    """
    m = Model(f"chain{n_coords}_{n_constraints}" + ("_implicit" if implicit else ""))
    t = m.t
    names = " ".join(f"x{i}" for i in range(n_coords))
    xs = m.coordinates(names)
    n_ind = n_coords - n_constraints
    mass = m.parameters(**{f"m{i}": 100.0 + i for i in range(n_coords)})
    k, c, kg = m.parameters(k=1.0e6, c=1.0e3, kg=2.0e5)
    ind = xs[:n_ind]
    dep = xs[n_ind:]
    for j, d in enumerate(dep):
        a, b = ind[j % n_ind], ind[(j + 1) % n_ind]
        if implicit:
            m.constraint(f"c{j}", d - ((a + b) / 2 + (0.1 * (j % 3)) * (a - b)))
        else:
            m.constrain(d, (a + b) / 2 + (0.1 * (j % 3)) * (a - b))
    m.kinetic_energy = sum(mi * x.diff(t) ** 2 for mi, x in zip(mass, xs)) / 2
    for i in range(n_ind - 1):
        m.element(f"s{i}", ind[i + 1] - ind[i], stiffness=k, damping=c)
    for j, d in enumerate(dep):
        m.element(f"g{j}", d, stiffness=kg, damping=c / 10)
    m.element("anchor", ind[0], stiffness=kg)
    return m


def n_link_pendulum(n: int) -> Model:
    """A planar n-link pendulum with point masses, absolute link angles as coordinates."""
    m = Model(f"pendulum{n}")
    t = m.t
    g = m.parameter("g", 9.81)
    ths = m.coordinates(" ".join(f"th{i}" for i in range(n)))
    if n == 1:
        ths = (ths,)
    ms = m.parameters(**{f"m{i}": 1.0 for i in range(n)})
    ls = m.parameters(**{f"l{i}": 1.0 for i in range(n)})
    x = y = sp.S.Zero
    T = V = sp.S.Zero
    for th, mi, li in zip(ths, ms, ls):
        x = x + li * sp.sin(th)
        y = y - li * sp.cos(th)
        T += mi * (x.diff(t) ** 2 + y.diff(t) ** 2) / 2
        V += mi * g * y
    m.kinetic_energy = T
    m.potential_energy = V
    return m
