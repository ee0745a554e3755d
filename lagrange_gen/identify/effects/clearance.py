"""A clearance (bump stop) in an element: a stiffness acting only beyond a gap."""
from __future__ import annotations

import sympy as sp

from lagrange_gen.identify.effects.base import Candidate, EffectKind, ParamSpec, SiteStats, register

#: the gaps scored, as multiples of the element's RMS deflection in the current fit
GAP_FRACTIONS = (0.5, 1.0, 1.5, 2.0)


@register
class Clearance(EffectKind):
    """``stiffness*(|d| - gap)*sign(d)`` beyond the gap, nothing inside (``gap`` [m], ``stiffness`` [N/m])."""

    name = "clearance"
    short = "clearance"
    acts = "element"
    params = (ParamSpec("stiffness"), ParamSpec("gap", "+", False))
    evidence = "the residual appears only when |deflection| of {site} exceeds a gap"
    needs_stiffness = True
    order = 40
    family = "restoring"

    def law(self, p: dict, aux: dict, at):
        g, d = p["gap"], at.d
        return p["stiffness"] * (d - g + sp.Abs(d - g) + d + g - sp.Abs(d + g)) / 2

    def variants(self, stats: SiteStats) -> list[tuple[dict, float]]:
        return [({"gap": g * stats.d_rms}, 1e-3 * stats.force_std / stats.d_rms) for g in GAP_FRACTIONS]

    def variant_label(self, cand: Candidate) -> str:
        return f"gap = {cand.aux.get('gap', 0.0):.3g} m"

    def report_params(self, cand: Candidate, values: dict) -> dict:
        return {"gap": float(values.get("gap", cand.aux.get("gap", 0.0))), "stiffness": float(values["stiffness"])}
