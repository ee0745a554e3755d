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

from lagrange_gen.identify import search
from lagrange_gen.identify.effects import KINDS, Candidate
from lagrange_gen.identify.trace import Scored


def _scored(kind: str, site: str, score: float, p: float = 1e-20, physical: bool = True) -> Scored:
    return Scored(Candidate(kind, (site,), {}), score, p, physical, "")


def _quiet(_m: str) -> None:
    pass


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
    rss = {("clearance", "prim1"): 0.5, ("cubic_stiffness", "prim1"): 0.2, ("jenkins", "prim1"): 0.6}
    refits = []

    class Res:
        def __init__(self, r, k):
            self.rss, self.n_params, self.residual = r, k, None

        def bic(self):
            return 1000.0 * self.rss + self.n_params

    def refit(st, s, log):
        refits.append((s.cand.kind, s.cand.site))
        return Res(rss[refits[-1]], 5), SimpleNamespace(bounds={})

    monkeypatch.setattr(search, "polish", lambda st, log: None)
    monkeypatch.setattr(search, "score_candidates", lambda setup, cur, taken, log=None: (list(scored), None))
    monkeypatch.setattr(search, "noise_rss", lambda setup, r: (0.0, {}))
    monkeypatch.setattr(search, "refit_candidate", refit)
    monkeypatch.setattr(search, "judge", lambda st, s, res2, n, noise, log, b=None: (True, {}))
    st = SimpleNamespace(setup=SimpleNamespace(model=SimpleNamespace(elements={}, q=[], outputs={})),
                         current=Res(1.0, 4), taken=set())
    data = search.round_trials(st, 1, _quiet)
    assert refits == [("clearance", "prim1"), ("cubic_stiffness", "prim1"), ("jenkins", "prim1")]
    best = search._order(st, data.trials)[0]
    assert (best[1].cand.kind, best[1].cand.site) == ("cubic_stiffness", "prim1")
    assert "as an alternative of clearance at its site" in best[1].evidence
