"""Run-time checks: impossible tolerances, epoch times, negative
steps, an environment variable against an explicit argument, and explicit constraints driven
through a singular configuration (rows of docs/bad_inputs.md)."""
from __future__ import annotations

import warnings

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen.runtime.reference import ReferenceSystem


# ------------------------------------------------------------------ tolerances and epoch times
@pytest.mark.parametrize("rtol", [10.0, 1.0, 1e-300, 0.0, float("nan"), float("inf")])
def test_impossible_rtol_is_refused(systems, rtol):
    s = systems("oscillator")
    t = np.linspace(0.0, 1.0, 101)
    with pytest.raises(lg.SimulationError, match="rtol"):
        lg.simulate(s, t, inputs={"w": np.zeros(t.size)}, rtol=rtol)


@pytest.mark.parametrize("atol", [0.0, -1e-8, float("nan"), float("inf")])
def test_bad_atol_is_refused(systems, atol):
    s = systems("oscillator")
    t = np.linspace(0.0, 1.0, 101)
    with pytest.raises(lg.SimulationError, match="atol"):
        lg.simulate(s, t, inputs={"w": np.zeros(t.size)}, atol=atol)


@pytest.mark.parametrize("method", ["dopri5", "rosenbrock", "rk4", "exact"])
def test_epoch_times_integrate_in_t_minus_t0(systems, method):
    """t ~ 1.7e9 s (a Unix time stamp): the run equals the same run from t = 0, at the user's times."""
    s = systems("oscillator")
    rel = np.linspace(0.0, 2.0, 2001)
    t = 1.7e9 + rel
    w = 0.01 * np.sin(2 * np.pi * 1.5 * rel)
    epoch = lg.simulate(s, t, inputs={"w": w}, y0=[0.01, 0.0], method=method)
    ref = lg.simulate(s, rel, inputs={"w": w}, y0=[0.01, 0.0], method=method)
    assert epoch.t is not None and np.array_equal(epoch.t, t)
    scale = np.max(np.abs(ref.q))
    # the epoch times themselves are rounded to 2.4e-7 s: the runs agree to that (and the tolerances)
    assert np.max(np.abs(epoch.q - ref.q)) <= 2e-4 * scale
    assert np.max(np.abs(epoch.outputs["acc"] - ref.outputs["acc"])) <= 2e-3 * np.max(np.abs(ref.outputs["acc"]))


@pytest.mark.slow
def test_explicit_time_model_is_not_shifted():  # t itself in the equations
    m = lg.Model("lg_forced_t")
    t = m.t
    mass, k = m.parameters(mass=1.0, k=100.0)
    x = m.coordinates("x")
    m.kinetic_energy = mass * x.diff(t) ** 2 / 2
    m.potential_energy = k * x ** 2 / 2
    m.load("drive", along=x, force=sp.sin(3 * t))
    s = lg.build(lg.derive(m))
    tt = np.linspace(1.0, 3.0, 801)
    r = lg.simulate(s, tt, rtol=1e-10, atol=1e-12)
    # exact: x'' + 100 x = sin 3t from rest at t = 1
    ref = ReferenceSystem(s.eom).simulate(tt, rtol=1e-11, atol=1e-13)[0]
    assert np.max(np.abs(r.q - ref)) <= 1e-7


# ------------------------------------------------------------------ step options
@pytest.mark.parametrize("option", ["max_step", "first_step", "dt"])
@pytest.mark.parametrize("value", [-1e-3, 0.0, float("nan")])
def test_negative_step_options_are_refused(systems, option, value):
    s = systems("oscillator")
    t = np.linspace(0.0, 1.0, 101)
    with pytest.raises(lg.SimulationError, match=option):
        lg.simulate(s, t, inputs={"w": np.zeros(t.size)}, method="rk4" if option == "dt" else "dopri5",
                    **{option: value})


def test_max_steps_must_be_positive(systems):
    s = systems("oscillator")
    t = np.linspace(0.0, 1.0, 101)
    with pytest.raises(lg.SimulationError, match="max_steps"):
        lg.simulate(s, t, inputs={"w": np.zeros(t.size)}, max_steps=-5)


# ------------------------------------------------------------------ an explicit argument wins over the environment
def test_explicit_backend_wins_over_the_environment(monkeypatch, eoms):
    from lagrange_gen.identify.sim import Simulator

    monkeypatch.setenv("LAGRANGE_GEN_FIT_BACKEND", "compiled")
    assert Simulator(eoms("oscillator"), backend="numpy").backend == "numpy"
    monkeypatch.setenv("LAGRANGE_GEN_FIT_BACKEND", "numpy")
    assert Simulator(eoms("oscillator"), backend="auto").backend == "numpy"  # "auto" defers to it
    monkeypatch.setenv("LAGRANGE_GEN_FIT_BACKEND", "fortran")
    with pytest.raises(lg.SimulationError, match="LAGRANGE_GEN_FIT_BACKEND"):
        Simulator(eoms("oscillator"))
    with pytest.raises(lg.SimulationError, match="unknown back end"):
        Simulator(eoms("oscillator"), backend="gpu")


# ------------------------------------------------------------------ explicit constraints through a singular configuration
def sqrt_pendulum() -> lg.Model:
    """A pendulum written as constrain(q1, sqrt(L**2 - q2**2)): q1 the depth below the pivot."""
    m = lg.Model("lg_sqrt_pendulum")
    t = m.t
    mass, L, g = m.parameters(mass=1.0, L=1.0, g=9.81)
    q1, q2 = m.coordinates("q1 q2")
    m.constrain(q1, sp.sqrt(L ** 2 - q2 ** 2))
    m.kinetic_energy = mass * (q1.diff(t) ** 2 + q2.diff(t) ** 2) / 2
    m.potential_energy = -mass * g * q1
    return m


