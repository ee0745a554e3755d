"""The swap step: an effect chosen in its round is exchanged for a rival of its family at its site.

``pair_coulomb_friction_backlash`` of the grid (a wheelset): in round 1 a Bouc-Wen loop at ``sec_lat``
beat the backlash there (NRMSE 0.0529 against 0.0543) by also taking up part of the Coulomb friction
at ``prim_lat``; the friction came in round 2 and the Bouc-Wen stayed.  With the friction in the
model the backlash is compared again, on equal terms.  The fits and gates are stand-ins here: what is
tested is the decision and the bookkeeping of the search state.
"""
from __future__ import annotations

from types import SimpleNamespace

from lagrange_gen.identify import search, swap
from lagrange_gen.identify.effects import Candidate
from lagrange_gen.identify.trace import Scored


def _scored(kind: str, site: str, label: str) -> Scored:
    return Scored(Candidate(kind, (site,), {}, label=label), 0.5, 1e-20, True, "", refit={"family": 3})


class _Setup:
    def __init__(self, effects, bounds=None):
        self.effects, self.bounds = list(effects), dict(bounds or {})

    def without_effect(self, c):
        return _Setup([e for e in self.effects if e is not c])

    def with_effect(self, c, bounds=None):
        return _Setup(self.effects + [c], bounds)


class _Res:
    def __init__(self, kinds, rss, k):
        self.kinds, self.rss, self.n_params, self.nrmse_total = kinds, rss, k, rss ** 0.5
        self.values, self.x0, self.residual, self.diverged = {}, [], None, False

    def bic(self):
        return 1000.0 * self.rss + 10.0 * self.n_params


def _state(monkeypatch, rss_backlash: float, rss_without: float = 2.0):
    bw, fr, bl = (_scored("bouc_wen", "sec_lat", "sec_lat_bw"), _scored("stribeck_friction", "prim_lat", "p_st"),
                  _scored("backlash", "sec_lat", "sec_lat_bl"))
    table = {("stribeck_friction",): (rss_without, 6), ("stribeck_friction", "backlash"): (rss_backlash, 7)}

    def fake_fit(setup, start=None, max_nfev=None, x0_start=None):
        kinds = tuple(c.kind for c in setup.effects)
        rss, k = table[kinds]
        return _Res(kinds, rss, k)

    monkeypatch.setattr(swap, "fit", fake_fit)
    monkeypatch.setattr(swap, "noise_rss", lambda setup, r: (0.1, {}))
    final = _Res(("bouc_wen", "stribeck_friction"), 0.254, 10)
    setup = _Setup([bw.cand, fr.cand])
    st = search.SearchState(setup, final, final, [], {}, {"sec_lat_bw", "p_st"}, 10.0)
    st.steps = [search.Step(bw, final, {}, 0.0, 0.0, rivals=[(bl, {"sec_lat_bl_gap": 0.38})]),
                search.Step(fr, final, {}, 0.0, 0.0)]
    return st, bw, bl


def test_rival_swapped_in_when_it_explains_the_records_better(monkeypatch):
    st, bw, bl = _state(monkeypatch, rss_backlash=0.252)  # BIC 252 + 70 = 322 against 254 + 100 = 354
    judged = []

    def judge(sub, s, r2, n, noise, log, bounds=None):
        judged.append((s.cand.kind, [c.kind for c in sub.setup.effects], sub.current.kinds, n))
        return True, {"gap": 0.38}

    ev = swap.swap_stand_ins(st, judge, lambda m: None)
    assert judged == [("backlash", ["stribeck_friction"], ("stribeck_friction",), 3)]  # added last, family of 3
    assert [s.scored.cand.kind for s in st.steps] == ["backlash", "stribeck_friction"]
    assert [c.kind for c in st.setup.effects] == ["stribeck_friction", "backlash"]
    assert st.current.kinds == ("stribeck_friction", "backlash") and st.steps[0].values == {"gap": 0.38}
    assert "sec_lat_bl" in st.taken
    assert len(ev) == 1 and "swapped in for bouc_wen at sec_lat" in ev[0]
    assert "swapped in for bouc_wen at sec_lat" in st.steps[0].scored.evidence


