"""The search refits the other kinds of the best refit's family at its site (stand-ins at the truth's site).

On the round-robin part of the detection grid the first-order screen ranked a stand-in of the
same family above the truth at the truth's own site, and the truth was never refitted: a clearance
for a cubic spring (``pair_bouc_wen_cubic_stiffness``), a Bouc-Wen loop for a Jenkins element
(``pair_asymmetric_damping_jenkins``) and for a backlash (``pair_coulomb_friction_backlash``).
These tests pin the rule without a simulation: the screen, the refits and the gates are replaced by
stand-ins, so what is checked is which candidates the round refits.
"""
from __future__ import annotations

from types import SimpleNamespace

from lagrange_gen.identify import search, sites
from lagrange_gen.identify.effects import KINDS, Candidate
from lagrange_gen.identify.trace import Scored


def _scored(kind: str, site: str, score: float, p: float = 1e-20, physical: bool = True) -> Scored:
    return Scored(Candidate(kind, (site,), {}), score, p, physical, "")


def _quiet(_m: str) -> None:
    pass


class _Res:
    """A refit's outcome as ``round_trials`` reads it: the BIC from the RSS and the parameter count."""

    def __init__(self, r: float, k: int):
        self.rss, self.n_params, self.residual = r, k, None

    def bic(self) -> float:
        return 1000.0 * self.rss + self.n_params


def _one_round(monkeypatch, scored: list, rss: dict):
    """``search.round_trials`` with refit_top = 1 on the screen's ``scored``, each refit ending at ``rss``
    of its (kind, site); every gate passed. Returns the state, the round's data and the refits in order."""
    refits = []

    def refit(st, s, log):
        refits.append((s.cand.kind, s.cand.site))
        return _Res(rss[refits[-1]], 5), SimpleNamespace(bounds={})

    monkeypatch.setattr(search, "polish", lambda st, log: None)
    monkeypatch.setattr(search, "score_candidates", lambda setup, cur, taken, log=None: (list(scored), None))
    monkeypatch.setattr(search, "noise_rss", lambda setup, r: (0.0, {}))
    monkeypatch.setattr(search, "refit_candidate", refit)
    monkeypatch.setattr(search, "judge", lambda st, s, res2, n, noise, log, b=None: (True, {}))
    st = SimpleNamespace(setup=SimpleNamespace(model=SimpleNamespace(elements={}, q=[], outputs={})),
                         current=_Res(1.0, 4), taken=set())
    return st, search.round_trials(st, 1, _quiet), refits


def test_families_of_the_element_kinds():
    """Restoring laws of the deflection and dissipative laws of the rate; loads and sensors have none."""
    fam = {n: k.family for n, k in KINDS.items()}
    assert {n for n, f in fam.items() if f == "restoring"} == {"cubic_stiffness", "clearance", "backlash",
                                                              "bouc_wen", "jenkins"}
    assert {n for n, f in fam.items() if f == "dissipative"} == {"coulomb_friction", "stribeck_friction",
                                                                "quadratic_damping", "asymmetric_damping"}
    assert all(fam[n] == "" for n in ("constant_force", "harmonic_force", "sensor_offset", "sensor_gain",
                                      "input_delay", "flexible_mode"))


def test_site_alternatives_same_family_same_site_only():
    best = _scored("clearance", "prim1", 0.26)
    cubic = _scored("cubic_stiffness", "prim1", 0.09)
    jenkins = _scored("jenkins", "prim1", 0.05, p=0.3)  # not significant at first order: refitted all the same
    wrong_sign = _scored("backlash", "prim1", 0.04, physical=False)  # no start for a refit
    other_site = _scored("cubic_stiffness", "prim3", 0.11)
    other_family = _scored("coulomb_friction", "prim1", 0.2)
    load = _scored("constant_force", "z_c", 0.3)
    refitted = _scored("bouc_wen", "prim1", 0.3)
    scored = [refitted, load, best, other_family, other_site, cubic, jenkins, wrong_sign]
    alts = search.site_alternatives(best, scored, [refitted, best])
    assert [(s.cand.kind, s.cand.site) for s in alts] == [("cubic_stiffness", "prim1"), ("jenkins", "prim1")]
    assert search.site_alternatives(load, scored, [load]) == []  # a load has no family


