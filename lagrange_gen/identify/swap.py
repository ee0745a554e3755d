"""The search's last step: a stand-in chosen in an early round is swapped for its rival when every effect is in.

The rounds add one effect at a time (:mod:`.search`).  In a record with two effects the first
round judges its candidates on a residual holding both, and a law of the right family at the right
site but of the wrong kind can win it by also absorbing part of the other effect: on the grid's
``pair_coulomb_friction_backlash`` (a wheelset) a Bouc-Wen loop at ``sec_lat`` (four parameters, a
hysteretic saturation) beat the backlash at the same element (one parameter) in round 1, NRMSE
0.0529 against 0.0543, because its loop also took up some of the Coulomb friction at ``prim_lat``;
the friction came in round 2 and the Bouc-Wen stayed.  Once the other effect is in the model that
advantage is gone, and the two laws can be compared on equal terms.

:func:`swap_stand_ins` does that, as the swap step of stepwise regression (an effect in the model
is exchanged for an excluded one when the exchange improves the criterion): for each added effect
with **rivals** (the other kinds of its family, :attr:`~.effects.EffectKind.family`, at its site
that passed every gate in the round it was added, :attr:`~.search.Step.rivals`), the final model is
refitted without it and then with each rival instead; the best rival replaces it when

- it passes every gate (:mod:`.gates`) as the last effect added to the model without the stand-in
  (the same judge as a round's refit), and
- it lowers the final model's BIC by more than :data:`SWAP_BIC`.

The refit without the effect is also the elimination step of stepwise regression: when the final
model *without* it already has a BIC lower by more than :data:`SWAP_BIC` than with it, the effects
added after it explain what it stood in for, and it is removed (no rival is tried).  On the grid's
``pair_input_delay_cubic_stiffness`` (a drive) a Bouc-Wen loop at ``shaft`` won round 1 on a residual
holding a cubic spring and an input delay (NRMSE 0.0106 against the cubic spring's 0.0107); once the
delay and the cubic spring were in, the model without the loop had a BIC 36 units lower, but only
exchanges were tried, so the stand-in stayed.

It costs one refit without the effect and one per rival, only for effects that had rivals (none when
the model without the effect diverges: the other effects were fitted with it); a rival's
refit whose start diverges or gains nothing is restarted from backtracked starts (:mod:`.restart`),
and one that diverges from every start is not a rival (it could not be fitted).
"""
from __future__ import annotations

import dataclasses
from typing import Any, Callable

import numpy as np

from lagrange_gen.common.errors import LagrangeGenError
from lagrange_gen.identify.fit import fit
from lagrange_gen.identify.restart import needs_restart, restart
from lagrange_gen.identify.trace import noise_rss

__all__ = ["SWAP_BIC", "SWAP_NFEV", "swap_stand_ins"]

#: BIC drop a rival must bring to replace an effect already chosen (Kass & Raftery: "positive" evidence
#: starts at 2; the same margin as :data:`~.search.TIE_BIC`, below which two refits are equally consistent)
SWAP_BIC = 2.0
#: evaluation budget of each refit of the swap step (the model without the effect, and with a rival)
SWAP_NFEV = 30


def _x0(res: Any) -> list:
    return [np.asarray(x) for x in res.x0]


