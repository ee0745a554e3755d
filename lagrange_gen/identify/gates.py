"""The acceptance gates of a refit in full: each says whether it passed and why, and describes its rule.

A candidate that the scoring found (:mod:`.trace`) is refitted in full by
:mod:`.search`; the refit is accepted only when every gate of :data:`GATES` passes,
in that order, and then only if it lowers the BIC (:data:`ROUND_RULE`).  The report's
rules text is :func:`rules_text`, made from the gates' own descriptions, so the
report cannot drift from the code.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from lagrange_gen.identify.effects import KINDS, Candidate
from lagrange_gen.identify.fit import FitResult, Setup
from lagrange_gen.identify.trace import ALPHA, MIN_SHARE

__all__ = ["GateResult", "Gate", "RefitContext", "GATES", "ROUND_RULE", "rules_text", "evaluate",
           "MIN_SHARE", "MIN_CONTRIBUTION", "MIN_SIGNAL", "BOUND_TOL", "COLLAPSE", "earlier"]

#: and change the simulated outputs by at least this many noise standard deviations (RMS, in its most
#: affected channel): less cannot move any channel's error by more than ~12 % of the noise floor
MIN_CONTRIBUTION = 0.5
#: and by at least this fraction of the measured channel's standard deviation (RMS, in its most affected
#: channel): the noise estimate can be ~0 (noise-free data), the signal cannot
MIN_SIGNAL = 1e-3
#: an effect parameter within this relative distance of a bound of its refit (``refit_bounds``) ended
#: at that bound: the data did not determine it (they pull it beyond the range its kind allows)
BOUND_TOL = 1e-3


@dataclass(frozen=True)
class GateResult:
    """The verdict of one gate: ``passed``, the gate's ``gate`` name and the ``reason`` in words."""

    passed: bool
    gate: str
    reason: str


@dataclass
class RefitContext:
    """What the gates see of one refit.

    Attributes
    ----------
    setup, current : Setup, FitResult
        The current model (without the candidate) and its fit.
    cand : Candidate
        The candidate, ``refit`` its refit in full and ``values`` its fitted parameters by key.
    record_s : float
        Duration of the shortest record.
    stats : dict
        ``F``, ``p``, ``n_eff``, ``share``, ``contribution`` (noise std), ``signal`` (channel std)
        and ``nrmse_total``, ``bic`` of the refit (filled by :mod:`.search`).
    bounds : dict
        The bounds the refit used, by parameter name (:attr:`~.fit.Setup.bounds` of its setup).
    """

    setup: Setup
    current: FitResult
    cand: Candidate
    refit: FitResult
    values: dict
    record_s: float
    stats: dict = field(default_factory=dict)
    #: the validation records (``--validate``, :class:`~.generalise.ValidationSet`), or None
    validation: object = None
    bounds: dict = field(default_factory=dict)
    #: the effects already in the model, at the refit's values: ``[(candidate, values by key)]`` (:func:`earlier`)
    others: list = field(default_factory=list)


@dataclass(frozen=True)
class Gate:
    """One acceptance rule: a ``name``, its ``rule`` for the report, and its ``check``."""

    name: str
    rule: str
    check: Callable[[RefitContext], GateResult]


#: a positive parameter of an effect already in the model that a refit shrinks below this fraction of its
#: value in the current fit has collapsed: the new effect re-describes the old one instead of adding to it
COLLAPSE = 1e-4


def earlier(ctx: RefitContext) -> list[tuple[Candidate, dict]]:
    """The effects already in the model (``ctx.setup.effects``), each with its values (by key) in the refit."""
    out = []
    for c in getattr(ctx.setup, "effects", None) or []:
        names = c.param_names()
        out.append((c, {k: ctx.refit.values.get(n, c.init.get(k)) for k, n in names.items()}))
    return out


def _collapsed(ctx: RefitContext) -> str:
    """An effect already in the model whose positive amplitude the refit collapsed, in words ('' if none)."""
    for c, vals in earlier(ctx):
        names = c.param_names()
        for s in c.spec.params:
            was = ctx.current.values.get(names[s.key])
            now = vals.get(s.key)
            if s.sign == "+" and s.amplitude and was is not None and now is not None and was > 0 \
                    and now < COLLAPSE * was:
                return (f"the refit collapses {c.kind} at {c.site}, already in the model ({s.key} {was:.4g} -> "
                        f"{now:.3g}): the new effect re-describes that one instead of adding to it")
    return ""


def _fitted(ctx: RefitContext) -> GateResult:
    ok = not getattr(ctx.refit, "diverged", False)
    return GateResult(ok, "fitted", "" if ok else
                      "could not be fitted: its simulation diverged from every start of its refit (the estimate's, "
                      "and the backtracked ones), so its gain is unknown, not shown to be nothing")


