"""The optimiser of ``fit`` stops at the noise, not at the rounding level (issue 22: the grid's cost).

scipy's trust-region ``ftol`` test needs the step's actual/predicted ratio above 0.25, which the
finite-difference Jacobian denies near the optimum; its fits went on for 10-20 evaluations at cost
changes of 1e-13.  ``fit`` stops once the last step and the Gauss-Newton step both change the BIC
by less than ``STOP_BIC`` (:func:`lagrange_gen.identify.fit.gain_below_noise`).
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter, lfilter

import lagrange_gen as lg
import lagrange_gen.identify.fit as fit_mod
from lagrange_gen.identify.data import Record
from lagrange_gen.identify.fit import Setup, fit, gain_below_noise

MODEL = '''"""A pitching body on two springs over a wheel mass: the outputs do not see the pitch."""
from lagrange_gen import Model
model = Model("osc2stop")
t = model.t
m1, m2, J1, L = model.parameters(m1=100.0, m2=20.0, J1=30.0, L=0.7)
k1 = model.parameter("k1", 2.0e4, free=True)
c1 = model.parameter("c1", 200.0, free=True)
k2 = model.parameter("k2", 2.0e4, free=True)
c2 = model.parameter("c2", 100.0, free=True)
x1, th, x2 = model.coordinates("x1 th x2")
w = model.input("w")
model.kinetic_energy = (m1*x1.diff(t)**2 + J1*th.diff(t)**2 + m2*x2.diff(t)**2)/2
model.element("front", deflection=x1 + L*th - x2, stiffness=k1, damping=c1)
model.element("rear", deflection=x1 - L*th - x2, stiffness=k1, damping=c1)
model.element("tyre", deflection=x2 - w, stiffness=k2, damping=c2)
model.output("acc1", x1.diff(t, 2))
model.output("defl", x1 - x2)
'''


def _linear(n=400, p=4, seed=0):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, p))
    b = A @ rng.standard_normal(p) + 0.1 * rng.standard_normal(n)
    z = np.linalg.lstsq(A, b, rcond=None)[0]
    return A, b, z


def test_a_linear_problem_at_its_optimum_is_converged_and_far_from_it_is_not():
    A, b, z = _linear()
    r = A @ z - b
    inf = np.full(z.size, np.inf)
    c = 0.5 * float(r @ r)
    assert gain_below_noise(r, A, z, -inf, inf, c)
    assert not gain_below_noise(r, A, z, -inf, inf, None)  # no step taken yet
    assert not gain_below_noise(r, A, z, -inf, inf, 1.01 * c)  # the last step gained 10 BIC units
    z1 = z + 0.05
    assert not gain_below_noise(A @ z1 - b, A, z1, -inf, inf, 0.5 * float((A @ z1 - b) @ (A @ z1 - b)))


def test_a_column_of_rounding_noise_does_not_hold_the_fit_open():
    # an initial state the outputs do not see: its finite-difference column is rounding noise, which
    # "explains" a chi-square share of the residual by chance
    A, b, z = _linear()
    r = A @ z - b
    noise = 1e-10 * np.random.default_rng(3).standard_normal((r.size, 1))
    J = np.hstack([A, noise])
    zz = np.append(z, 0.0)
    inf = np.full(zz.size, np.inf)
    c = 0.5 * float(r @ r)
    assert gain_below_noise(r, J, zz, -inf, inf, c)
    fit_mod_floor = fit_mod.FLOOR_COL
    try:
        fit_mod.FLOOR_COL = 0.0  # the column kept: it holds the test open
        assert not gain_below_noise(r, J, zz, -inf, inf, c)
    finally:
        fit_mod.FLOOR_COL = fit_mod_floor


def test_a_variable_near_a_bound_leaves_the_stop_to_the_optimiser():
    A, b, z = _linear()
    r = A @ z - b
    c = 0.5 * float(r @ r)
    lo = np.full(z.size, -np.inf)
    hi = np.full(z.size, np.inf)
    lo[1] = z[1] - 1e-3  # within BOUND_ZONE of the variable
    assert not gain_below_noise(r, A, z, lo, hi, c)
    lo[1] = z[1] - 1.0
    assert gain_below_noise(r, A, z, lo, hi, c)


@pytest.fixture(scope="module")
def osc2(tmp_path_factory):
    mp = tmp_path_factory.mktemp("stop") / "osc2stop.py"
    mp.write_text(MODEL)
    model = lg.load_model(mp)
    n, dt = 1500, 0.002
    t = np.arange(n) * dt
    rng = np.random.default_rng(5)
    bb, aa = butter(2, 0.04)
    w = lfilter(bb, aa, rng.standard_normal(n)) * 0.02
    rec = Record("gen", t, {"w": w}, {c: np.zeros(n) for c in model.outputs})
    setup = Setup.create(model, [rec], ["k1", "c1", "k2", "c2"], backend="numpy")
    p = setup.vector({"k1": 1.75e4, "c1": 150.0})
    o = setup.sim.simulate_batch(setup.trials[0], p[:, None], np.zeros((setup.sim.nx, 1)))
    meas = {}
    for i, c in enumerate(setup.sim.output_names):
        y = o["outputs"][i, 0]
        meas[c] = y + 0.02 * np.std(y) * rng.standard_normal(n)
    rec = Record("gen", t, {"w": w}, meas)
    return Setup.create(model, [rec], ["k1", "c1", "k2", "c2"], backend="numpy")


@pytest.mark.slow  # two fits
def test_fit_stops_at_the_noise_with_the_optimum_of_the_full_run(osc2, monkeypatch):
    quick = fit(osc2, max_nfev=60)
    monkeypatch.setattr(fit_mod, "STOP_BIC", 0.0)  # the optimiser's own tolerances (the former stop)
    full = fit(osc2, max_nfev=60)
    assert quick.nfev < full.nfev, (quick.nfev, full.nfev)
    assert quick.converged and quick.status == 2
    n = quick.residual.size
    assert abs(n * (quick.rss - full.rss) / full.rss) < 1e-2  # the same BIC to 0.01
    for k in ("k1", "c1", "k2", "c2"):
        assert abs(quick.values[k] - full.values[k]) < 0.05 * full.se[k], k


@pytest.mark.slow  # one fit
def test_initial_states_the_outputs_do_not_see_keep_their_start(osc2):
    """The pitch's initial angle and rate have Jacobian columns at the differences' rounding level
    (1e-8 against 3-190 for the others): the optimiser moves them chasing that noise, and a drifted
    start would be the one the screen scores candidates from. They keep their start (0)."""
    res = fit(osc2, max_nfev=60)
    coords = list(osc2.sim.coord_names)
    assert osc2.sim.nx == 2 * len(coords)  # no half DOF: the states are the coordinates, then their rates
    names = coords + [f"{c}_dot" for c in coords]
    norms = np.linalg.norm(res.jac, axis=0)
    nth = len(osc2.free)
    for s in ("th", "th_dot"):
        j = names.index(s)
        assert norms[nth + j] < 1e-6 * norms.max(), s
        assert res.x0[0][j] == 0.0, (s, res.x0[0][j])
    assert res.x0[0][names.index("x2_dot")] != 0.0  # an observed state is estimated


def _counting(setup, monkeypatch):
    """Count the RK4 sub-step samples ``fit`` simulates on ``setup`` (sub-steps x samples x runs)."""
    work = [0.0]
    real = setup.sim.simulate_batch

    def counted(trial, P, X0, sub=None, signals=True):
        s = sub if sub is not None else min(setup.sim.substeps(trial, np.asarray(P)[:, 0]), fit_mod.MAX_SUBSTEPS)
        work[0] += trial.t.size * s * np.asarray(P).shape[1]
        return real(trial, P, X0, sub=sub, signals=signals)

    monkeypatch.setattr(setup.sim, "simulate_batch", counted)
    return work


@pytest.mark.slow  # three fits
def test_a_fit_whose_equations_stiffen_stops_on_its_simulation_budget(osc2, monkeypatch):
    """A trial that drives the equations stiff (a smoothed friction's ``v0`` towards zero) costs its
    evaluations times the sub-steps it asks for: 192 per sample ran one polish for over an hour
    (issue 22, session 9).  The work is bounded by the evaluation budget at
    ``max(WORK_FACTOR * s_ref, WORK_MIN_SUBSTEPS)`` sub-steps; a fit within that is never stopped."""
    start = {"k2": 1.5e7}  # a tyre 750 times too stiff: 3 sub-steps per sample at the start, 1 declared
    assert fit_mod.reference_substeps(osc2) == 1
    p = osc2.vector(start)
    assert osc2.sim.substeps(osc2.trials[0], p) >= 3
    work = _counting(osc2, monkeypatch)
    free = fit(osc2, dict(start), max_nfev=12)  # default budget: 16 sub-steps, never reached here
    assert "simulation budget" not in free.message
    monkeypatch.setattr(fit_mod, "WORK_MIN_SUBSTEPS", 0)
    monkeypatch.setattr(fit_mod, "WORK_FACTOR", 1)  # budget at the declared model's single sub-step
    work[0] = 0.0
    capped = fit(osc2, dict(start), max_nfev=12)
    assert not capped.converged and "simulation budget" in capped.message, capped.message
    ncol = 1 + len(osc2.free) + osc2.estimated_states().size
    budget = 12 * ncol * osc2.n_samples * 1
    # the budget is checked where the optimiser asks for a Jacobian: at most one evaluation and one
    # Jacobian at the stiffest sub-steps past it, and the result's own final run
    assert work[0] <= budget + 3 * ncol * osc2.n_samples * 3, (work[0], budget)
    assert capped.rss <= fit(osc2, dict(start), max_nfev=1).rss  # its last accepted point, not a trial step
