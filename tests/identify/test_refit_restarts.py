"""Refits that run away (issue 22, session 6): a start where the simulation diverges is not a fit.

On the grid (``docs/closing_the_loop.md``, session 5) 7 of 102 refits ended at the blow-up residual
(NRMSE 10.0): e.g. ``jenkins_04``'s swap step refitted the round's Bouc-Wen at ``susp``
(``beta_gamma`` 85, ``beta_delta`` 548 1/m) from the model without the Jenkins element, whose
switched-off Bouc-Wen state starts at the element's deflection (-0.0105 m, its static part
included): beyond ``1 / (beta_delta - beta_gamma)`` = 0.0022 m, where the law's state grows without
bound on unloading; the simulation blew up at 0.056 s and the rival was judged on NRMSE 10.
Now (1) such a state starts at its kind's bound, (2) a refit whose start still diverges, or gains
nothing, is restarted from backtracked starts, and (3) one that diverges from every start fails
the ``fitted`` gate ("could not be fitted"), not the ``significant`` one.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import butter, lfilter, lsim

from lagrange_gen.identify import restart as rs
from lagrange_gen.identify.effects import KINDS, Candidate
from lagrange_gen.identify.fit import fit
from lagrange_gen.identify.gates import GATES, RefitContext, evaluate
from lagrange_gen.identify.search import prepare

from _holds import TRUE, model_file
from _records import write_record


def test_state_bounds_of_the_hysteresis_kinds():
    bw, jk = KINDS["bouc_wen"], KINDS["jenkins"]
    c = Candidate("bouc_wen", ("e",), {})
    assert bw.state_bound(c, {"beta_gamma": 84.88, "beta_delta": 547.67}) == pytest.approx(1 / (547.67 - 84.88))
    assert math.isinf(bw.state_bound(c, {"beta_gamma": 100.0, "beta_delta": 50.0}))  # bounded from any start
    assert math.isinf(bw.state_bound(c, {"beta_gamma": 50.0, "beta_delta": -120.0}))
    assert jk.state_bound(Candidate("jenkins", ("e",), {}), {"stiffness": 1e4, "slip_deflection": 2e-3}) == 2e-3
    assert math.isinf(KINDS["cubic_stiffness"].state_bound(Candidate("cubic_stiffness", ("e",), {}), {"k3": 1.0}))


@pytest.fixture(scope="module")
def msd(tmp_path_factory):
    """The force-driven mass on a spring and damper of ``_holds``, its superset on the numpy back end."""
    d = tmp_path_factory.mktemp("restart")
    n, dt = 1500, 0.005
    t = np.arange(n) * dt
    b, a = butter(2, 2 * 6.0 * dt)
    u = lfilter(b, a, np.random.default_rng(3).standard_normal(n))
    u = 10.0 * u / np.std(u)
    m, k, c = TRUE["M"], TRUE["k"], TRUE["c"]
    _, y, _ = lsim(([1.0], [m, c, k]), u, t)
    y = y + 0.01 * np.std(y) * np.random.default_rng(7).standard_normal(n)
    rec = write_record(d / "r.csv", {"t": t, "u": u, "pos": y})
    _, _, _, setup = prepare(str(model_file(d)), [str(rec)], None, "numpy")
    return setup, float(np.sqrt(np.mean(y ** 2)))


def _bouc_wen_start(setup, d_rms):
    bg, bd = 1.0 / d_rms, 4.0 / d_rms
    c = Candidate("bouc_wen", ("spring",), {"beta_gamma": bg, "beta_delta": bd, "d_rms": d_rms},
                  label="spring_boucwen", init={"alpha": 200.0, "beta_gamma": bg, "beta_delta": bd})
    st2 = setup.with_effect(c)
    start = {**TRUE, **{f"spring_boucwen_{k}": v for k, v in c.init.items()}}
    j = setup.sim.coord_names.index(f"{setup.superset.prefix}_boucwen_spring_s0")
    return c, st2, start, j, 1.0 / (bd - bg)


def test_a_state_started_beyond_its_bound_starts_at_it(msd):
    """The Bouc-Wen state started at 30 x its bound, on an unloading stroke (v s < 0): it ran away (every
    residual the blow-up stand-in, NRMSE 10); it now starts at the bound and the fit is finite."""
    setup, d_rms = msd
    c, st2, start, j, bound = _bouc_wen_start(setup, d_rms)
    assert st2.state_limits(start) == [(j, pytest.approx(bound))]
    n = setup.sim.n
    x0 = np.zeros(setup.sim.nx)
    x0[j] = -30.0 * bound
    x0[n + setup.sim.f_idx.index(setup.sim.coord_names.index("x"))] = 0.5  # moving up: unloading the state
    res = fit(st2, dict(start), max_nfev=3, x0_start=[x0])
    assert not res.diverged and res.nrmse_total < 1.0, res.nrmse_total


class _R:
    def __init__(self, rss, diverged=False):
        self.rss, self.diverged, self.x0 = rss, diverged, []


def test_a_diverged_refit_is_restarted_from_backtracked_starts(monkeypatch):
    """The refit from the estimate diverges; the backtracked start (amplitudes at 0.3, shape at the
    scoring's setting) does not, and is kept."""
    c = Candidate("bouc_wen", ("e",), {"beta_gamma": 10.0, "beta_delta": 5.0}, label="e_bw",
                  init={"alpha": 100.0, "beta_gamma": 10.0, "beta_delta": 5.0})
    start = {"k": 1.0, "e_bw_alpha": 100.0, "e_bw_beta_gamma": 3.0, "e_bw_beta_delta": 90.0}
    seen = []

    def fake_fit(setup, s, max_nfev=None, x0_start=None):
        seen.append(dict(s))
        return _R(0.5, diverged=s["e_bw_alpha"] > 50.0)

    monkeypatch.setattr(rs, "fit", fake_fit)
    logs = []
    got = rs.restart(None, c, start, _R(100.0, True), _R(1.0), {"k": 2.0}, 30, logs.append, "refit")
    assert not got.diverged and got.rss == 0.5
    assert seen == [{"k": 1.0, "e_bw_alpha": 30.0, "e_bw_beta_gamma": 10.0, "e_bw_beta_delta": 5.0}]
    assert "diverged" in logs[0] and "backtracked" in logs[0]
    # every start diverges: the last restart has the declared values, and the refit is reported unfitted
    seen.clear()
    monkeypatch.setattr(rs, "fit", lambda setup, s, max_nfev=None, x0_start=None: seen.append(dict(s)) or _R(1e9, True))
    logs.clear()
    got = rs.restart(None, c, start, _R(100.0, True), _R(1.0), {"k": 2.0}, 30, logs.append, "refit")
    assert got.diverged and len(seen) == len(rs.BACKTRACK) and seen[-1]["k"] == 2.0
    assert seen[-1]["e_bw_alpha"] == pytest.approx(rs.BACKTRACK[-1] * 100.0)
    assert "could not be fitted" in logs[-1]


def test_a_refit_that_gains_nothing_is_restarted():
    assert rs.needs_restart(_R(1.0), 1.0) and rs.needs_restart(_R(0.5, True), 1.0)
    assert not rs.needs_restart(_R(0.9), 1.0)


def test_a_diverged_refit_fails_the_fitted_gate_not_the_significant_one():
    cand = Candidate("jenkins", ("e",), {}, init={"stiffness": 5.0, "slip_deflection": 0.01})
    ctx = RefitContext(None, None, cand, _R(1e9, True), {"stiffness": 5.0, "slip_deflection": 0.01}, 10.0)
    ctx.stats = {"p": 1.0, "F": 0.0, "share": -1e4, "contribution": 1e3, "signal": 10.0}
    got = evaluate(ctx)
    assert GATES[0].name == "fitted"
    assert [(g.gate, g.passed) for g in got] == [("fitted", False)]
    assert "could not be fitted" in got[0].reason


def test_a_refit_that_only_gained_nothing_keeps_the_declared_parameters(monkeypatch):
    """A refit that gained nothing gets one restart, the declared parameters where they are; only where every
    start diverged does the last restart take the declared values."""
    c = Candidate("sensor_gain", ("qm",), {}, label="g", init={"dgain": 1e-3})
    seen = []
    monkeypatch.setattr(rs, "fit", lambda setup, s, max_nfev=None, x0_start=None: seen.append(dict(s)) or _R(1.0))
    rs.restart(None, c, {"M": 90.0, "g_dgain": 1e-3}, _R(1.0), _R(1.0), {"M": 95.0}, 30, lambda m: None, "refit")
    assert len(seen) == 1 and seen[0]["M"] == 90.0 and seen[0]["g_dgain"] == pytest.approx(rs.BACKTRACK[0] * 1e-3)
