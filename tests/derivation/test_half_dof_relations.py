"""Switching relations in the rows of half DOF (massless, damped coordinates) are frozen too (issue 29)."""
from __future__ import annotations

import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen.derivation.eom import MODE_PREFIX


def _stop_on_a_massless_coordinate():
    """Mass x on a spring; a massless damped coordinate z; a one-sided stop k_s max(0, z - x - g0)."""
    model = lg.Model("half_dof_stop")
    x, z = model.coordinate("x"), model.coordinate("z")
    model.kinetic_energy = 2.0 * x.diff(model.t) ** 2 / 2
    model.element("k", x, stiffness=100.0)
    model.element("c", z, stiffness=10.0, damping=5.0)
    model.element("stop", z - x, force=lambda d, v: 1.0e3 * sp.Max(0, d - 0.01))
    return lg.derive(model)


def test_the_half_dof_rows_read_the_modes():
    eom = _stop_on_a_massless_coordinate()
    assert [c.func.__name__ for c in eom.half_dof] == ["z"] and len(eom.events) == 1
    mode = eom.events[0].mode
    A, b = eom.half_dof_system()
    assert mode in b.free_symbols                       # on the old main: the free condition only
    # frozen closed (the side of g the stop acts on) and open at a state with the stop open: the
    # rate of z differs by the stop's force over the damping
    g = eom.events[0].g
    q = {s: 0.0 for s in list(eom.qs) + list(eom.us)}
    at = {**q, **{p: eom.defaults[p] for p in eom.params if not p.name.startswith(MODE_PREFIX)}}
    assert float(g.xreplace(at)) != 0.0
    rate = {m: float((b[0] / A[0, 0]).xreplace({**at, mode: m})) for m in (1.0, -1.0)}
    assert abs(rate[1.0] - rate[-1.0]) == pytest.approx(1.0e3 * 0.01 / 5.0, rel=1e-12)   # 10 N / 5 N s/m