def test_no_swap_within_the_margin_or_through_a_failed_gate(monkeypatch):
    st, bw, bl = _state(monkeypatch, rss_backlash=0.283)  # BIC 283 + 70 = 353: 1 below, within SWAP_BIC
    assert swap.swap_stand_ins(st, lambda *a, **k: (True, {}), lambda m: None) == []
    assert st.steps[0].scored is bw and [c.kind for c in st.setup.effects] == ["bouc_wen", "stribeck_friction"]
    st, bw, bl = _state(monkeypatch, rss_backlash=0.2)
    assert swap.swap_stand_ins(st, lambda *a, **k: (False, {}), lambda m: None) == []
    assert st.steps[0].scored is bw


def test_round_records_the_rivals_of_the_chosen_effect(monkeypatch):
    """search_round stores the same-family, same-site refits that passed every gate as the step's rivals."""
    bw, bl = _scored("bouc_wen", "sec_lat", "a"), _scored("backlash", "sec_lat", "b")
    gain, cubic_far = _scored("sensor_gain", "acc_frame", "c"), _scored("cubic_stiffness", "prim_lat", "d")
    res = {id(bw): _Res((), 0.30, 5), id(bl): _Res((), 0.31, 5), id(gain): _Res((), 0.5, 5),
           id(cubic_far): _Res((), 0.4, 5)}
    for s in (bw, bl, gain, cubic_far):
        s.refit = {"n_eff": 10.0}
    trials = [(res[id(s)].bic(), s, res[id(s)], _Setup([s.cand]), {}) for s in (bw, bl, gain, cubic_far)]
    cur = _Res((), 1.0, 4)
    st = search.SearchState(_Setup([]), cur, cur, [], {}, set(), 10.0)
    st.setup.model = SimpleNamespace(elements={}, q=[], outputs={})
    st.next_round = search.RoundData([bw, bl, gain, cubic_far], None, trials)
    monkeypatch.setattr(search, "accept", lambda st_, t, log: st_.steps.append(search.Step(t[1], t[2], {}, 0, 0)))
    monkeypatch.setattr(search, "LOOKAHEAD_WIDTH", 1)
    assert search.search_round(st, 1, 3, lambda m: None)
    assert [(r[0].cand.kind, r[0].cand.site) for r in st.steps[0].rivals] == [("backlash", "sec_lat")]


def test_no_rival_refitted_when_the_model_without_the_effect_diverges(monkeypatch):
    """``pair_asymmetric_damping_jenkins`` (session 6): the model without the clearance at sec1 diverged
    (NRMSE 10) and its rival, a cubic spring, diverged from every start after it: three wasted refits."""
    st, bw, bl = _state(monkeypatch, rss_backlash=0.2)
    calls = []
    orig = swap.fit

    def fit(setup, start=None, max_nfev=None, x0_start=None):
        calls.append(tuple(c.kind for c in setup.effects))
        r = orig(setup, start, max_nfev, x0_start)
        r.diverged = r.kinds == ("stribeck_friction",)
        return r

    monkeypatch.setattr(swap, "fit", fit)
    logs = []
    assert swap.swap_stand_ins(st, lambda *a, **k: (True, {}), logs.append) == []
    assert calls == [("stribeck_friction",)] and st.steps[0].scored is bw
    assert any("diverges" in m and "not refitted" in m for m in logs)


def test_stand_in_removed_when_the_model_without_it_explains_the_records_better(monkeypatch):
    """``pair_input_delay_cubic_stiffness`` of the grid (a drive): a Bouc-Wen loop at ``shaft`` won round 1
    on a residual holding a cubic spring and an input delay; with both in, the model without the loop had
    a BIC 36 units lower, but the swap step only tried its rivals (both worse), so it stayed."""
    st, bw, bl = _state(monkeypatch, rss_backlash=0.5, rss_without=0.25)  # without: 250 + 60 = 310 < 354 - 2
    judged, logs = [], []
    ev = swap.swap_stand_ins(st, lambda *a, **k: judged.append(a) or (True, {}), logs.append)
    assert judged == []  # no rival refitted or judged
    assert [s.scored.cand.kind for s in st.steps] == ["stribeck_friction"]
    assert [c.kind for c in st.setup.effects] == ["stribeck_friction"] and st.current.kinds == ("stribeck_friction",)
    assert len(ev) == 1 and "bouc_wen at sec_lat removed" in ev[0]
    st, bw, bl = _state(monkeypatch, rss_backlash=0.283, rss_without=0.295)  # 295 + 60 = 355: not lower, it stays
    assert swap.swap_stand_ins(st, lambda *a, **k: (True, {}), lambda m: None) == []
    assert [s.scored.cand.kind for s in st.steps] == ["bouc_wen", "stribeck_friction"]
