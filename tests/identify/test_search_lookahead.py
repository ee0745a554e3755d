"""The search beyond one greedy step (on EMPS): the linearised screen and the lookahead.

The record is EMPS-like and generated: a slow carriage (M = 95 kg, viscous Fv = 203.5 N s/m) with a
Coulomb friction (Fc = 20.4 N, smoothed tanh(v/1 mm/s)) and a constant load (OFF = -8 N on the
left-hand side, M q'' + Fv q' + Fc sign(q') + OFF = tau), driven by a digital PD position
controller (zero-order hold at 250 Hz) through a periodic trajectory of constant-speed segments
(0.04 to 0.125 m/s, two periods of 6.3 s); the drive force and the encoder position are recorded.
The declared model is M q'' + Fv q' = tau (examples/emps/emps.py).

A one-step search that refits only the candidates passing the linearised test takes
`asymmetric_damping` at `guide` (NRMSE 0.054: `asym*|v|` stands in for the offset on the moving
carriage) and then finds nothing: the offset's linearised test is just short (corrected p = 0.0014)
and it is never refitted.  The search now refits it (the screen), its refit in full wins (NRMSE
0.045), and the Coulomb friction follows.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lagrange_gen.identify import identify
from lagrange_gen.identify import search
from lagrange_gen.identify.trace import ALPHA

EMPS = Path(__file__).resolve().parents[2] / "examples" / "emps" / "emps.py"
TRUE = {"M": 95.0, "Fv": 203.5, "Fc": 20.4, "OFF": -8.0}


def emps_like(path: Path, *, OFF: float = TRUE["OFF"], fs: float = 250.0, periods: int = 2, noise: float = 1e-5,
              seed: int = 0) -> Path:
    """Write an EMPS-like closed-loop record (columns t, tau, qm) and return its path.

    Plant ``M q'' + Fv q' + Fc tanh(q'/v0) + OFF = tau`` (v0 = 1 mm/s), RK4 at 1 ms; controller
    ``tau = Kp (r - qm) + Kd (r' - q')`` held over each 1/fs, ``qm`` the position plus white noise.
    """
    M, Fv, Fc, v0, Kp, Kd, dt = TRUE["M"], TRUE["Fv"], TRUE["Fc"], 1e-3, 2.0e4, 1.5e3, 1e-3
    up = [(0.042, 0.3), (0.083, 0.9), (0.125, 1.2), (0.04, 0.6)]
    down = [(0.04, 0.3), (0.083, 0.6), (0.045, 0.3), (0.125, 1.1), (0.066, 0.3)]
    down.append((0.042, (sum(a * b for a, b in up) - sum(a * b for a, b in down)) / 0.042))
    T = sum(b for _, b in up + down)
    n = int(round(periods * T / dt))
    tt = np.arange(n) * dt
    vr = np.zeros(n)
    a = 0.0
    for _ in range(periods):
        for sgn, prof in ((1.0, up), (-1.0, down)):
            for lv, du in prof:
                vr[(tt >= a) & (tt < a + du)] = sgn * lv
                a += du
    vr = np.convolve(vr, np.ones(80) / 80, "same")  # 80 ms ramps
    rr = np.cumsum(vr) * dt
    rng = np.random.default_rng(seed)
    step = int(round(1.0 / (fs * dt)))
    q = v = tau = 0.0
    rows = []

    def f(v_):
        return (tau - Fv * v_ - Fc * np.tanh(v_ / v0) - OFF) / M

    for k in range(n):
        if k % step == 0:
            qm = q + noise * rng.standard_normal()
            tau = Kp * (rr[k] - qm) + Kd * (vr[k] - v)
            rows.append((tt[k], tau, qm))
        a1 = f(v)
        a2 = f(v + dt / 2 * a1)
        a3 = f(v + dt / 2 * a2)
        a4 = f(v + dt * a3)
        q += dt / 6 * (v + 2 * (v + dt / 2 * a1) + 2 * (v + dt / 2 * a2) + (v + dt * a3))
        v += dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    np.savetxt(path, np.array(rows), delimiter=",", header="t,tau,qm", comments="", fmt="%.10g")
    return path


def _quiet(_msg: str) -> None:
    pass


@pytest.fixture(scope="module")
def record(tmp_path_factory):
    return emps_like(tmp_path_factory.mktemp("emps_like") / "emps_like.csv")


def test_effective_bic_gap_closed_form():
    """n ln(RSS_b / RSS_a) + (k_b - k_a) ln n on the smaller effective sample size of the two refits."""
    class R:
        def __init__(self, rss, k):
            self.rss, self.n_params = rss, k

    class S:
        def __init__(self, n):
            self.refit = {"n_eff": n}

    a = (0.0, S(40.0), R(1.0, 5), None, {})
    b = (0.0, S(39.0), R(1.2, 6), None, {})
    gap, n = search.effective_bic_gap(a, b)
    assert n == 39.0
    assert gap == pytest.approx(39.0 * np.log(1.2) + np.log(39.0))
    assert search.effective_bic_gap(b, a)[0] == pytest.approx(-gap)


@pytest.mark.slow
def test_screen_finds_offset_then_friction(record, monkeypatch):
    """The search recovers the truth's two effects and values, with the screen and without it.

    Before the whitened linearised test, the one-step search without the screen (refits only of candidates passing the
    linearised test, counted on ~20 Bartlett-effective samples) took the ``asymmetric_damping``
    stand-in and stopped at NRMSE 0.054; the linearised test on the whitened residual
    (prediction error, corrected within each kind) now passes the friction itself, so the
    screen is no longer needed on this record."""
    monkeypatch.setattr(search, "SCREEN_ALPHA", ALPHA)  # the screen off: only passing candidates refitted
    greedy = identify(str(EMPS), [str(record)], intersample="zoh", max_effects=2, log=_quiet)
    assert [(s.scored.cand.kind, s.scored.cand.site) for s in greedy.steps] == [("constant_force", "q"),
                                                                               ("coulomb_friction", "guide")]
    assert greedy.after.nrmse_total < 1e-3
    monkeypatch.undo()
    o = identify(str(EMPS), [str(record)], intersample="zoh", log=_quiet)
    assert [(s.scored.cand.kind, s.scored.cand.site) for s in o.steps] == [("constant_force", "q"),
                                                                          ("coulomb_friction", "guide")]
    v = o.after.values
    assert v["M"] == pytest.approx(TRUE["M"], rel=0.01)
    assert v["Fv"] == pytest.approx(TRUE["Fv"], rel=0.01)
    assert o.steps[0].values["force"] == pytest.approx(-TRUE["OFF"], rel=0.01)  # a load +8 N along q
    assert o.steps[1].values["force"] == pytest.approx(TRUE["Fc"], rel=0.02)
    assert o.after.nrmse_total < 1e-3


@pytest.mark.slow
def test_lookahead_replaces_the_greedy_choice(record):
    """Two refits of round 1 looked ahead, the greedy (worse-pair) one first: the pair decides.

    ``asymmetric_damping`` at ``guide`` followed by its best next effect ends far above
    ``constant_force`` at ``q`` followed by ``coulomb_friction`` at ``guide`` in BIC, so the
    offset is chosen; the chosen branch's next round (the friction's refit) is returned for reuse.
    """
    model, free, _, setup = search.prepare(str(EMPS), [str(record)], None, "auto", intersample="zoh")
    before = search.fit(setup)
    declared = {n: float(setup.model.parameter_info[n].value) for n in free}
    st = search.SearchState(setup, before, before, free, declared, set(model.names),
                            float(setup.records[0].t[-1] - setup.records[0].t[0]))
    data = search.round_trials(st, 3, _quiet)
    by = {(t[1].cand.kind, t[1].cand.site): t for t in data.trials}
    asym, off = by[("asymmetric_damping", "guide")], by[("constant_force", "q")]
    chosen, br, nxt, ev = search.look_ahead(st, [asym, off], 3, _quiet)
    assert chosen is off
    assert [(s.scored.cand.kind, s.scored.cand.site) for s in br.steps] == [("constant_force", "q")]
    follow = search._order(br, nxt.trials)[0]
    assert (follow[1].cand.kind, follow[1].cand.site) == ("coulomb_friction", "guide")
    assert "the two-step choice replaces the greedy asymmetric_damping at guide" in ev
    assert "constant_force at q" in ev and "then coulomb_friction at guide" in ev
    assert st.steps == [] and st.current is before  # the search state itself is untouched


@pytest.mark.slow
def test_close_call_in_the_search(record, monkeypatch):
    """With every round-1 pair a close call, the search looks ahead, keeps the greedy offset (its pair
    with the friction has the lower BIC), says so in the evidence and reuses the branch's next round."""
    monkeypatch.setattr(search, "LOOKAHEAD_BIC", 1e9)
    msgs = []
    o = identify(str(EMPS), [str(record)], intersample="zoh", max_effects=2, log=msgs.append)
    assert [(s.scored.cand.kind, s.scored.cand.site) for s in o.steps] == [("constant_force", "q"),
                                                                          ("coulomb_friction", "guide")]
    ev = o.steps[0].scored.evidence
    assert "looked two effects ahead" in ev and "the greedy choice is kept" in ev
    assert "asymmetric_damping at guide" in ev and "then coulomb_friction at guide" in ev
    assert any(m.startswith("round 2: the scoring and refits of the lookahead") for m in msgs)
    assert sum(m.startswith("lookahead after") for m in msgs) > 0
    assert not any("looked two effects ahead" in m for m in msgs[msgs.index(next(
        m for m in msgs if m.startswith("round 2:"))):])  # no lookahead from the last round
    assert o.steps[1].values["force"] == pytest.approx(TRUE["Fc"], rel=0.02)
