"""The inputs' other reconstruction as a candidate, and validation on records the fit did not see.

* :func:`intersample_candidate`: the declared model refitted with every input reconstructed the
  other way (``zoh`` when the run uses splines, ``spline`` when it holds the inputs); the switch is
  taken when it lowers the BIC by more than :data:`HOLD_BIC` and the NRMSE.
* :func:`validation`: the NRMSE on validation records of the declared model fitted on the training
  records (``before``), of the final model (``after``) and of each accepted effect in turn, with
  the parameters held and only the initial state of each validation record estimated.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import DataError
from .data import check_against
from .fit import FitResult, Setup, fit
from .sim import TrialInputs

__all__ = ["HOLD_BIC", "intersample_candidate", "validation"]

#: BIC drop a different input reconstruction needs to be taken (Kass & Raftery: "very strong").
HOLD_BIC = 10.0


def _with_modes(setup: Setup, modes: dict) -> Setup:
    trials = [TrialInputs(tr.t, tr.raw, dict(modes)) for tr in setup.trials]  # raw: multi-rate gaps refilled
    return dataclasses.replace(setup, trials=trials)


def intersample_candidate(st, log) -> dict | None:
    """Refit ``st.current`` with the other reconstruction of the inputs; switch ``st`` to it when it
    explains the records better (BIC lower by more than :data:`HOLD_BIC`, NRMSE lower).

    Returns ``{"modes", "declared", "accepted", "score", "nrmse_total", "bic_change", "evidence"}``
    or None for a model without inputs.
    """
    cur = dict(st.setup.trials[0].intersample)
    if not cur:
        return None
    other = "zoh" if all(m == "spline" for m in cur.values()) else "spline"
    modes = {n: other for n in cur}
    setup2 = _with_modes(st.setup, modes)
    res2 = fit(setup2, start=dict(st.current.values), max_nfev=60)
    dbic = res2.bic() - st.current.bic()
    ok = bool(np.isfinite(dbic) and dbic < -HOLD_BIC and res2.nrmse_total < st.current.nrmse_total)
    ev = (f"inputs as {other} instead of {'/'.join(sorted(set(cur.values())))}: NRMSE total "
          f"{st.current.nrmse_total:.4g} -> {res2.nrmse_total:.4g}, BIC change {dbic:+.1f} "
          f"({'taken' if ok else 'not taken'}: needs below -{HOLD_BIC:g} and a lower NRMSE)")
    log(f"intersample candidate: {ev}")
    if ok:
        st.current, st.setup = res2, setup2
    share = 1.0 - res2.rss / st.current.rss if not ok else 1.0 - res2.rss / max(st.before.rss, 1e-300)
    return {"modes": modes, "declared": cur, "accepted": ok, "score": float(max(share, 0.0)) if np.isfinite(share) else 0.0,
            "nrmse_total": res2.nrmse_total, "bic_change": dbic, "evidence": ev, "result": res2}


def _eval(setup: Setup, res: FitResult, records: list, modes: dict) -> dict:
    """NRMSE of ``setup`` at the values of ``res`` on ``records`` (initial states estimated)."""
    chans = records[0].channels
    allm = {c: np.concatenate([r.measured[c] for r in records]) for c in chans}
    sv = dataclasses.replace(setup, records=records, channels=chans, free=[],
                             trials=[TrialInputs(r.t, r.inputs, dict(modes)) for r in records],
                             scales={c: float(np.std(allm[c])) for c in chans})
    rv = fit(sv, start=dict(res.values), max_nfev=40)
    return {"nrmse": dict(rv.nrmse), "nrmse_total": float(rv.nrmse_total)}


def validation(o, paths: list[str], ignore_unknown: bool = False, log=None) -> dict:
    """``{"files", "before", "after", "effects"}``: NRMSE on the validation records ``paths``.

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
    return {"files": list(paths), "before": before, "after": after, "effects": chain, "notes": notes}


def _verdict(kind: str, site: str, prev: dict, cur: dict) -> dict:
    return {"kind": kind, "site": site, "nrmse_total_without": prev["nrmse_total"],
            "nrmse_total_with": cur["nrmse_total"], "generalises": bool(cur["nrmse_total"] < prev["nrmse_total"])}
