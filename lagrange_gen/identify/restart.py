"""Restarts of a refit whose start diverges or gains nothing: backtracked towards the linear model.

A candidate's refit (:func:`~.search.refit_candidate`, and a rival's in the swap step,
:func:`~.swap.swap_stand_ins`) starts from the scoring's first-order estimate of the effect, or
from a rival's values in another model.  For a nonlinear law that start can lie where the
simulation runs away (a Bouc-Wen loop fitted beside another effect, started in a model without
it; a Jenkins slider whose stretch starts far beyond its slip deflection), and the least-squares
fit then stops at once: every residual is the stand-in of a diverged run
(:attr:`~.fit.FitResult.diverged`), the Jacobian is zero, and the candidate would be judged "not
significant" though it was never fitted.

:func:`backtracked_starts` gives the restarts, tried in order until one neither diverges nor
gains nothing (:func:`needs_restart`):

1. the effect's amplitudes (the parameters its force is linear in and vanishes at,
   :attr:`~.effects.ParamSpec.amplitude`) at :data:`BACKTRACK` ``[0]`` of the start, its shape
   settings at the scoring's (the variant the screen simulated, ``cand.aux``): near zero the
   effect is a small change of the current fit, where the scoring's linearisation holds;
2. only when every start so far diverged: the same at :data:`BACKTRACK` ``[1]``, with the
   declared model's free parameters at their declared values too (the working point the model
   file states, where its simulation is known to run).  A refit that only gained nothing gets the
   first restart alone and keeps the declared parameters where they are: from the declared values
   a sensor gain trading against a mass and a damping (unidentifiable together) stood in for a
   better optimum on the EMPS-like record of ``tests/identify/test_search_lookahead.py``.

When every start diverges the refit is reported as not fitted (the ``fitted`` gate,
:mod:`.gates`), not as not significant.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from lagrange_gen.identify.fit import fit

__all__ = ["BACKTRACK", "needs_restart", "backtracked_starts", "start_note", "better", "restart"]

#: the fractions of the start's effect amplitudes the restarts take, in order
BACKTRACK = (0.3, 0.05)


def needs_restart(res: Any, base_rss: float) -> bool:
    """Whether refit ``res`` must be restarted: its simulation diverged, or it gained nothing over ``base_rss``
    (the residual sum of squares of the model without the effect; the effect at zero reproduces it)."""
    return bool(res.diverged) or not res.rss < base_rss


def backtracked_starts(cand: Any, start: dict, declared: dict) -> list[dict]:
    """The restarts of candidate ``cand``'s refit from ``start`` (by model parameter name), in order.

    ``declared`` holds the declared values of the model's free parameters (by name), used by the
    last restart.  Each restart is a full start dict (``start`` with the effect's values replaced).
    """
    names = cand.param_names()
    fixed = set(cand.fixed_keys())
    out = []
    for i, f in enumerate(BACKTRACK):
        s = dict(start)
        if i == len(BACKTRACK) - 1:
            s.update({n: v for n, v in declared.items() if n in s})
        for p in cand.spec.params:
            n = names[p.key]
            if p.key in fixed:
                continue
            if p.amplitude:
                v = float(start.get(n, cand.init.get(p.key, 0.0)))
                s[n] = f * v if v != 0.0 else v
            elif p.key in cand.aux and isinstance(cand.aux[p.key], (int, float)):
                s[n] = float(cand.aux[p.key])
        out.append(s)
    return out


def start_note(res: Any, base_rss: float) -> str:
    """Why a refit is restarted, in words."""
    if res.diverged:
        return "its simulation diverged from that start"
    return f"it gained nothing (residual {res.rss:.6g} against {base_rss:.6g} without it)"


def better(a: Any, b: Any) -> bool:
    """Refit ``a`` is better than ``b``: it did not diverge where ``b`` did, or has the lower residual."""
    if a.diverged != b.diverged:
        return not a.diverged
    return a.rss < b.rss


def restart(setup: Any, c: Any, start: dict, res: Any, base: Any, declared: dict, nfev: int, log: Any,
            what: str) -> Any:
    """Refit ``c`` in ``setup`` again from the backtracked starts (:func:`backtracked_starts`).

    ``res`` is the refit from ``start`` that diverged or gained nothing over ``base`` (the fit without
    the effect, whose initial states start each restart).  The restarts run in order until one
    neither diverges nor gains nothing; the best refit (:func:`better`) is returned.
    """
    best = res
    for i, s in enumerate(backtracked_starts(c, start, declared), start=1):
        if i > 1 and not best.diverged:  # a refit that only gained nothing gets one restart
            break
        safe = i == len(BACKTRACK)
        log(f"{what}: {start_note(best, base.rss)}; restarted from a backtracked start ({i}: its amplitudes at "
            f"{BACKTRACK[i - 1]:g} of the start{', the declared values' if safe else ''})")
        r = fit(setup, s, max_nfev=nfev, x0_start=[np.asarray(x) for x in base.x0])
        if better(r, best):
            best = r
        if not needs_restart(best, base.rss):
            break
    if best.diverged:
        log(f"{what}: could not be fitted (its simulation diverged from every start)")
    return best
