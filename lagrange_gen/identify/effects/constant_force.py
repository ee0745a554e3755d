"""A constant load on a coordinate."""
from __future__ import annotations

from lagrange_gen.identify.effects.base import EffectKind, ParamSpec, SiteStats, register


@register
class ConstantForce(EffectKind):
    """A constant ``force`` [N] (either sign) along a coordinate."""

    name = "constant_force"
    short = "offset"
    acts = "coordinate"
    params = (ParamSpec("force", "any"),)
    evidence = "the residual has a mean/offset that a constant load on {site} explains"
    order = 60

    def law(self, p: dict, aux: dict, at):
        return p["force"]

    def variants(self, stats: SiteStats) -> list[tuple[dict, float]]:
        return [({}, 1e-3 * stats.force_std)]
