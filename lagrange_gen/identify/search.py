"""The closing-the-loop cycle: fit, trace, add the best effect, refit, repeat.

:func:`identify` is what ``python -m lagrange_gen fit`` runs, as a pipeline of small steps:
:func:`prepare` (the model, the records and one compiled superset model),
the declared fit (``before``) and its warnings, then rounds (:func:`search_round`): polish the
current fit if it stopped on its budget, rank the candidate effects on the residual
(:func:`~.trace.score_candidates`), refit the best few in full (:func:`refit_candidate`) and the
other kinds of the best one's family at its site (:func:`~.sites.site_alternatives`) and the best
one's kind at the sites whose screen scores come close (:func:`~.sites.other_sites`), judge
each by the acceptance gates (:mod:`.gates`), keep the one with the lowest BIC if it lowers the
BIC of the current model (:func:`select`), and repeat while another effect pays for itself; last,
an effect chosen over a rival of its family at its site is swapped for it when, with every other
effect in, the rival passes every gate and lowers the BIC (:func:`~.swap.swap_stand_ins`).
When the best refits are a close call on the effective samples (:func:`effective_bic_gap`), the
best two are each followed one round further and the pair with the lower BIC decides
(:func:`look_ahead`).
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from lagrange_gen.derivation.derive import derive
from lagrange_gen.common.errors import DataError, LagrangeGenError, ModelError
from lagrange_gen.definition.inputs import intersample_modes
from lagrange_gen.definition.loader import load_model
from lagrange_gen.definition.model import Model
from lagrange_gen.identify.data import Record, check_against
from lagrange_gen.identify.diagnostics import fit_warnings, record_warnings
from lagrange_gen.identify.effects import Superset, source_lines
from lagrange_gen.identify.effects.superset import delayable_inputs, own_stiffness
from lagrange_gen.identify.fit import FitResult, Setup, fit
from lagrange_gen.identify.sim import TrialInputs
from lagrange_gen.identify.restart import better, needs_restart, restart
from lagrange_gen.identify.sites import SITE_FACTOR, other_sites, site_alternatives
from lagrange_gen.identify.swap import swap_stand_ins
from lagrange_gen.identify.gates import RefitContext, contribution, evaluate
from lagrange_gen.identify.trace import Scored, analyse, family_sizes, noise_rss, refit_test, score_candidates

__all__ = ["identify", "Outcome", "Step", "prepare", "search_round", "round_trials", "refit_candidate", "select",
           "accept", "look_ahead", "effective_bic_gap", "site_alternatives", "other_sites"]


@dataclass
class Step:
    """One accepted effect: the scored candidate, the refit and its evidence."""

    scored: Scored
    result: FitResult
    values: dict
    bic_before: float
    bic_after: float
    alternatives: list = field(default_factory=list)
    #: the other kinds of its family at its site that passed every gate in its round, ``[(scored, refit values
    #: by name)]``: the swap step's candidates (:func:`~.swap.swap_stand_ins`)
    rivals: list = field(default_factory=list)


@dataclass
class Outcome:
    """Everything the report needs."""

    model_name: str
    model_path: str
    data_paths: list
    channels: list
    samples: int
    free: list
    before: FitResult
    after: FitResult
    before_setup: Setup
    after_setup: Setup
    steps: list
    ranking: list
    analysis_before: dict
    analysis_after: dict
    lines: list
    peak: dict | None
    timings: dict
    notes: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    intersample: dict = field(default_factory=dict)
    hold: dict | None = None
    validation: dict | None = None


#: BIC difference below which two refits count as equally consistent with the data (Kass & Raftery:
#: differences under 2 are "not worth more than a bare mention")
TIE_BIC = 2.0
#: evaluation budget of a candidate's refit in full
REFIT_NFEV = 30
#: budget for continuing a fit that stopped on its budget (before the next round, and an accepted refit)
POLISH_NFEV = 80
#: the linearised scoring is a screen: when fewer than ``refit_top`` candidates pass its test, the best
#: others whose corrected p is below this are refitted in full too.  Its test counts the effective samples
#: of the regression's residual, and an effect whose law is far from linear in its parameters at the
#: scoring's operating point (a smoothed Coulomb friction) is underrated; its refit must still pass every gate
SCREEN_ALPHA = 0.05
#: the best refits of a round whose BIC on the effective samples (:func:`effective_bic_gap`) differ by less
#: than this are a close call (Kass & Raftery: under 6 is at most "positive", not "strong" evidence), and
#: the search looks two effects ahead to choose among them
LOOKAHEAD_BIC = 6.0
#: the most refits looked ahead in a close call, the greedy choice included (the width of the beam)
LOOKAHEAD_WIDTH = 2


@dataclass
class RoundData:
    """One round's scoring and refits: ``scored`` (best first), the residual ``peak``, the ``trials``
    that passed every gate (``(bic, scored, refit, setup, values)``) and the ``reason`` in words when
    nothing can be added ('' otherwise)."""

    scored: list
    peak: dict | None
    trials: list
    reason: str = ""


@dataclass
class SearchState:
    """The search between rounds: the current model and fit, what was added and ranked so far."""

    setup: Setup
    current: FitResult
    before: FitResult
    free: list
    declared: dict
    taken: set
    record_s: float
    steps: list = field(default_factory=list)
    ranked: dict = field(default_factory=dict)
    rounds_of: dict = field(default_factory=dict)
    peak0: dict | None = None
    next_round: RoundData | None = None
    #: validation records judging the refits (``--validate``, :class:`~.generalise.ValidationSet`), or None
    validation: object = None


def _site_rank(model):
    """Declaration order of the sites of a model (elements, coordinates, outputs) for breaking exact ties."""
    names = (list(getattr(model, "elements", {}) or {}) + [getattr(c, "name", str(c)) for c in model.q]
             + list(getattr(model, "outputs", {}) or {}))
    pos = {n: i for i, n in enumerate(names)}

    def rank(site: str) -> tuple:
        parts = [p.strip() for p in str(site).split(",")]
        return tuple(pos.get(p, len(pos)) for p in parts), str(site)

    return rank


def resolve_free(model: Model, free: list[str] | None) -> list[str]:
    """The parameters to estimate: ``free`` checked against the model, or those declared ``free=True``."""
    names = dict(model.parameter_info.items())
    if free is None:
        return [n for n, p in names.items() if p.free]
    if not free:
        raise ModelError(f"--free names no parameter: give the parameters to estimate, comma separated "
                         f"(the parameters of {model.name!r} are {', '.join(names) or 'none'}), or leave --free out "
                         f"to estimate those declared free=True")
    unknown = [n for n in free if n not in names]
    if unknown:
        raise ModelError(f"--free names unknown parameter(s) {', '.join(unknown)}; the parameters of "
                         f"{model.name!r} are {', '.join(names) or 'none'}")
    return list(free)


def prepare(model_path: str, data_paths: list[str], free: list[str] | None, backend: str, *,
            ignore_unknown: bool = False, log=None, intersample=None, model: Model | None = None):
    """Load the model and the records and build the one superset model of the search.

    The model file is loaded once (or ``model``, already loaded from it, is used) and derived
    once as declared (its independent coordinates and half DOF decide the sites); every effect of
    the library is then attached to that same ``Model`` object at every site, switched off
    (:meth:`~.effects.Superset.attach`), and the result derived once more: the superset model
    the search compiles.  ``intersample`` (one mode for every input, or None: the model file's)
    is how the inputs are reconstructed between their samples.  Returns ``(model, free names,
    records, setup)``: ``model`` is the superset model object (its declared part unchanged); the
    names the declared model defines are ``setup.superset.declared_names``.
    """
    if model is None:
        model = load_model(model_path)
    modes = intersample_modes([f.func.__name__ for f in model.u], getattr(model, "intersample", {}), intersample)
    free = resolve_free(model, free)
    if not data_paths:
        raise DataError("no data file given")
    records = [check_against(p, [f.func.__name__ for f in model.u], list(model.outputs), ignore_unknown=ignore_unknown,
                             log=log) for p in data_paths]
    try:
        eom = derive(model)
    except LagrangeGenError:
        raise
    except Exception as exc:  # noqa: BLE001 - a model that does not derive is bad input
        raise ModelError(f"model {model.name!r} ({model_path}) does not derive: {type(exc).__name__}: {exc}") from None
    half = set(eom.half_dof)
    rate_linear = {n for n, e in model.elements.items() if sp.sympify(e.deflection).atoms(sp.Function) & half}
    names = set(model.names)
    # loads act on the independent coordinates
    sup = Superset({n: e.stiffness is not None for n, e in model.elements.items()},
                   [c.func.__name__ for c in eom.q], names, rate_linear, list(model.outputs),
                   [f.func.__name__ for f in model.u], delayable_inputs(model),
                   parallel={n for n, e in model.elements.items() if e.stiffness is not None} - own_stiffness(model, free))
    try:
        sup.attach(model)
    except LagrangeGenError as exc:
        raise ModelError(f"attaching the candidate effects to {model.name!r} failed: {exc}") from None
    sup.declared_names = frozenset(names)
    setup = Setup.create(model, records, free, backend=backend, superset=sup, intersample=modes)
    return model, free, records, setup


def _over_budget(res: FitResult, what: str, log) -> None:
    if "simulation budget" in res.message:
        log(f"{what}: stopped: {res.message}")


def polish(st: SearchState, log) -> None:
    """Continue the current fit to convergence if it stopped on its budget.

    A candidate must not be accepted for the gain that the previous refit had simply not reached yet.
    """
    if st.current.converged:
        return
    cur = st.current
    pol = fit(st.setup, dict(cur.values), max_nfev=POLISH_NFEV, x0_start=[np.asarray(x) for x in cur.x0])
    _over_budget(pol, "the current model's refit to convergence", log)
    if pol.rss < cur.rss:
        log(f"current model refitted to convergence: NRMSE total {cur.nrmse_total:.4f} -> {pol.nrmse_total:.4f}")
        st.current = pol
        if not st.steps:
            st.before = pol
        else:
            st.steps[-1].result = pol
            st.steps[-1].bic_after = pol.bic()


def refit_candidate(st: SearchState, s: Scored, log) -> tuple[FitResult, Setup] | None:
    """Refit the current model with candidate ``s`` switched on, in full (nonlinear simulation).

    Starts from the current fit and the scoring's estimates; when the missing effect has driven a
    declared parameter more than a decade from its declared value, also from the declared values;
    and from the kind's own extra starts (:meth:`~.effects.EffectKind.refit_starts`).  The refit
    with the lowest residual is kept; when it diverged or gained nothing it is restarted from
    backtracked starts (:func:`~.restart.restart`: the effect's amplitudes a fraction of the
    estimate, towards the current fit, where the linearisation holds).
    """
    c = s.cand
    cur = st.current
    for p in c.spec.params:
        if p.sign == "any" and c.init.get(p.key, 0.0) == 0.0:
            c.init[p.key] = 1e-9
    names = c.param_names()
    bounds = {names[k]: b for k, b in c.spec.refit_bounds(c, st.record_s).items()}
    far = [n for n in st.free if st.declared[n] > 0 and cur.values.get(n, 0) > 0
           and abs(np.log10(cur.values[n] / st.declared[n])) > 1.0]
    starts = [dict(cur.values)]
    if far:
        starts.append({**cur.values, **{n: st.declared[n] for n in far}})
    starts += [{**cur.values, **extra} for extra in c.spec.refit_starts(c, st.setup, dict(cur.values))]
    try:
        st2 = st.setup.with_effect(c, bounds)
        res2 = None
        for start in starts:
            start.update({names[k]: v for k, v in c.init.items()})
            r_ = fit(st2, start, max_nfev=REFIT_NFEV, x0_start=[np.asarray(x) for x in cur.x0])
            if res2 is None or better(r_, res2):
                res2 = r_
        if needs_restart(res2, cur.rss):
            res2 = restart(st2, c, starts[0], res2, cur, st.declared, REFIT_NFEV, log,
                            f"refit of {c.kind} at {c.site}")
        _over_budget(res2, f"refit of {c.kind} at {c.site}", log)
    except LagrangeGenError as exc:
        log(f"refit with {c.kind} at {c.site} failed: {exc}")
        return None
    return res2, st2



def judge(st: SearchState, s: Scored, res2: FitResult, n_tests: int, noise: tuple, log,
          bounds: dict | None = None) -> tuple[bool, dict]:
    """Run the acceptance gates on a refit; record its statistics in ``s.refit`` and log the verdict."""
    c, cur = s.cand, st.current
    vals = {k: res2.values.get(n, c.init.get(k)) for k, n in c.param_names().items()}
    fst, p_adj, neff, n_white = refit_test(st.setup, cur, res2, n_tests)
    rss_noise, sig_noise = noise
    excess = cur.rss - rss_noise
    contrib, signal = contribution(st.setup, res2, sig_noise)
    ctx = RefitContext(st.setup, cur, c, res2, vals, st.record_s, validation=st.validation,
                       bounds=dict(bounds or {}))
    ctx.stats = {"nrmse_total": res2.nrmse_total, "bic": res2.bic(), "F": fst, "p": p_adj, "n_eff": neff,
                 "n_white": n_white, "family": n_tests,
                 "share": (cur.rss - res2.rss) / excess if excess > 0 else 0.0, "contribution": contrib,
                 "signal": signal}
    verdicts = evaluate(ctx)
    failed = [g for g in verdicts if not g.passed]
    s.refit = dict(ctx.stats, gates=[(g.gate, g.passed, g.reason) for g in verdicts])
    why = f" -- rejected: {failed[0].reason}" if failed else ""
    if not failed and (ctx.stats.get("validation") or {}).get("partly"):
        from lagrange_gen.identify.generalise import partly_sentence
        if "generalises only partly" not in s.evidence:
            s.evidence += "; " + partly_sentence(ctx.stats["validation"])
    log(f"refit {c.kind} at {c.site}: NRMSE {res2.nrmse_total:.4f}, BIC {res2.bic():.1f} "
        f"(current {cur.bic():.1f}; F = {fst:.3g} on {n_white} whitened samples, p = {p_adj:.2g} over {n_tests} "
        f"test(s) of {c.kind}; {neff:.0f} Bartlett-effective samples; "
        f"{100 * ctx.stats['share']:.0f} % of the excess over the noise, contribution {contrib:.2f} noise std, "
        f"{signal:.2g} signal std){why}")
    return not failed, vals


def _same(b0: float, b1: float) -> bool:
    """Two BIC equal up to rounding (refits the data cannot tell apart)."""
    return abs(b1 - b0) <= 1e-9 * abs(b0) + 1e-6


def _order(st: SearchState, trials: list) -> list:
    """The refits that passed every gate, best first: the lowest BIC, exact ties to the site declared first.

    Refits the data cannot tell apart (equal BIC up to rounding, e.g. a constant load on either node
    of a spring in series with a damper, seen through the same outputs) are decided by the site
    declared first.  Returns a new list.
    """
    trials = sorted(trials, key=lambda x: x[0])
    b0 = trials[0][0]
    same = [x for x in trials if _same(b0, x[0])]
    if len(same) > 1:
        rank = _site_rank(st.setup.model)
        first = min(same, key=lambda x: rank(x[1].cand.site))
        trials.remove(first)
        trials.insert(0, first)
    return trials


def _tie_evidence(trials: list) -> None:
    """Name in the evidence of ``trials[0]`` the refits within :data:`TIE_BIC` of it, as equally consistent."""
    bic, s = trials[0][0], trials[0][1]
    alike = [x for x in trials[1:] if abs(x[0] - bic) < TIE_BIC]
    if alike:
        s.evidence += ("; the measured channels cannot tell it from " +
                       ", ".join(f"{x[1].cand.kind} at {x[1].cand.site} (BIC difference {x[0] - bic:.2g})"
                                 for x in alike) +
                       f": their refits fit equally well (BIC within {TIE_BIC:g}); a record of another output "
                       f"may separate them")


def select(st: SearchState, trials: list) -> tuple:
    """The refit to accept among those that passed every gate: the lowest BIC (one step ahead).

    Sorts ``trials`` in place (:func:`_order`) and names the refits within :data:`TIE_BIC` of the
    chosen one in its evidence (:func:`_tie_evidence`).
    """
    trials[:] = _order(st, trials)
    _tie_evidence(trials)
    return trials[0]


def _remember(st: SearchState, scored: list, rnd: int) -> None:
    """Keep every (kind, site)'s best score over the rounds, for the ranking."""
    for s in scored:
        key = (s.cand.kind, s.cand.site)
        if key not in st.ranked or s.score > st.ranked[key].score:
            if key in st.ranked and st.ranked[key] is not s:
                s.evidence += f"; in round {st.rounds_of[key]} it scored {st.ranked[key].score:.3g}"
            st.ranked[key] = s
            st.rounds_of[key] = rnd


def _marked(cands: list, log, marker: str, why: str) -> list:
    """``cands`` with ``why`` logged and added to each one's evidence (once: ``marker`` finds it there)."""
    for s in cands:
        log(f"{s.cand.kind} at {s.cand.site} is {why}")
        if marker not in s.evidence:
            s.evidence += "; " + why
    return cands


def round_trials(st: SearchState, refit_top: int, log) -> RoundData | str:
    """Score the candidates on the current residual, refit the best few in full and judge them.

    The refitted ones are the ``refit_top`` best that pass the scoring's test and, when fewer pass,
    the best others whose corrected p is below :data:`SCREEN_ALPHA` (the linearised test is a screen
    only; the refit in full must pass the same test, and every other gate, to count); then the other
    kinds of the best passing refit's family at its site (:func:`site_alternatives`), after refits at
    the rival sites whose screen scores come within :data:`SITE_FACTOR` of its own
    (:func:`other_sites`).  Returns the
    round's :class:`RoundData`, or the reason in words when there is nothing to refit.
    """
    polish(st, log)
    scored, peak = score_candidates(st.setup, st.current, st.taken, log=log)
    if peak is not None and peak["explained"]:
        log(f"residual line at {peak['frequency']:.3f} Hz is explained by the inputs "
            f"({peak['explained_by'] or 'coherence %.2f' % peak['coherence']}): no harmonic candidate")
    passing = [s for s in scored if s.passes][:refit_top]
    promising = [s for s in scored if not s.passes and s.physical and s.score > 0 and s.p_value < SCREEN_ALPHA]
    chosen = passing + promising[:max(refit_top - len(passing), 0)]
    data = RoundData(scored, peak, [])
    if not chosen:
        data.reason = "no candidate explains the residual better than chance: nothing added"
        return data
    for s in chosen[len(passing):]:
        why = (f"refitted in full although its linearised test is not significant (corrected p = {s.p_value:.2g}, "
               f"below the screening level {SCREEN_ALPHA:g}; the refit's own test decides)")
        log(f"{s.cand.kind} at {s.cand.site} is {why}")
        if "refitted in full although" not in s.evidence:
            s.evidence += "; " + why
    noise = noise_rss(st.setup, st.current.residual)
    family = family_sizes(scored)

    def refit_all(todo: list) -> None:
        for s in todo:
            got = refit_candidate(st, s, log)
            if got is None:
                continue
            res2, st2 = got
            n_tests = family.get(s.cand.kind, 1) * s.cand.spec.search_width(peak)
            ok, vals = judge(st, s, res2, n_tests, noise, log, st2.bounds)
            if ok:
                data.trials.append((res2.bic(), s, res2, st2, vals))

    refit_all(chosen)
    if data.trials:
        best = _order(st, data.trials)[0][1]
        extra = other_sites(best, scored, chosen)
        refit_all(_marked(extra, log, "at another site than",
                          f"refitted in full at another site than {best.cand.kind} at {best.cand.site} (a candidate "
                          f"there scores within {SITE_FACTOR:g} of it: the screen's scores do not rank the sites)"))
        chosen = chosen + extra
        best = _order(st, data.trials)[0][1]
        refit_all(_marked(site_alternatives(best, scored, chosen), log, "as an alternative of",
                          f"refitted in full as an alternative of {best.cand.kind} at its site "
                          f"({best.cand.spec.family} kinds at one site are nearly collinear at first order: their "
                          f"scores do not rank them)"))
    if not data.trials:
        data.reason = ("no refit passes every gate (fitted, physical, significant, material, determined, plausible): "
                       "nothing more added")
    elif _order(st, data.trials)[0][0] >= st.current.bic():
        data.reason = "the best refit does not lower the BIC: nothing more added"
    return data


def accept(st: SearchState, trial: tuple, log) -> None:
    """Add the effect of ``trial`` (``(bic, scored, refit, setup, values)``) to the search state.

    A refit that stopped on its budget is first continued to convergence.
    """
    bic, s, res2, st2, vals = trial
    if not res2.converged:
        pol = fit(st2, dict(res2.values), max_nfev=POLISH_NFEV, x0_start=[np.asarray(x) for x in res2.x0])
        _over_budget(pol, f"the refit with {s.cand.kind} at {s.cand.site} continued", log)
        if pol.rss < res2.rss:
            log(f"refit with {s.cand.kind} at {s.cand.site} continued to convergence: NRMSE total "
                f"{res2.nrmse_total:.4f} -> {pol.nrmse_total:.4f}")
            res2, bic = pol, pol.bic()
    st.steps.append(Step(s, res2, vals, st.current.bic(), bic, []))
    st.taken |= set(s.cand.param_names().values()) | {s.cand.label}
    st.current, st.setup = res2, st2
    log(f"added {s.cand.kind} at {s.cand.site}: NRMSE total {res2.nrmse_total:.4f}")


def effective_bic_gap(a: tuple, b: tuple) -> tuple[float, float]:
    """BIC of refit ``b`` minus that of refit ``a`` counted on their effective samples.

    ``n ln(RSS_b / RSS_a) + (k_b - k_a) ln n`` with ``n`` the smaller effective sample size of the two
    refit residuals (:func:`~.trace.effective_samples`): the evidence the data carry, where the BIC of
    the search (:meth:`~.fit.FitResult.bic`) counts every sample as independent.  Returns ``(gap, n)``.
    """
    n = max(min(a[1].refit.get("n_eff", 0.0), b[1].refit.get("n_eff", 0.0)), 2.0)
    gap = n * np.log(max(b[2].rss, 1e-300) / max(a[2].rss, 1e-300)) + (b[2].n_params - a[2].n_params) * np.log(n)
    return float(gap), float(n)


def _branch(st: SearchState, trial: tuple, refit_top: int, log) -> tuple:
    """The search one round ahead of ``trial``: a copy of ``st`` with its effect added, and the next round.

    Returns ``(bic of the pair, the follow-up trial or None, the state, its next round's data)``; the
    pair ends at the one effect when no follow-up passes every gate and lowers the BIC.
    """
    c = trial[1].cand
    sub = (lambda m: log(f"lookahead after {c.kind} at {c.site}: {m}"))
    br = dataclasses.replace(st, taken=set(st.taken), steps=list(st.steps), ranked=dict(st.ranked),
                             rounds_of=dict(st.rounds_of), next_round=None)
    accept(br, trial, sub)
    data = round_trials(br, refit_top, sub)
    if data.reason:
        sub(data.reason)
        return br.current.bic(), None, br, data
    follow = _order(br, list(data.trials))[0]
    return follow[0], follow, br, data


def _missed(data: RoundData) -> str:
    """The refits of a round that failed a gate, best BIC first, in words ('' when none was refitted)."""
    tried = sorted((x for x in data.scored if x.refit and any(not g[1] for g in x.refit.get("gates", []))),
                   key=lambda y: y.refit["bic"])
    if not tried:
        return ""
    out = []
    for x in tried:
        r = x.refit
        gate = next(g for g in r["gates"] if not g[1])[0]
        out.append(f"{x.cand.kind} at {x.cand.site} (NRMSE {r['nrmse_total']:.4f}, corrected p = {r['p']:.2g} on "
                   f"{r['n_eff']:.0f} effective samples) failed the {gate} gate")
    return " (" + "; ".join(out) + ")"


def look_ahead(st: SearchState, close: list, refit_top: int, log) -> tuple:
    """Choose among close refits by the BIC of each followed by its best follow-up (a beam of width ``len(close)``).

    ``close`` are the round's best refits, the greedy choice first.  Each is added to a copy of the
    search state and the next round is run on it (:func:`_branch`); the first effect of the pair
    with the lowest BIC is chosen, unless it is within :data:`TIE_BIC` of the greedy choice's pair
    (then the greedy choice stays).  Returns ``(chosen trial, its branch state, its next round's data,
    evidence sentence)``.
    """
    branches = [(t, *_branch(st, t, refit_top, log)) for t in close]
    k = min(range(len(branches)), key=lambda i: (branches[i][1], i))
    if branches[k][1] > branches[0][1] - TIE_BIC:  # pairs that fit equally well: the greedy choice stays
        k = 0
    gap, n = effective_bic_gap(close[0], close[1])

    def name(t):
        return f"{t[1].cand.kind} at {t[1].cand.site}"

    parts = []
    for t, pair_bic, follow, br, data in branches:
        then = f"then {name(follow)}" if follow is not None else "then nothing that passes every gate" + _missed(data)
        parts.append(f"{name(t)} (BIC {t[0]:.1f}) {then}: BIC {pair_bic:.1f}, NRMSE "
                     f"{(follow[2] if follow is not None else br.current).nrmse_total:.4f}")
    chosen = branches[k]
    how = ("the greedy choice is kept" if k == 0 else
           f"the two-step choice replaces the greedy {name(close[0])}")
    ev = (f"looked two effects ahead (a close call: the refits of {name(close[0])} and {name(close[1])} differ by "
          f"{abs(gap):.2g} in BIC on their ~{n:.0f} effective samples, within {LOOKAHEAD_BIC:g}): " + "; ".join(parts) +
          f"; the pair with the lowest BIC starts with {name(chosen[0])}, {how}")
    log(ev)
    return chosen[0], chosen[3], chosen[4], ev


def search_round(st: SearchState, rnd: int, refit_top: int, log, max_effects: int | None = None) -> bool:
    """One round: score, refit the best few, judge them, accept the best. False when nothing was added.

    When the best refits that pass every gate are a close call (within :data:`LOOKAHEAD_BIC` on the
    effective samples, :func:`effective_bic_gap`) and another round may follow, the best
    :data:`LOOKAHEAD_WIDTH` are each refitted with their best follow-up and the pair decides
    (:func:`look_ahead`); the chosen branch's next round is kept for the next call.
    """
    data, st.next_round = st.next_round, None
    if data is None:
        data = round_trials(st, refit_top, log)
    else:
        log(f"round {rnd}: the scoring and refits of the lookahead (above) are reused")
    if rnd == 1:
        st.peak0 = data.peak
    _remember(st, data.scored, rnd)
    if data.reason:
        log(data.reason)
        return False
    trials = _order(st, data.trials)
    best = trials[0]
    close = [x for x in trials[1:] if x[0] < st.current.bic() and not _same(best[0], x[0])
             and effective_bic_gap(best, x)[0] < LOOKAHEAD_BIC]  # exact ties: the site rule of _order
    ev = ""
    if close and (max_effects is None or rnd < max_effects) and LOOKAHEAD_WIDTH > 1:
        chosen, br, nxt, ev = look_ahead(st, [best] + close[:LOOKAHEAD_WIDTH - 1], refit_top, log)
        trials.remove(chosen)
        trials.insert(0, chosen)
        _tie_evidence(trials)
        st.setup, st.current, st.steps, st.taken = br.setup, br.current, br.steps, br.taken
        st.next_round = nxt
        step = st.steps[-1]
        log(f"added {chosen[1].cand.kind} at {chosen[1].cand.site}: NRMSE total {step.result.nrmse_total:.4f}")
    else:
        _tie_evidence(trials)
        accept(st, trials[0], log)
        step = st.steps[-1]
    step.alternatives = [(x[1].cand.kind, x[1].cand.site, x[0]) for x in trials[1:]]
    c = step.scored.cand
    step.rivals = [(x[1], dict(x[2].values)) for x in trials[1:]
                   if c.spec.family and x[1].cand.spec.family == c.spec.family and x[1].cand.sites == c.sites]
    if ev:
        step.scored.evidence += "; " + ev
    return True


#: a search on more samples than this (all records) runs on a window of them: the first
#: ``SEARCH_SAMPLES / total`` of every record (see :func:`window`)
SEARCH_SAMPLES = 100_000
#: the window keeps at least this many samples of every record
MIN_WINDOW = 2_000


def window(setup: Setup, n_max: int | None = None) -> Setup | None:
    """``setup`` on the first part of every record (``n_max`` samples in all), or None when it is short.

    The candidate search of a long record runs on this window: a window from the start of each
    record keeps the meaning of its initial state (estimated at ``t_0``, so the fit on the window
    starts the fit on the whole record), and the channels keep the scales of the whole records (the
    weighted residuals compare).  Every record is cut at the same fraction of its length.
    """
    n_max = SEARCH_SAMPLES if n_max is None else int(n_max)
    total = setup.n_samples
    if total <= n_max:
        return None
    frac = n_max / total
    recs, trials = [], []
    for r, tr in zip(setup.records, setup.trials):
        m = min(r.t.size, max(MIN_WINDOW, int(np.ceil(frac * r.t.size))))
        recs.append(Record(r.path, r.t[:m], {n: v[:m] for n, v in r.inputs.items()},
                           {c: y[:m] for c, y in r.measured.items()}, list(r.ignored)))
        trials.append(TrialInputs(r.t[:m], {n: v[:m] for n, v in tr.raw.items()}, dict(tr.intersample)))
    return dataclasses.replace(setup, records=recs, trials=trials)


def on_records(setup: Setup, full: Setup) -> Setup:
    """``setup`` (a search state on a window: its effects and input modes) on the records of ``full``."""
    modes = dict(setup.trials[0].intersample)
    trials = [TrialInputs(tr.t, dict(tr.raw), modes) for tr in full.trials]
    return dataclasses.replace(setup, records=list(full.records), trials=trials)


def _whole(setup_w: Setup, full: Setup, res_w: FitResult, log, what: str) -> tuple[Setup, FitResult]:
    """Refit ``res_w`` (fitted on the window) on the whole records, starting from its estimates."""
    setup = on_records(setup_w, full)
    res = fit(setup, dict(res_w.values), max_nfev=POLISH_NFEV, x0_start=[np.asarray(x) for x in res_w.x0])
    log(f"{what} refitted on the whole records: NRMSE total {res.nrmse_total:.4f} ({res.nfev} evaluations)")
    return setup, res


def _warnings(setup: Setup, records: list, before: FitResult, after: FitResult, p_declared, added: bool) -> list[str]:
    out = [f"record {r.path!r}: column(s) {', '.join(map(repr, r.ignored))} are neither t, an input nor an output "
           f"of the model: ignored" for r in records if r.ignored]
    out += record_warnings(setup, before, p_declared)
    out += fit_warnings(before, "declared model fit")
    if added:
        out += fit_warnings(after, "final fit")
    return out


def identify(model_path: str, data_paths: list[str], free: list[str] | None = None, backend: str = "auto",
             max_effects: int = 3, refit_top: int = 3, log=print, ignore_unknown: bool = False,
             intersample: str | None = None, validate: list[str] | None = None,
             model: Model | None = None) -> Outcome:
    """Run the whole cycle on a model file and measured CSV records.

    Parameters
    ----------
    model_path : str
        The declared model file.
    data_paths : list of str
        One CSV per record (trial).
    free : list of str, optional
        Parameters to estimate instead of those declared ``free=True``.
    backend : str
        Simulator back end (see :mod:`lagrange_gen.identify.sim`).
    max_effects : int
        Most effects added.
    refit_top : int
        How many of the best passing candidates are refitted in full at each round.
    log : callable
        Progress messages; warnings are logged as ``warning: ...`` too.
    intersample : {"zoh", "foh", "spline"}, optional
        Reconstruction of every input between its samples (default: the model file's, else spline);
        the other reconstructions are scored as candidates (:func:`~lagrange_gen.identify.holdout.intersample_candidate`).
    validate : list of str, optional
        Records the fit does not see: NRMSE before and after on them (:func:`~lagrange_gen.identify.holdout.validation`).
    model : Model, optional
        The model already loaded from ``model_path`` (the file is then not loaded again); it
        becomes the search's superset model (the effects are attached to it).
    """
    from lagrange_gen.identify.holdout import intersample_candidate, validation

    t_start = time.perf_counter()
    model, free, records, setup = prepare(model_path, data_paths, free, backend, ignore_unknown=ignore_unknown, log=log,
                                          intersample=intersample, model=model)
    names = setup.superset.declared_names
    log(f"model {model.name}: {setup.sim.n} coordinates, {len(free)} free parameters, back end {setup.sim.backend}; "
        f"{len(records)} record(s), {setup.n_samples} samples, channels {', '.join(setup.channels)}; "
        f"built with every candidate effect switched off ({time.perf_counter() - t_start:.1f} s)")
    t0 = time.perf_counter()
    notes = []
    win = window(setup)
    search_setup = win or setup
    if win is not None:
        notes.append(f"long record: the declared fit and the candidate search ran on the first {win.n_samples} of "
                     f"the {setup.n_samples} samples (the first {100 * win.n_samples / setup.n_samples:.1f} % of every "
                     f"record); the declared and the final model were then refitted on the whole records")
        log(notes[-1])
    before = fit(search_setup)
    timings = {"build_s": t0 - t_start, "fit_declared_s": time.perf_counter() - t0}
    log(f"declared model fitted: NRMSE total {before.nrmse_total:.4f} ({before.nfev} evaluations)")
    declared = {n: float(setup.model.parameter_info[n].value) for n in free}
    st = SearchState(search_setup, before, before, free, declared, set(names),
                     min(float(r.t[-1] - r.t[0]) for r in search_setup.records))
    if validate:  # the refits are judged on them too (the generalises gate)
        from lagrange_gen.identify.generalise import load_validation
        st.validation = load_validation(list(validate), setup, ignore_unknown=ignore_unknown, log=log)
    t_search = time.perf_counter()
    hold = intersample_candidate(st, log)  # the other reconstructions of the inputs, before any effect
    timings["intersample_s"] = time.perf_counter() - t_search
    timings["rounds_s"] = []
    for rnd in range(1, max_effects + 1):
        t_r = time.perf_counter()
        more = search_round(st, rnd, refit_top, log, max_effects)
        timings["rounds_s"].append(time.perf_counter() - t_r)
        if not more:
            break
    t_sw = time.perf_counter()
    for ev in swap_stand_ins(st, judge, log):
        notes.append(f"swap step: {ev}")
    timings["swap_s"] = time.perf_counter() - t_sw
    if win is not None:  # the answer of the window, refitted on the whole records
        t_w = time.perf_counter()
        _, st.before = _whole(win, setup, st.before, log, "declared model")
        st.setup, st.current = (_whole(st.setup, setup, st.current, log, "final model")
                                if (st.steps or (hold or {}).get("accepted")) else (setup, st.before))
        timings["whole_records_s"] = time.perf_counter() - t_w
    for step in st.steps:
        v = (step.scored.refit or {}).get("validation") or {}
        if v.get("partly"):
            from lagrange_gen.identify.generalise import partly_sentence
            notes.append(f"{step.scored.cand.kind} at {step.scored.cand.site}: {partly_sentence(v)}")
    for step in st.steps:
        c = step.scored.cand
        step.values = {k: st.current.values.get(n, c.init.get(k)) for k, n in c.param_names().items()}
        c.spec.finalise(c, st.setup, st.current)
    # ranked, best first: the effects the search added (in the order added), then every other
    # candidate by its score
    order = {(s.scored.cand.kind, s.scored.cand.site): i for i, s in enumerate(st.steps)}
    ranking = sorted(st.ranked.values(), key=lambda s: (order.get((s.cand.kind, s.cand.site), len(order)), -s.score))
    lines = [ln for step in st.steps for ln in source_lines(step.scored.cand, step.values, True)]
    timings["search_s"] = time.perf_counter() - t_search
    timings["total_s"] = time.perf_counter() - t_start
    warns = _warnings(setup, records, st.before, st.current, setup.vector({}), bool(st.steps))
    for w in warns:
        log(f"warning: {w}")
    o = Outcome(model.name, model_path, list(data_paths), setup.channels, setup.n_samples, free, st.before,
                st.current, setup, st.setup, st.steps, ranking, analyse(setup, st.before),
                analyse(st.setup, st.current), lines, st.peak0, timings, notes=notes, warnings=warns,
                intersample=dict(st.setup.trials[0].intersample), hold=hold)
    if validate:
        o.validation = validation(o, list(validate), ignore_unknown=ignore_unknown, log=log)
        o.warnings = list(o.warnings) + list(o.validation.get("warnings", []))
    return o
