"""Coulomb friction in an element, smoothed: ``force*tanh(v/v0)``."""
from __future__ import annotations

import sympy as sp

from lagrange_gen.identify.effects.base import Candidate, EffectKind, ParamSpec, SiteStats, register

#: smoothing velocities of the candidates, as fractions of the RMS deflection rate of the current fit:
#: from practically sign(v) to a friction that saturates only at the larger rates.  Each is scored;
#: the best one starts the refit (a single sharp start cannot reach a smooth law when the refit
#: bounds v0 around it, and the current fit's rates are biased by the missing friction).
V0_FRACTIONS = (0.02, 0.1, 0.3, 1.0)
#: the refit's bounds on the smoothing velocity, as fractions of the RMS rate of the current fit
V0_BOUNDS = (1e-3, 5.0)


@register
class CoulombFriction(EffectKind):
    """``force*tanh(v/v0)`` on an element's deflection (``force`` [N], ``v0`` [m/s] the smoothing)."""

    name = "coulomb_friction"
    short = "friction"
    acts = "element"
    params = (ParamSpec("force"), ParamSpec("v0", "+", False))
    evidence = "the residual follows the sign of the rate of {site}'s deflection"
    nonlinear_in_rate = True
    #: v0 at its lower bound is practically sign(v): the ideal Coulomb law, not an undetermined value
    limit_bounds = (("v0", "lower"),)
    order = 10
    family = "dissipative"

    def law(self, p: dict, aux: dict, at):
        return p["force"] * sp.tanh(at.v / p["v0"])

    def variants(self, stats: SiteStats) -> list[tuple[dict, float]]:
        sv = stats.v_rms
        return [({"v0": f * sv, "rate_rms": sv}, 1e-3 * stats.force_std) for f in V0_FRACTIONS]

    def variant_label(self, cand: Candidate) -> str:
        return f"v0 = {cand.aux.get('v0', 0.0):.3g} m/s"

    def refit_bounds(self, cand: Candidate, record_s: float) -> dict:
        # bounded relative to the RMS deflection rate of the current fit (not to the start): from
        # practically sign(v) (not so sharp that the equations turn stiff) to a friction that
        # saturates only at the largest rates
        if "v0" not in cand.init:
            return {}
        sv = float(cand.aux.get("rate_rms", cand.init["v0"] / V0_FRACTIONS[0]))
        return {"v0": (V0_BOUNDS[0] * sv, V0_BOUNDS[1] * sv)}

    def friction_level(self, cand: Candidate, values: dict) -> float:
        return max(float(values.get("force", 0.0)), 0.0)
