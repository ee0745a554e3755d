"""Asymmetric damping in an element: different slopes in compression and rebound."""
from __future__ import annotations

from types import SimpleNamespace

import sympy as sp

from lagrange_gen.identify.effects.base import Candidate, EffectKind, ParamSpec, SiteStats, register


def _element_damping(ctx, el: str) -> float:
    """The declared linear damping of element ``el`` at the refit's parameter values (0 if none)."""
    e = ctx.setup.model.elements[el]
    if e.damping is None:
        return 0.0
    cs = sp.sympify(e.damping)
    return float(cs.subs({s: ctx.refit.params.get(s.name, 0.0) for s in cs.free_symbols}))


@register
class AsymmetricDamping(EffectKind):
    """``asym*|v|`` added to an element's linear damping ``c v``: slopes ``c - asym`` and ``c + asym``.

    The element's force ``c v + asym |v|`` has the slope ``c_rebound = c + asym`` while the
    deflection grows (``v > 0``, extension) and ``c_compression = c - asym`` while it shrinks
    (``v < 0``).  The symmetric part is the element's own damping ``c`` (declared, free or not);
    the effect adds only the asymmetry, which is what is identifiable next to a free ``c``.
    The report gives both slopes in N s/m (the element's fitted ``c`` is read when the refit is
    judged, and again from the final fit, and kept in ``aux['c_base']``).
    """

    name = "asymmetric_damping"
    short = "asym"
    acts = "element"
    params = (ParamSpec("asym", "any"),)
    evidence = "the residual follows |v| of {site}'s deflection rate (a damper stiffer one way than the other)"
    nonlinear_in_rate = True
    shared = False
    plausibility_rule = "an asymmetric damper keeps both slopes (compression and rebound) positive"
    order = 32
    family = "dissipative"

    def law(self, p: dict, aux: dict, at):
        return p["asym"] * sp.Abs(at.v)

    def variants(self, stats: SiteStats) -> list[tuple[dict, float]]:
        return [({}, 1e-3 * stats.force_std / stats.v_rms)]

    def implausible(self, ctx) -> str:
        a = float(ctx.values.get("asym", 0.0))
        el = ctx.cand.sites[0]
        c = _element_damping(ctx, el)
        ctx.cand.aux["c_base"] = c
        if c - abs(a) <= 0:
            return (f"the slopes of {el} would be {c - a:.3g} N s/m in compression and {c + a:.3g} N s/m in "
                    f"rebound: one is not positive")
        return ""

    def finalise(self, cand: Candidate, setup, result) -> None:
        # the slopes are reported about the element's damping of the final fit, not of the round
        # the asymmetry was accepted in (a later effect, e.g. Coulomb friction, refits it)
        cand.aux["c_base"] = _element_damping(SimpleNamespace(setup=setup, refit=result), cand.sites[0])

    def report_params(self, cand: Candidate, values: dict) -> dict:
        a = float(values.get("asym", 0.0))
        c = float(cand.aux.get("c_base", 0.0))
        return {"c_compression": c - a, "c_rebound": c + a, "asymmetry": a}