def test_round_refits_the_family_at_the_best_site(monkeypatch):
    """refit_top = 1 refits the clearance, then the cubic and the Jenkins at its site; the cubic wins."""
    scored = [_scored("clearance", "prim1", 0.26), _scored("bouc_wen", "prim3", 0.25),
              _scored("cubic_stiffness", "prim3", 0.11), _scored("cubic_stiffness", "prim1", 0.09),
              _scored("coulomb_friction", "prim1", 0.2), _scored("jenkins", "prim1", 0.05)]
    rss = {("clearance", "prim1"): 0.5, ("cubic_stiffness", "prim1"): 0.2, ("jenkins", "prim1"): 0.6,
           ("bouc_wen", "prim3"): 0.7}
    st, data, refits = _one_round(monkeypatch, scored, rss)
    # the Bouc-Wen at prim3 scores within SITE_FACTOR of the clearance: its site is refitted too (the site rule)
    assert refits == [("clearance", "prim1"), ("bouc_wen", "prim3"), ("cubic_stiffness", "prim1"), ("jenkins", "prim1")]
    best = search._order(st, data.trials)[0]
    assert (best[1].cand.kind, best[1].cand.site) == ("cubic_stiffness", "prim1")
    assert "as an alternative of clearance at its site" in best[1].evidence


def test_other_sites_when_the_scores_do_not_rank_the_sites():
    """``pair_bouc_wen_jenkins`` (session 5): the Bouc-Wen at prim3 (0.361) won round 1 with no rival at the
    truth's prim1, where a Stribeck friction scored 0.358.  The rival sites within SITE_FACTOR (not yet
    refitted, at most MAX_OTHER_SITES, best first) get the winner's kind refitted, else its family's best."""
    best = _scored("bouc_wen", "prim3", 0.361)
    prim4 = _scored("bouc_wen", "prim4", 0.355)  # refitted in the round already: its site is covered
    st1, bw1 = _scored("stribeck_friction", "prim1", 0.358), _scored("bouc_wen", "prim1", 0.05)
    st2, cl2 = _scored("stribeck_friction", "prim2", 0.348), _scored("clearance", "prim2", 0.19)
    far = _scored("coulomb_friction", "sec1", 0.2)  # below the factor
    sec2 = _scored("stribeck_friction", "sec2", 0.34)  # a third rival site: beyond the bound
    shared = Scored(Candidate("stribeck_friction", ("prim1", "prim2"), {}), 0.36, 1e-20, True, "")
    load = _scored("constant_force", "z_c", 0.5)
    scored = [best, load, shared, st1, prim4, st2, sec2, far, cl2, bw1]
    got = search.other_sites(best, scored, [best, prim4, load])
    assert [(s.cand.kind, s.cand.site) for s in got] == [("bouc_wen", "prim1"), ("clearance", "prim2")]
    assert sites.SITE_FACTOR * 0.361 <= 0.348 and sites.MAX_OTHER_SITES == 2
    # the scores are far apart: no other site
    assert search.other_sites(_scored("bouc_wen", "prim3", 0.9), scored, [best]) == []
    # a load has no site rule; a physically impossible candidate marks no site
    assert search.other_sites(load, scored, [load]) == []
    assert search.other_sites(best, [best, _scored("bouc_wen", "prim1", 0.36, physical=False)], [best]) == []


def test_a_rival_site_can_win_the_round_and_its_family_is_refitted_there(monkeypatch):
    """The refit at the rival site wins by BIC; the family rule then acts at that site, not the screen's."""
    scored = [_scored("bouc_wen", "prim3", 0.36), _scored("stribeck_friction", "prim1", 0.358),
              _scored("bouc_wen", "prim1", 0.1), _scored("jenkins", "prim1", 0.05), _scored("jenkins", "prim3", 0.04)]
    rss = {("bouc_wen", "prim3"): 0.5, ("bouc_wen", "prim1"): 0.4, ("jenkins", "prim1"): 0.2}
    st, data, refits = _one_round(monkeypatch, scored, rss)
    assert refits == [("bouc_wen", "prim3"), ("bouc_wen", "prim1"), ("jenkins", "prim1")]
    best = search._order(st, data.trials)[0][1]
    assert (best.cand.kind, best.cand.site) == ("jenkins", "prim1")
    assert "at another site than bouc_wen at prim3" in scored[2].evidence