def four_bar() -> lg.Model:
    """A four-bar whose rocker angle is written with atan2/acos of the crank angle; coupler and
    rocker fall in line (dead centre) at th = 1.889."""
    m = lg.Model("lg_four_bar")
    t = m.t
    a, b, c, d, Ic, Ir = m.parameters(a=1.0, b=1.5, c=1.0, d=2.0, Ic=1.0, Ir=1.0)
    th, psi = m.coordinates("th psi")
    rx, ry = a * sp.cos(th) - d, a * sp.sin(th)
    s2 = rx ** 2 + ry ** 2
    m.constrain(psi, sp.atan2(ry, rx) - sp.acos((c ** 2 + s2 - b ** 2) / (2 * c * sp.sqrt(s2))))
    m.kinetic_energy = (Ic * th.diff(t) ** 2 + Ir * psi.diff(t) ** 2) / 2
    return m


@pytest.fixture(scope="module")
def singular_systems():
    return {"sqrt": lg.build(lg.derive(sqrt_pendulum())), "four_bar": lg.build(lg.derive(four_bar()))}


@pytest.mark.slow
@pytest.mark.parametrize("method", ["dopri5", "rosenbrock", "rk4"])
def test_sqrt_pendulum_over_the_top_is_stopped(singular_systems, method):
    """Fast enough to swing past horizontal: the sqrt branch bounces off q2 = L; the run is stopped."""
    s = singular_systems["sqrt"]
    t = np.linspace(0.0, 3.0, 3001)
    with pytest.raises(lg.SimulationError, match=r"constraint on 'q1' at t = .*sqrt\(L\*\*2 - q2\*\*2\).*q2 = "):
        lg.simulate(s, t, y0=[0.0, 6.0], method=method)


@pytest.mark.slow
def test_sqrt_pendulum_below_horizontal_runs(singular_systems):  # no false alarm
    s = singular_systems["sqrt"]
    t = np.linspace(0.0, 3.0, 3001)
    r = lg.simulate(s, t, y0=[0.95, 0.0])
    assert np.max(np.abs(r.q[0])) == pytest.approx(0.95, rel=1e-4)  # energy kept, swings to +-0.95


@pytest.mark.slow
@pytest.mark.parametrize("method", ["dopri5", "rosenbrock"])
def test_four_bar_at_dead_centre_is_stopped(singular_systems, method):
    """Driven into the dead centre, the acos branch stalls the crank; the run is stopped there."""
    s = singular_systems["four_bar"]
    t = np.linspace(0.0, 5.0, 2001)
    with pytest.raises(lg.SimulationError, match=r"constraint on 'psi' at t = .*acos.*must lie in \[-1, 1\].*th = "):
        lg.simulate(s, t, y0=[0.0, 2.0], method=method)


@pytest.mark.slow
def test_four_bar_short_of_dead_centre_runs(singular_systems):  # no false alarm
    s = singular_systems["four_bar"]
    t = np.linspace(0.0, 5.0, 2001)
    r = lg.simulate(s, t, y0=[0.0, 0.3])
    assert np.all(np.isfinite(r.q)) and r.q[0].max() < 1.8


@pytest.mark.slow
@pytest.mark.parametrize("key, y0, where", [("sqrt", [0.0, 6.0], "q1"), ("four_bar", [0.0, 2.0], "psi")])
def test_numpy_reference_stops_too(singular_systems, key, y0, where):
    eom = singular_systems[key].eom
    t = np.linspace(0.0, 3.0, 1501)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy's divide-by-zero at the edge itself
        with pytest.raises(lg.SimulationError, match=f"constraint on '{where}'"):
            ReferenceSystem(eom).simulate(t, y0=y0)


def test_domain_check_catches_a_touch_between_samples_and_a_crossing():
    """The post-run check on a given trajectory: q2 = sin(w t) touches L = 1 between two output
    times (the parabola through the samples finds it); a trajectory past q2 = L (NaN) is caught;
    one that stays at 0.9 L is not."""
    from lagrange_gen.derivation.constraints import check_constraint_domains

    eom = lg.derive(sqrt_pendulum())
    p = np.array(eom.parameter_vector())
    t = np.linspace(0.0, 1.0, 11)
    W = np.zeros((t.size, 0))
    touch = np.sin(np.pi / 2 * (t - 0.03) / 0.53)[None, :]  # peak 1 at t = 0.56, between samples
    assert touch.max() < 1 - 1e-3  # no sample is near the edge itself
    with pytest.raises(lg.SimulationError, match=r"constraint on 'q1' at t = 0\.6"):
        check_constraint_domains(eom, t, touch, p, W)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        with pytest.raises(lg.SimulationError, match=r"constraint on 'q1' at t = 0\.5 s"):
            check_constraint_domains(eom, t, np.linspace(0.5, 1.5, 11)[None, :], p, W)
    check_constraint_domains(eom, t, 0.9 * touch, p, W)  # well inside: no error


@pytest.mark.parametrize("power, watched", [(sp.Rational(1, 2), True), (0.5, True), (1.5, True), (2.0, False),
                                            (sp.Rational(1, 3), False), (3, False)])
def test_float_and_rational_roots_are_watched(power, watched):  # `**0.5` is a square root too
    from lagrange_gen.derivation.constraints import _conditions_of

    x, L = sp.symbols("x L")
    conds = _conditions_of("q1", (L ** 2 - x ** 2) ** power)
    assert any(">= 0" in c.what for c in conds) is watched, [c.what for c in conds]
