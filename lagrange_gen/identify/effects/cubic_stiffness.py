"""A cubic stiffness term in an element: ``k3*d**3``."""
from __future__ import annotations

import numpy as np
import sympy as sp

from lagrange_gen.identify.effects.base import EffectKind, ParamSpec, SiteStats, register


@register
class CubicStiffness(EffectKind):
    """``k3*d**3`` on an element with a stiffness (``k3`` [N/m^3], either sign)."""

    name = "cubic_stiffness"
    short = "cubic"
    acts = "element"
    params = (ParamSpec("k3", "any"),)
    evidence = "the residual follows the cube of {site}'s deflection"
    needs_stiffness = True
    plausibility_rule = ("a negative cubic stiffness must keep the element's tangent stiffness k + 3 k3 d^2 "
                         "positive over the measured deflections")
    order = 20
    family = "restoring"

    def law(self, p: dict, aux: dict, at):
        return p["k3"] * at.d ** 3

    def variants(self, stats: SiteStats) -> list[tuple[dict, float]]:
        return [({}, 1e-3 * stats.force_std / stats.d_rms ** 3)]

    def implausible(self, ctx) -> str:
        k3 = ctx.values.get("k3", 0.0)
        if k3 >= 0:
            return ""
        sim = ctx.setup.sim
        for el in ctx.cand.sites:
            e = ctx.setup.model.elements[el]
            if e.stiffness is None:
                continue
            ks = sp.sympify(e.stiffness)
            k = float(ks.subs({sym: ctx.refit.params.get(sym.name, 0.0) for sym in ks.free_symbols}))
            i = sim.element_names.index(el)
            dmax = max(float(np.nanmax(np.abs(s["d"][i]))) for s in ctx.refit.sims)
            if k + 3.0 * k3 * dmax ** 2 <= 0:
                return (f"the negative cubic stiffness softens {el} to a negative tangent stiffness "
                        f"({k:.3g} + 3 k3 d^2 at |d| = {dmax:.3g} m): unstable within the measured range")
        return ""
