"""The inputs' other reconstructions as candidates, and validation on records the fit did not see.

* :func:`intersample_candidate`: the declared model refitted with the inputs reconstructed each
  other way (``zoh``, ``foh``, ``spline``: those not declared); the best switch is taken when it
  lowers the BIC by more than :data:`HOLD_BIC` and the NRMSE.
* :func:`validation`: the NRMSE on validation records of the declared model fitted on the training
  records (``before``), of the final model (``after``) and of each accepted effect in turn, with
  the parameters held and only the initial state of each validation record estimated.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from lagrange_gen.common.errors import DataError
from lagrange_gen.definition.inputs import INTERSAMPLE
from lagrange_gen.identify.data import check_against
from lagrange_gen.identify.effects import KINDS, Candidate, unique_label
from lagrange_gen.identify.fit import FitResult, Setup, fit
from lagrange_gen.identify.trace import MIN_SHARE, noise_rss
from lagrange_gen.identify.sim import TrialInputs

__all__ = ["HOLD_BIC", "intersample_candidate", "material_share", "validation"]

#: BIC drop a different input reconstruction needs to be taken (Kass & Raftery: "very strong").
HOLD_BIC = 10.0


def _with_modes(setup: Setup, modes: dict) -> Setup:
    trials = [TrialInputs(tr.t, tr.raw, dict(modes)) for tr in setup.trials]  # raw: multi-rate gaps refilled
    return dataclasses.replace(setup, trials=trials)


def material_share(rss0: float, rss1: float, rss_noise: float) -> float:
    """The share ``(rss0 - rss1) / (rss0 - rss_noise)`` of the residual beyond the noise that a change removes.

    The same measure as the ``material`` gate of an effect (:data:`~.trace.MIN_SHARE`); 0 when the
    residual is at the noise already.
    """
    excess = rss0 - rss_noise
    return float((rss0 - rss1) / excess) if excess > 0 and np.isfinite(rss1) else 0.0


def _linear_share(setup2: Setup, base: FitResult, rss_noise: float) -> float:
    r"""The share of the excess over the noise that refitting ``setup2`` would remove, to first order.

    The records are simulated once with ``setup2``'s input reconstruction at ``base``'s parameters and
    initial states (residual :math:`r_2`); the Gauss-Newton step of the refit from there, with the
    Jacobian :math:`J` of ``base`` (the parameters' and initial states' columns do not depend on how the
    inputs are held between samples, to first order), leaves
    :math:`r_{lin} = r_2 - J\,\mathrm{lstsq}(J, r_2)`. Returns
    :func:`material_share` of ``base.rss`` and :math:`\lVert r_{lin} \rVert^2` (1.0 when the state of
    ``base`` cannot be simulated, so that the refit decides).
    """
    p = setup2.vector(dict(base.params))
    parts = []
    for k, trial in enumerate(setup2.trials):
        o = setup2.sim.simulate_batch(trial, p[:, None], np.asarray(base.x0[k], dtype=float)[:, None])
        parts.append(setup2.residual(k, o))
    r2 = np.concatenate(parts)
    J = np.asarray(base.jac, dtype=float)
    if r2.shape != base.residual.shape or not (np.all(np.isfinite(r2)) and np.all(np.isfinite(J))):
        return 1.0
    delta = np.linalg.lstsq(J, r2, rcond=None)[0]
    r_lin = r2 - J @ delta
    return material_share(base.rss, float(r_lin @ r_lin), rss_noise)


def intersample_candidate(st, log) -> dict | None:
    """Refit ``st.current`` with every other reconstruction of the inputs; switch ``st`` to the best
    one when it explains the records better (BIC lower by more than :data:`HOLD_BIC`, NRMSE lower)
    and by a material share of the residual beyond the noise (:func:`material_share` at least
    :data:`~.trace.MIN_SHARE`, the rule every effect meets).

    The switch is judged before any effect, on the declared model's residual: a missing effect
    (a friction, a hysteresis loop) leaves a large residual that a slightly different input
    reconstruction lowers by a sliver, and on tens of thousands of correlated samples a sliver is a
    BIC drop of 10 or more (the grid's ``coulomb_friction_02``, ``jenkins_02``, ``jenkins_04``: foh
    taken for 0.3-0.9 % of the excess, then the effect found beside it).  A record whose inputs are
    held otherwise than declared owes most of its excess to that (bench_intersample: all of it).

    The alternatives are every mode of :data:`~lagrange_gen.definition.inputs.INTERSAMPLE` (``zoh``, ``foh``,
    ``spline``) for all inputs at once, except the declared reconstruction itself.  Returns the
    best alternative as ``{"modes", "declared", "accepted", "score", "nrmse_total", "bic_change",
    "evidence", "result", "alternatives"}`` (``alternatives``: the same keys, but ``result``, of
    every alternative scored, best first), or None for a model without inputs.
    """
    cur = dict(st.setup.trials[0].intersample)
    if not cur:
        return None
    base = st.current
    rss_noise, _ = noise_rss(st.setup, base.residual)
    alts = []
    for other in INTERSAMPLE:
        modes = {n: other for n in cur}
        if modes == cur:
            continue
        setup2 = _with_modes(st.setup, modes)
        lin = _linear_share(setup2, base, rss_noise)
        if lin < MIN_SHARE / 2:
            ev = (f"inputs as {other} instead of {'/'.join(sorted(set(cur.values())))}: the refit's first "
                  f"Gauss-Newton step removes {100 * max(lin, 0.0):.1f} % of the excess over the noise (not "
                  f"refitted: a switch needs at least {100 * MIN_SHARE:.0f} %)")
            log(f"intersample candidate: {ev}")
            alts.append({"modes": modes, "declared": cur, "accepted": False, "nrmse_total": float("nan"),
                         "bic_change": float("inf"), "evidence": ev, "result": None, "setup": setup2,
                         "score": 0.0})
            continue
        res2 = fit(setup2, start=dict(base.values), max_nfev=60)
        dbic = res2.bic() - base.bic()
        share = 1.0 - res2.rss / max(base.rss, 1e-300)
        excess = material_share(base.rss, res2.rss, rss_noise)
        ok = bool(np.isfinite(dbic) and dbic < -HOLD_BIC and res2.nrmse_total < base.nrmse_total
                  and excess >= MIN_SHARE)
        ev = (f"inputs as {other} instead of {'/'.join(sorted(set(cur.values())))}: NRMSE total "
              f"{base.nrmse_total:.4g} -> {res2.nrmse_total:.4g}, BIC change {dbic:+.1f}, "
              f"{100 * excess:.1f} % of the excess over the noise "
              f"({'explains the residual better' if ok else 'not better'}: needs below -{HOLD_BIC:g}, a lower "
              f"NRMSE and at least {100 * MIN_SHARE:.0f} % of the excess)")
        log(f"intersample candidate: {ev}")
        alts.append({"modes": modes, "declared": cur, "accepted": ok, "nrmse_total": res2.nrmse_total,
                     "bic_change": dbic, "evidence": ev, "result": res2, "setup": setup2,
                     "score": float(max(share, 0.0)) if np.isfinite(share) else 0.0})
    alts.sort(key=lambda a: (not a["accepted"], a["bic_change"] if np.isfinite(a["bic_change"]) else np.inf))
    best = alts[0]
    if best["accepted"]:
        _delay_instead(st, best, log)  # a delay beating the best alternative beats them all (lowest BIC)
    for a in alts[1:]:
        a["accepted"] = False  # at most one reconstruction is taken: the best
    if best["accepted"]:
        best["evidence"] += "; taken"
        st.current, st.setup = best["result"], best["setup"]
    out = {k: v for k, v in best.items() if k != "setup"}
    out["alternatives"] = [{k: v for k, v in a.items() if k not in ("setup", "result")} for a in alts]
    return out


def _delay_instead(st, best: dict, log) -> None:
    """Refuse the switch ``best`` when a delay of every input, with the declared reconstruction, explains
    the records better (lower BIC): a zero-order hold is the spline of its samples delayed by about
    half a sample, so a delayed smooth input also looks like a hold, and the rounds find the delay."""
    kinds = [k for k in KINDS.values() if k.acts == "input"]
    sup = st.setup.superset
    if not kinds or sup is None or not sup.inputs:
        return
    dt = float(np.median(np.concatenate([np.diff(r.t) for r in st.setup.records])))
    setup_d, start, taken = st.setup, dict(st.current.values), set(st.taken)
    for name in sup.inputs:
        c = Candidate(kinds[0].name, (name,), {"dt": dt}, label=unique_label(f"{name}_{kinds[0].short}", taken))
        c.init = {p.key: 0.5 * dt for p in kinds[0].params}
        names = c.param_names()
        setup_d = setup_d.with_effect(c, {names[k]: b for k, b in kinds[0].refit_bounds(c, 1e300).items()})
        start.update({names[k]: v for k, v in c.init.items()})
    res_d = fit(setup_d, start=start, max_nfev=60, x0_start=[np.asarray(x) for x in st.current.x0])
    dbic = res_d.bic() - best["result"].bic()
    if np.isfinite(dbic) and dbic < 0:
        best["accepted"] = False
        best["evidence"] += (f"; not taken: a delay of the declared reconstruction explains the records better "
                             f"(NRMSE total {res_d.nrmse_total:.4g}, BIC {dbic:+.1f} against the switch)")
        log(f"intersample candidate: {best['modes']} not taken, an input delay explains the records better "
            f"(BIC {dbic:+.1f})")


def _eval(setup: Setup, res: FitResult, records: list, modes: dict) -> dict:
    """NRMSE of ``setup`` at the values of ``res`` on ``records`` (initial states estimated)."""
    chans = records[0].channels
    allm = {c: np.concatenate([r.measured[c] for r in records]) for c in chans}
    sv = dataclasses.replace(setup, records=records, channels=chans, free=[],
                             trials=[TrialInputs(r.t, r.inputs, dict(modes)) for r in records],
                             scales={c: float(np.nanstd(allm[c])) for c in chans})
    rv = fit(sv, start=dict(res.values), max_nfev=40)
    return {"nrmse": dict(rv.nrmse), "nrmse_total": float(rv.nrmse_total)}


def validation(o, paths: list[str], ignore_unknown: bool = False, log=None) -> dict:
    """``{"files", "before", "after", "effects", "warnings"}``: NRMSE on the validation records ``paths``.

    The records get the training records' checks: extra columns are named (``ignored_columns``)
    and the time scales checked (a ``t`` in milliseconds), in ``warnings``, in the log and in the
    outcome's warnings (the report).

    ``effects`` lists each accepted change in order (an input reconstruction, then the effects)
    with the validation NRMSE total without and with it, and ``generalises`` (it lowered the
    validation error); a change that did not is named in ``notes``.
    """
    setup0 = o.before_setup
    inputs = list(setup0.sim.input_names)
    recs = [check_against(p, inputs, list(setup0.sim.output_names), ignore_unknown=ignore_unknown, log=log)
            for p in paths]
    for r in recs:
        if r.channels != recs[0].channels or set(r.channels) != set(setup0.channels):
            raise DataError(f"validation record {r.path!r} measures {', '.join(r.channels)}; the training records "
                            f"measure {', '.join(setup0.channels)}")
    # the training records' checks: ignored columns named, time scales (a 't' in ms) warned about
    from lagrange_gen.identify.diagnostics import time_scale_warnings

    warns = [f"validation record {r.path!r}: column(s) {', '.join(map(repr, r.ignored))} are neither t, an input "
             f"nor an output of the model: ignored" for r in recs if r.ignored]
    warns += time_scale_warnings(setup0, recs, setup0.vector({}), "validation record")
    if log:
        for w in warns:
            log(f"warning: {w}")
    modes0 = dict(setup0.trials[0].intersample)
    before = _eval(setup0, o.before, recs, modes0)
    chain, prev, modes, setup = [], before, modes0, setup0
    hold = getattr(o, "hold", None) or {}
    if hold.get("accepted"):
        modes = dict(hold["modes"])
        cur = _eval(setup0, hold["result"], recs, modes)  # the declared model refitted with the other inputs
        for n, m in modes.items():
            chain.append(_verdict("intersample", n, prev, cur))
        prev = cur
    for step in o.steps:
        setup = setup.with_effect(step.scored.cand)
        cur = _eval(setup, step.result, recs, modes)
        chain.append(_verdict(step.scored.cand.kind, step.scored.cand.site, prev, cur))
        prev = cur
    after = _eval(o.after_setup, o.after, recs, modes) if (o.steps or hold.get("accepted")) else before
    notes = [f"{c['kind']} at {c['site']} was accepted on the training records but did not lower the validation "
             f"error (NRMSE total {c['nrmse_total_without']:.4g} -> {c['nrmse_total_with']:.4g})"
             for c in chain if not c["generalises"]]
    if log:
        log(f"validation on {', '.join(paths)}: NRMSE total {before['nrmse_total']:.4f} -> {after['nrmse_total']:.4f}")
        for n in notes:
            log(f"validation: {n}")
    return {"files": list(paths), "before": before, "after": after, "effects": chain, "notes": notes,
            "warnings": warns, "ignored_columns": {r.path: list(r.ignored) for r in recs if r.ignored}}


def _verdict(kind: str, site: str, prev: dict, cur: dict) -> dict:
    return {"kind": kind, "site": site, "nrmse_total_without": prev["nrmse_total"],
            "nrmse_total_with": cur["nrmse_total"], "generalises": bool(cur["nrmse_total"] < prev["nrmse_total"])}