def _physical(ctx: RefitContext) -> GateResult:
    c = ctx.cand
    for s in c.spec.params:
        v = ctx.values.get(s.key)
        if s.sign == "+" and v is not None:
            if not v > 0 or v < 1e-4 * abs(c.init.get(s.key, v) or 1.0):
                return GateResult(False, "physical", f"non-physical value {s.key} = {v:.3g} (it must be positive)")
    bad = _collapsed(ctx)
    return GateResult(not bad, "physical", bad)


def _significant(ctx: RefitContext) -> GateResult:
    s = ctx.stats
    ok = s["p"] < ALPHA
    return GateResult(ok, "significant", "" if ok else
                      f"the refit's gain is not significant (F = {s['F']:.3g}, corrected p = {s['p']:.2g})")


def _material_noise(ctx: RefitContext) -> GateResult:
    share = ctx.stats["share"]
    if share < MIN_SHARE:
        return GateResult(False, "material", f"not material (it removes {100 * share:.1f} % of the residual variance "
                          f"beyond the noise estimate; at least {100 * MIN_SHARE:.0f} % required)")
    contrib = ctx.stats["contribution"]
    if contrib < MIN_CONTRIBUTION:
        return GateResult(False, "material", f"its contribution to the outputs is below the noise floor "
                          f"({contrib:.2f} x the noise std in its most affected channel; at least "
                          f"{MIN_CONTRIBUTION} required)")
    return GateResult(True, "material", "")


def _material_signal(ctx: RefitContext) -> GateResult:
    sig = ctx.stats["signal"]
    ok = sig >= MIN_SIGNAL
    return GateResult(ok, "material against the signal", "" if ok else
                      f"its contribution to the outputs is negligible against the signal ({sig:.2g} x the measured "
                      f"channel's standard deviation in its most affected channel; at least {MIN_SIGNAL:g} required)")


def bound_tolerance(lo: float, hi: float, b: float) -> float:
    """How close to bound ``b`` of the interval ``[lo, hi]`` a value counts as at it.

    :data:`BOUND_TOL` of the smaller of ``|b|`` and the interval's width ``hi - lo``: relative to
    the bound for a wide interval (a smoothing velocity within 0.001-5 times a scale), relative to
    the width for a narrow one (a frequency within a few bins ``1/T`` of 50 Hz, where 0.1 % of
    the bound, 0.05 Hz, would be wider than the interval itself and every value would be "at" it).
    """
    width = hi - lo if np.isfinite(lo) and np.isfinite(hi) else np.inf
    return BOUND_TOL * max(min(abs(b), width), 1e-12)


def _at_bound(ctx: RefitContext) -> str:
    """The first fitted effect parameter of ``ctx`` that ended at a bound of its refit, in words ('' if none).

    The test is on the parameter's value against the bounds it was fitted within (those the refit
    recorded, :attr:`~.fit.Setup.bounds`; else the kind's :meth:`~.effects.EffectKind.refit_bounds`),
    and on the optimiser's own flag (:attr:`~.fit.FitResult.at_bound`) for the same side.
    """
    c = ctx.cand
    names = c.param_names()
    hit = getattr(ctx.refit, "at_bound", {}) or {}
    used = getattr(ctx, "bounds", None) or {}
    for key, (lo, hi) in c.spec.refit_bounds(c, ctx.record_s).items():
        v = ctx.values.get(key)
        if v is None or key in c.fixed_keys():
            continue
        lo, hi = used.get(names.get(key), (lo, hi))
        v = float(v)
        for side, b in (("lower", lo), ("upper", hi)):
            if (key, side) in c.spec.limit_bounds:
                continue
            flagged = names.get(key) in hit and hit[names[key]][0] == side
            if flagged or (np.isfinite(b) and abs(v - b) <= bound_tolerance(lo, hi, b)):
                return f"{key} = {v:.7g} ended at the {side} bound ({b:.7g}) of its refit"
    return ""


def _determined(ctx: RefitContext) -> GateResult:
    bad = _at_bound(ctx)
    return GateResult(not bad, "determined", f"not determined by the data ({bad}: the data pull it beyond the "
                      f"range its kind allows, so the value is no estimate and the effect stands in for something "
                      f"else)" if bad else "")


def _plausible(ctx: RefitContext) -> GateResult:
    bad = ctx.cand.spec.implausible(dataclasses.replace(ctx, others=earlier(ctx)))
    return GateResult(not bad, "plausible", f"not physically plausible ({bad})" if bad else "")


def _generalises(ctx: RefitContext) -> GateResult:
    from lagrange_gen.identify.generalise import judge

    ok, why = judge(ctx)
    return GateResult(ok, "generalises", why)


def _plausible_rule() -> str:
    rules = [k.plausibility_rule for k in KINDS.values() if k.plausibility_rule]
    return "physically plausible: " + ("; ".join(rules) if rules else "no kind has a further rule")