def swap_stand_ins(st: Any, judge: Callable, log: Callable[[str], None]) -> list[str]:
    """Swap each added effect of search state ``st`` for its best rival when that explains the records better,
    or remove it when the model without it does (BIC lower by more than :data:`SWAP_BIC`).

    Only effects that had rivals are refitted without them, so the elimination reaches a stand-in
    only (an effect added with no rival at its site is never removed here).

    ``judge(state, scored, refit, n_tests, noise, log, bounds) -> (passed, values)`` is the
    round's gate judge (:func:`~.search.judge`).  ``st`` (a :class:`~.search.SearchState`) is
    updated in place: its ``setup``, ``current`` and the swapped :class:`~.search.Step` (its
    ``scored``, ``result``, ``values`` and ``bic_after``; ``result`` is then the final model's fit).
    Returns the evidence sentences of the swaps and removals made (the swaps' also added to the steps'
    evidence; a removed effect's step leaves ``st.steps``).
    """
    done = []
    for step in list(st.steps):
        rivals = [r for r in getattr(step, "rivals", []) or []
                  if r[0].cand.label not in st.taken and
                  not any(c.kind == r[0].cand.kind and c.sites == r[0].cand.sites for c in st.setup.effects)]
        if not rivals:
            continue
        c = step.scored.cand
        cur = st.current
        names = set(c.param_names().values())
        try:
            base_setup = st.setup.without_effect(c)
            res0 = fit(base_setup, {n: v for n, v in cur.values.items() if n not in names}, max_nfev=SWAP_NFEV,
                       x0_start=_x0(cur))
        except LagrangeGenError as exc:
            log(f"swap step: refit without {c.kind} at {c.site} failed: {exc}")
            continue
        if res0.diverged:  # the other effects were fitted together with it: no rival can start from that model
            log(f"swap step: the model without {c.kind} at {c.site} diverges (NRMSE {res0.nrmse_total:.4f}): its "
                f"rivals are not refitted (they would start from a model that does not simulate); it stays")
            continue
        if res0.bic() < cur.bic() - SWAP_BIC:
            ev = (f"removed: with every effect added after it in the model, the model without {c.kind} at {c.site} "
                  f"explains the records as well (NRMSE {cur.nrmse_total:.4f} -> {res0.nrmse_total:.4f}, BIC "
                  f"{res0.bic() - cur.bic():+.1f}): the later effects explain what it stood in for")
            log(f"swap step: {c.kind} at {c.site} {ev}")
            st.steps.remove(step)
            st.setup, st.current = base_setup, res0
            done.append(f"{c.kind} at {c.site} {ev}")
            continue
        best = None
        for s_alt, vals in rivals:
            a = s_alt.cand
            an = a.param_names()
            bounds = {an[k]: b for k, b in a.spec.refit_bounds(a, st.record_s).items()}
            try:
                st2 = base_setup.with_effect(a, bounds)
                start = {**res0.values, **{n: v for n, v in vals.items() if n in an.values()}}
                r2 = fit(st2, start, max_nfev=SWAP_NFEV, x0_start=_x0(res0))
                if needs_restart(r2, res0.rss):
                    r2 = restart(st2, a, start, r2, res0, dict(getattr(st, "declared", {}) or {}), SWAP_NFEV, log,
                                 f"swap step: refit with {a.kind} at {a.site} instead of {c.kind}")
            except LagrangeGenError as exc:
                log(f"swap step: refit with {a.kind} at {a.site} instead of {c.kind} failed: {exc}")
                continue
            log(f"swap step: {a.kind} at {a.site} instead of {c.kind} at {c.site}, every other effect in: "
                f"NRMSE {r2.nrmse_total:.4f}, BIC {r2.bic():.1f} (with {c.kind}: NRMSE {cur.nrmse_total:.4f}, "
                f"BIC {cur.bic():.1f})")
            if r2.diverged:
                continue
            if best is None or r2.bic() < best[2].bic():
                best = (s_alt, st2, r2)
        if best is None or not best[2].bic() < cur.bic() - SWAP_BIC:
            continue
        s_alt, st2, r2 = best
        sub = dataclasses.replace(st, setup=base_setup, current=res0)
        n_tests = int(s_alt.refit.get("family", 1) or 1)
        ok, vals = judge(sub, s_alt, r2, n_tests, noise_rss(base_setup, res0.residual), log, st2.bounds)
        if not ok:
            log(f"swap step: {s_alt.cand.kind} at {s_alt.cand.site} not swapped in: it fails a gate as the last "
                f"effect added")
            continue
        ev = (f"swapped in for {c.kind} at {c.site}, chosen in its round: with every other effect in the model it "
              f"explains the records better (NRMSE {cur.nrmse_total:.4f} -> {r2.nrmse_total:.4f}, BIC "
              f"{r2.bic() - cur.bic():+.1f}) and passes every gate as the last effect added")
        s_alt.evidence += "; " + ev
        log(f"swap step: {s_alt.cand.kind} at {s_alt.cand.site} {ev}")
        step.scored, step.result, step.values, step.bic_after = s_alt, r2, vals, r2.bic()
        step.rivals = [r for r in step.rivals if r[0] is not s_alt]
        st.taken |= set(s_alt.cand.param_names().values()) | {s_alt.cand.label}
        st.setup, st.current = st2, r2
        done.append(f"{s_alt.cand.kind} at {s_alt.cand.site} {ev}")
    return done
