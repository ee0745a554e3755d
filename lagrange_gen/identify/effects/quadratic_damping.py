"""Quadratic damping in an element: ``c2*v*|v|``."""
from __future__ import annotations

import sympy as sp

from lagrange_gen.identify.effects.base import EffectKind, ParamSpec, SiteStats, register


@register
class QuadraticDamping(EffectKind):
    """``c2*v*|v|`` on an element's deflection rate (``c2`` [N s^2/m^2], positive)."""

    name = "quadratic_damping"
    short = "qdamp"
    acts = "element"
    params = (ParamSpec("c2"),)
    evidence = "the residual follows v|v| of {site}'s deflection rate"
    nonlinear_in_rate = True
    order = 30
    family = "dissipative"

    def law(self, p: dict, aux: dict, at):
        return p["c2"] * at.v * sp.Abs(at.v)

    def variants(self, stats: SiteStats) -> list[tuple[dict, float]]:
        return [({}, 1e-3 * stats.force_std / stats.v_rms ** 2)]
