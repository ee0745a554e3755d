"""Nonholonomic (velocity) constraints held by multipliers."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen.common.errors import ModelError, SimulationError

from _constrained_models import rolling_disc, rolling_disc_reference, sleigh, sleigh_reference


def test_nonlinear_in_the_rates_is_refused():
    m = lg.Model("skate")
    x, y = m.coordinates("x y")
    m.kinetic_energy = (x.diff(m.t) ** 2 + y.diff(m.t) ** 2) / 2
    m.velocity_constraint("speed", x.diff(m.t) ** 2 + y.diff(m.t) ** 2 - 1)
    with pytest.raises(ModelError, match=r"velocity constraint 'speed'.*nonlinear in the rates.*linear in q'"):
        lg.derive(m)
    m2 = lg.Model("skate2")
    x, y = m2.coordinates("x y")
    with pytest.raises(ModelError, match="contains no coordinate rate"):
        m2.velocity_constraint("pos", x - y)
    with pytest.raises(ModelError, match="derivative of order 2; at most 1"):
        m2.velocity_constraint("acc", x.diff(m2.t, 2))


def test_sleigh_rows():
    eom = lg.derive(sleigh())
    rows = eom.constraints
    x, y, th = eom.qs
    assert rows.kinds == ("velocity",)
    assert rows.G == sp.Matrix([[-sp.sin(th), sp.cos(th), 0]])


def _sleigh_reduced(t, v0, w0, m=1.5, I=0.2, a=0.3):
    """The sleigh's reduced equations: forward speed v of the blade, heading rate w:
    v' = a w^2, w' = -m a v w / (I + m a^2)."""
    from scipy.integrate import solve_ivp

    def f(_t, z):
        return [a * z[1] ** 2, -m * a * z[0] * z[1] / (I + m * a * a), z[1]]

    r = solve_ivp(f, (t[0], t[-1]), [v0, w0, 0.0], t_eval=t, rtol=1e-12, atol=1e-13, method="DOP853")
    wd = np.array([f(0, z)[1] for z in r.y.T])
    return r.y, wd


@pytest.mark.slow
def test_chaplygin_sleigh():
    """Against sympy's KanesMethod sleigh and its reduced equations; the blade's lateral force
    lambda = m (v w + a w')."""
    s = lg.build(lg.derive(sleigh()))
    t = np.linspace(0.0, 10.0, 501)
    v0, w0 = 0.5, 1.2
    r = lg.simulate(s, t, y0=[0, 0, 0, v0, 0, w0], rtol=1e-12, atol=1e-12)
    (v, w, th), wd = _sleigh_reduced(t, v0, w0)
    speed = np.cos(r.q[2]) * r.qd[0] + np.sin(r.q[2]) * r.qd[1]
    assert np.abs(speed - v).max() < 1e-9
    assert np.abs(r.qd[2] - w).max() < 1e-9
    assert np.abs(r.q[2] - th).max() < 1e-9
    assert np.abs(r.outputs["lam"] - 1.5 * (v * w + 0.3 * wd)).max() < 1e-9
    assert np.abs(r.constraint_residuals["blade"]).max() < 1e-11
    assert np.abs(r.q - sleigh_reference(t, v0, w0)).max() < 1e-9
    # a state moving sideways is refused (psi = 1 at theta = 0)
    with pytest.raises(SimulationError, match=r"'blade': psi = 1"):
        lg.simulate(s, t[:3], y0=[0, 0, 0, 0, 1.0, 0])


@pytest.mark.slow
def test_rolling_disc_matches_kane():
    """Heading, lean and spin and their rates over 5 s at rtol 1e-10, against sympy's KanesMethod disc."""
    mdl = rolling_disc()
    s = lg.build(lg.derive(mdl))
    q0, qd0 = [0.0, 0.25, 0.0], [0.8, 0.1, -6.0]
    # the contact point's rates from the rolling condition: (x', y') = r q3' (cos q1, sin q1)
    xd0, yd0 = 0.5 * qd0[2] * np.cos(q0[0]), 0.5 * qd0[2] * np.sin(q0[0])
    t = np.linspace(0.0, 5.0, 251)
    r = lg.simulate(s, t, y0=q0 + [0.0, 0.0] + qd0 + [xd0, yd0], rtol=1e-10, atol=1e-12)
    q_ref, qd_ref = rolling_disc_reference(t, q0, qd0)
    assert np.abs(r.q[:3] - q_ref).max() < 1e-9
    assert np.abs(r.qd[:3] - qd_ref).max() < 1e-9
    assert np.ptp(r.q[1]) > 0.03  # it really wobbles
    for name in ("roll_x", "roll_y"):
        assert np.abs(r.constraint_residuals[name]).max() < 1e-9