GATES: tuple[Gate, ...] = (
    Gate("fitted", "fitted: the refit's simulation stays finite over every record (a refit that diverged from "
         "every start, the backtracked ones included, is reported as not fitted, not judged)", _fitted),
    Gate("physical", f"physical: no impossible sign (negative friction, damping, clearance stiffness), no positive "
         f"parameter collapsed to 1e-4 of its start, and no positive amplitude of an effect already in the model "
         f"collapsed to {COLLAPSE:g} of its current value (the new effect would re-describe it)", _physical),
    Gate("significant", f"significant: its gain passes the same F test as the scoring, in prediction-error form (both "
         f"residuals whitened by the autoregressive noise model of the refit's residual, on the whitened samples), "
         f"corrected over the sites of its own kind in the round and its scan width, never over the other kinds "
         f"(alpha = {ALPHA:g})", _significant),
    Gate("material", f"material against the noise: it removes at least {100 * MIN_SHARE:.0f} % of the residual sum of "
         f"squares beyond the noise (estimated per channel from the residual's second differences), and switching "
         f"it off changes the outputs by at least {MIN_CONTRIBUTION} noise standard deviations (RMS) in some channel",
         _material_noise),
    Gate("material against the signal", f"material against the signal: switching it off changes the outputs by at "
         f"least {MIN_SIGNAL:g} of the measured channel's standard deviation (RMS) in some channel (noise-free data "
         f"has no noise floor to compare with)", _material_signal),
    Gate("determined", f"determined by the data: no fitted parameter of the effect ended at (within "
         f"{BOUND_TOL:g} relative of) a bound of its refit, other than a bound that is a limit of the kind's law "
         f"(a friction smoothing at its sharpest is sign(v)), e.g. a flexible mode's damping ratio at its lower bound "
         f"(a lightly damped resonance fitted to a line of the input)", _determined),
    Gate("plausible", _plausible_rule(), _plausible),
    Gate("generalises", "it generalises: with validation records (--validate) it lowers their NRMSE (the parameters "
         "held, only their initial states estimated); one that removes less than half as much of their residual as "
         "of the training records' is kept but reported as generalising only partly", _generalises),
)

#: the rule that decides among the refits that pass every gate
ROUND_RULE = ("it lowers the BIC of the current model; the lowest BIC of the round wins (refits within 2 of it "
              "are named in the evidence as equally consistent with the data), unless the best refits are a close "
              "call (their BIC counted on the effective samples of their residuals within 6): then the best two are "
              "each followed by their best next effect (the next round, with the same gates) and the pair with the "
              "lowest BIC decides (the greedy choice stays unless another pair is lower by more than 2); the other "
              "kinds of the best refit's family (restoring or dissipative laws of an element) at its site are "
              "refitted in the round too, and after the last round an effect is swapped for such a rival that "
              "passed every gate in its round when, with every other effect in the model, the rival passes every "
              "gate as the last effect added and lowers the BIC by more than 2")


def evaluate(ctx: RefitContext) -> list[GateResult]:
    """Run the gates in order, stopping at the first that fails; returns every verdict reached."""
    out = []
    for g in GATES:
        r = g.check(ctx)
        out.append(r)
        if not r.passed:
            break
    return out


def rules_text() -> str:
    """The acceptance rules in words, from :data:`GATES` and :data:`ROUND_RULE`."""
    items = "; ".join(f"({i}) {g.rule}" for i, g in enumerate(GATES, 1))
    return f"A refit is accepted when all of these hold: {items}; and ({len(GATES) + 1}) {ROUND_RULE}."


def contribution(setup0: Setup, res2: FitResult, sig: dict) -> tuple[float, float]:
    """RMS change of the outputs when the new effect of ``res2`` is switched off (max over channels).

    Returns it in noise standard deviations (``sig`` per channel, weighted units) and in the
    measured channel's standard deviation (the weighted units themselves).
    """
    best_noise, best_sig = 0.0, 0.0
    P = setup0.vector(res2.values)
    nch = len(setup0.channels)
    off = 0
    for k, trial in enumerate(setup0.trials):
        N = trial.t.size
        o = setup0.sim.simulate_batch(trial, P[:, None], np.asarray(res2.x0[k])[:, None], signals=False)
        r_off = setup0.residual(k, o, 0).reshape(nch, N)
        r_on = res2.residual[off: off + nch * N].reshape(nch, N)
        off += nch * N
        for i, c in enumerate(setup0.channels):
            d = float(np.sqrt(np.mean((r_off[i] - r_on[i]) ** 2)))
            best_noise = max(best_noise, d / max(sig.get(c, 0.0), 1e-12))
            best_sig = max(best_sig, d)
    return best_noise, best_sig
