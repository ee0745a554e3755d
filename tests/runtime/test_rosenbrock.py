"""The Rosenbrock-W method ``"rosw"`` (ROS34PW2 with Jacobian reuse): order, reuse, agreement, options.

References are closed forms: the matrix exponential of a linear stiff chain and of a stiff
base-excited oscillator (``method="exact"``, the exact discretisation of the same spline input),
and DOPRI5 at a tight tolerance on the nonlinear double pendulum.
"""
from __future__ import annotations

import numpy as np
import pytest

import lagrange_gen as lg

STIFF_CHAIN = {"k1": 1.0e6, "c1": 1.0e4}  # roots of s^2 + 1e4 s + 1e6: -100 and -9900 (stiff)
X0 = np.array([0.1, -0.05, 0.2, 0.0, 0.3, 0.0])


def _fixed(system, t, h, **kw):
    """A run at the constant step h (loose tolerances: every step accepted, never grown past h)."""
    return lg.simulate(system, t, method="rosw", rtol=0.5, atol=1e6, first_step=h, max_step=h, **kw)


def _order(errs):
    return np.log2(np.array(errs[:-1]) / np.array(errs[1:]))


def test_rosw_third_order_on_stiff_linear_chain(systems):
    """Constant steps on a stiff linear chain against expm: the error falls like h^3, one Jacobian."""
    s = systems("chain")
    t = np.linspace(0.0, 2.0, 201)
    exact = lg.simulate(s, t, y0=X0, params=STIFF_CHAIN, method="exact").x
    errs = []
    for h in (0.01, 0.005, 0.0025):
        r = _fixed(s, t, h, y0=X0, params=STIFF_CHAIN)
        assert r.stats["njev"] == 1 and r.stats["nrejected"] == 0  # linear: the first Jacobian serves
        errs.append(np.max(np.abs(r.x[:3] - exact[:3])) / np.max(np.abs(exact[:3])))
    assert np.all((_order(errs) > 2.5) & (_order(errs) < 3.5)), errs


def test_rosw_third_order_with_a_stiff_input(systems):
    """Prothero-Robinson-like: a stiff oscillator driven by its base (F depends on t through the
    input); after the initial layer the error at the step ends falls like h^3 (the F_t term)."""
    s = systems("oscillator")
    stiff = {"k": 1.0e6, "c": 2.0e4}  # roots -50 and -1e4
    t = np.linspace(0.0, 2.0, 2001)
    w = {"w": np.sin(3.0 * t)}
    exact = lg.simulate(s, t, inputs=w, params=stiff, method="exact").x[0]
    errs = []
    for h in (0.02, 0.01, 0.005):
        z = _fixed(s, t, h, inputs=w, params=stiff).x[0]
        errs.append(np.max(np.abs(z[400::40] - exact[400::40])) / np.max(np.abs(exact)))
    assert np.all((_order(errs) > 2.4) & (_order(errs) < 3.6)), errs


def test_rosw_error_control_and_jacobian_reuse(systems):
    """Adaptive: the error follows rtol, steps grow like tol^(-1/3), few Jacobians; jac_every=1
    evaluates one per step.  DOPRI5 needs far more steps on this stiff chain."""
    s = systems("chain")
    t = np.linspace(0.0, 2.0, 201)
    exact = lg.simulate(s, t, y0=X0, params=STIFF_CHAIN, method="exact").x
    steps = []
    for rtol in (1e-5, 1e-8):
        r = lg.simulate(s, t, y0=X0, params=STIFF_CHAIN, method="rosw", rtol=rtol, atol=rtol * 1e-2)
        assert np.max(np.abs(r.x - exact)) <= 30 * rtol * np.max(np.abs(exact))
        assert r.stats["njev"] <= 10
        steps.append(r.stats["nsteps"])
    assert 6 < steps[1] / steps[0] < 16  # 1000^(1/3) = 10
    every = lg.simulate(s, t, y0=X0, params=STIFF_CHAIN, method="rosw", rtol=1e-5, atol=1e-7, jac_every=1)
    assert every.stats["njev"] >= every.stats["nsteps"]
    dp = lg.simulate(s, t, y0=X0, params=STIFF_CHAIN, method="dopri5", rtol=1e-5, atol=1e-7)
    assert steps[0] * 5 < dp.stats["nsteps"]


def test_rosw_agrees_with_dopri5_on_double_pendulum(systems):
    """Nonlinear, state-dependent mass matrix: the Jacobian is re-evaluated as the motion needs."""
    s = systems("double_pendulum")
    t = np.linspace(0.0, 5.0, 501)
    y0 = [1.0, -0.5, 0.0, 0.0]
    ref = lg.simulate(s, t, y0=y0, method="dopri5", rtol=1e-11, atol=1e-13)
    r = lg.simulate(s, t, y0=y0, method="ros34pw2", rtol=1e-8, atol=1e-10)
    assert r.stats["method"] == "ros34pw2"
    assert np.max(np.abs(r.q - ref.q)) < 1e-6
    assert np.max(np.abs(r.outputs["y_tip"] - ref.outputs["y_tip"])) < 1e-6
    assert 1 < r.stats["njev"] < r.stats["nsteps"]  # reused, and refreshed when stale


def test_rosw_stiff_contact(systems):
    """The stiff contact model: rests at the static deflection, far fewer steps than DOPRI5."""
    s = systems("contact")
    t = np.linspace(0.0, 1.0, 1001)
    r = lg.simulate(s, t, y0=[0.3, 0.0], method="rosw", rtol=1e-6, atol=1e-9)
    exp = lg.simulate(s, t, y0=[0.3, 0.0], method="dopri5", rtol=1e-6, atol=1e-9)
    assert r.stats["nsteps"] * 5 < exp.stats["nsteps"]
    assert abs(r.q[0, -1] + 9.81 / 1.0e9) <= 1e-3 * 9.81 / 1.0e9


@pytest.mark.parametrize("kw, match", [
    ({"jac_every": 0}, r"jac_every must be a positive integer"),
    ({"jac_every": 2.5}, r"jac_every must be a positive integer"),
    ({"jac_every": True}, r"jac_every must be a positive integer"),
    ({"jac_tol": -1.0}, r"jac_tol must be a positive finite number"),
    ({"jac_tol": float("nan")}, r"jac_tol must be a positive finite number"),
    ({"jac_tol": "tight"}, r"jac_tol must be a positive number, got 'tight'"),
])
def test_rosw_bad_options(systems, kw, match):
    s = systems("chain")
    with pytest.raises(lg.SimulationError, match=match):
        lg.simulate(s, np.linspace(0.0, 1.0, 11), y0=X0, method="rosw", **kw)


def test_jacobian_options_refused_for_other_methods(systems):
    s = systems("chain")
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(lg.SimulationError, match=r"jac_every set the Jacobian reuse of method='rosw'; "
                                                 r"method='dopri5' does not reuse"):
        lg.simulate(s, t, y0=X0, method="dopri5", jac_every=10)
    with pytest.raises(lg.SimulationError, match=r"unknown method 'rosw2'; use one of .*ros34pw2.*rosw"):
        lg.simulate(s, t, y0=X0, method="rosw2")
