"""Backlash (a dead zone) in an element: its spring carries no force inside a gap."""
from __future__ import annotations

import sympy as sp

from lagrange_gen.identify.effects.base import EffectKind, ParamSpec, SiteStats, register


@register
class Backlash(EffectKind):
    """The element's spring acts on the deflection beyond a dead band ``|d| <= gap`` (``gap`` [m], half width).

    With the element's declared stiffness ``k`` (``at.stiffness``) its spring force becomes
    ``k*(d - clip(d, -gap, gap))``: zero inside the dead band, ``k*(d -+ gap)`` beyond it.  The
    effect is the term ``-k*clip(d, -gap, gap)``, with ``clip(d, -g, g) = (|d + g| - |d - g|)/2``;
    ``gap = 0`` switches it off, and near zero it is ``-k gap sign(d)``, which the scoring
    regression estimates.  The element's damping is not changed.
    """

    name = "backlash"
    short = "backlash"
    acts = "element"
    params = (ParamSpec("gap"),)
    evidence = "the residual follows the sign of {site}'s deflection (its spring is slack near zero deflection)"
    needs_stiffness = True
    shared = False
    order = 42
    family = "restoring"

    def law(self, p: dict, aux: dict, at):
        g, d = p["gap"], at.d
        return -at.stiffness * (sp.Abs(d + g) - sp.Abs(d - g)) / 2

    def variants(self, stats: SiteStats) -> list[tuple[dict, float]]:
        return [({}, 1e-3 * stats.d_rms)]
