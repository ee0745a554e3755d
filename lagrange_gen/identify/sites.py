"""Which candidates a round refits beyond the screen's best: other laws at the best site, the best law at other sites.

The screen (:func:`~.trace.score_candidates`) ranks every candidate by the share of the residual
its first-order sensitivity explains.  Two collinearities make that ranking unreliable:

- laws of one family at one site (:func:`site_alternatives`, the family rule): a clearance and a
  cubic spring both stiffen with the deflection, a Bouc-Wen and a Jenkins loop both lag it;
- one law at similar sites (:func:`other_sites`, the site rule): the four primary suspensions of
  a half car see nearly the same motion, and a law at each explains nearly the same share.

Only refits in full separate them; both rules add a bounded number of refits to a round, judged by
the same gates and chosen by the same BIC as the screen's best (:mod:`.search`).
"""
from __future__ import annotations

from lagrange_gen.identify.trace import Scored

__all__ = ["SITE_FACTOR", "MAX_OTHER_SITES", "other_sites", "site_alternatives"]

#: a candidate at another site whose screen score is at least this fraction of the round's best refit's
#: makes its site a rival site (:func:`other_sites`): scores within 10 % do not rank sites (the screen's
#: scores of one law at similar elements differ by less than that on the grid's half car)
SITE_FACTOR = 0.9
#: the most rival sites refitted per round (one refit each)
MAX_OTHER_SITES = 2


def other_sites(best: Scored, scored: list, refitted: list) -> list:
    """Refits at the other sites whose screen scores come within :data:`SITE_FACTOR` of ``best``'s: the site rule.

    ``best`` is the round's best refit so far, of an element family at one site.  The screen's
    score of a law is the share of the residual its first-order sensitivity explains; at similar
    elements (the four primary suspensions of a half car) several laws at several sites explain
    nearly the same share (``pair_bouc_wen_jenkins`` of the grid: ~10 restoring and friction
    candidates at four sites within 0.30-0.36 of each other), so the scores do not rank the sites,
    and the family rule (:func:`site_alternatives`) compares laws at the winning site only.  Every
    single-site element candidate of a family (restoring or dissipative) whose score is at least
    :data:`SITE_FACTOR` times ``best``'s marks its site as a rival site, unless a candidate at that
    site was refitted in the round already; at the best :data:`MAX_OTHER_SITES` rival sites (by
    their best score) one candidate is refitted: ``best``'s kind there (the site compared on the same
    law), else the best-scoring kind of ``best``'s family there.  They join the round's refits,
    judged by the same gates and chosen by the same BIC; the family rule then acts at the site of the
    round's best refit.  Returns the candidates to refit (at most :data:`MAX_OTHER_SITES`).
    """
    c = best.cand
    fam = c.spec.family
    if not fam or c.spec.acts != "element" or len(c.sites) != 1 or not best.score > 0:
        return []

    def usable(s: Scored) -> bool:
        k = s.cand.spec
        return k.acts == "element" and bool(k.family) and len(s.cand.sites) == 1 and s.physical and s.score > 0

    covered = {s.cand.sites[0] for s in refitted if usable(s)} | {c.sites[0]}
    top: dict = {}
    for s in scored:
        site = s.cand.sites[0] if usable(s) else None
        if site is not None and site not in covered and s.score >= SITE_FACTOR * best.score:
            top[site] = max(top.get(site, 0.0), s.score)
    done = {id(s) for s in refitted}
    out = []
    for site in sorted(top, key=lambda x: (-top[x], x))[:MAX_OTHER_SITES]:
        here = [s for s in scored if usable(s) and s.cand.sites == (site,) and id(s) not in done]
        same = [s for s in here if s.cand.kind == c.kind]
        kin = sorted((s for s in here if s.cand.spec.family == fam), key=lambda s: -s.score)
        pick = (same or kin)[:1]
        out += pick
    return out


def site_alternatives(best: Scored, scored: list, refitted: list) -> list:
    """The other kinds of ``best``'s family at its site(s) not refitted yet, best score first.

    Kinds of one family (:attr:`~.effects.EffectKind.family`: restoring laws of an element's
    deflection, dissipative laws of its rate) have nearly collinear output sensitivities at one
    site at the scoring's operating point: a clearance and a cubic spring both stiffen with the
    deflection, a Bouc-Wen and a Jenkins loop both lag it.  Their first-order scores then rank the
    law whose linearisation happens to fit best, not the law of the record (the round-robin grid,
    ``docs/closing_the_loop.md``: a clearance stood in for a cubic spring, a Bouc-Wen loop for a
    Jenkins element and for a backlash, each at the truth's site, the truth never refitted).  Only
    the refit in full separates them, so when the round's best refit is of a family every other
    kind of the family at the same site(s) is refitted too (at most the family's size less one),
    judged by the same gates and chosen by the same BIC.  Candidates whose screening estimate has
    an impossible sign (no start for the refit) are left out.
    """
    fam = best.cand.spec.family
    if not fam:
        return []
    done = {id(s) for s in refitted}
    return [s for s in scored if id(s) not in done and s.cand.kind != best.cand.kind
            and s.cand.sites == best.cand.sites and s.cand.spec.family == fam and s.physical and s.score > 0]
