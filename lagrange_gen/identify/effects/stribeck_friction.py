"""Stribeck friction in an element: break-away above the Coulomb level, falling off with the rate."""
from __future__ import annotations

import sympy as sp

from lagrange_gen.identify.effects.base import Candidate, EffectKind, ParamSpec, SiteStats, register

#: smoothing velocity of the sign at the start of the refit, as a fraction of the RMS deflection rate of the
#: current fit (the refit fits it, as the Coulomb kind's: fixed, a sharper truth's kinetic level was left to a
#: second, Coulomb effect at the same element, the Stribeck's own kinetic level collapsing to ~0)
V0_FRACTION = 0.05
#: the refit's bounds on the smoothing velocity, as fractions of the RMS rate (those of the Coulomb kind)
V0_BOUNDS = (1e-3, 5.0)
#: Stribeck velocities scored, as fractions of the RMS deflection rate of the current fit
VS_FRACTIONS = (0.1, 0.3, 1.0)
#: the refit's bounds on the Stribeck velocity, as fractions of the RMS rate
VS_BOUNDS = (0.01, 5.0)
#: the break-away force may exceed the kinetic (Coulomb) level by at most this factor: measured
#: Stribeck curves of dry and lubricated contacts break away at a modest multiple of their kinetic
#: friction; a kinetic level collapsed to ~0 is no Stribeck curve but a bump of force near rest
#: standing in for something else (on the EMPS record, with Fv doubled to make up the Coulomb level)
MAX_STATIC_RATIO = 10.0


@register
class StribeckFriction(EffectKind):
    """``(force + dstatic*exp(-(v/vs)^2))*tanh(v/v0)`` on an element's deflection rate.

    ``force`` [N] is the kinetic (Coulomb) level, ``static_force = force + dstatic`` [N] the
    break-away force at rest, ``stribeck_velocity = vs`` [m/s] the rate over which the friction
    falls from one to the other; ``v0`` [m/s] smooths the sign (fitted, within the Coulomb kind's
    bounds; at its lower bound the law is ``sign(v)``, a limit, not an undetermined value).  Both
    amplitudes are positive: a friction that rises with the rate is damping, not a Stribeck curve.
    """

    name = "stribeck_friction"
    short = "stribeck"
    acts = "element"
    params = (ParamSpec("force"), ParamSpec("dstatic"), ParamSpec("stribeck_velocity", "+", False),
              ParamSpec("v0", "+", False))
    evidence = "the residual follows the sign of {site}'s deflection rate, stronger near rest (break-away)"
    nonlinear_in_rate = True
    #: a Stribeck velocity at its lower bound is an abrupt drop from static to kinetic friction, a smoothing
    #: at its lower bound the ideal sign(v) (limit laws)
    limit_bounds = (("stribeck_velocity", "lower"), ("v0", "lower"))
    order = 12
    family = "dissipative"

    def law(self, p: dict, aux: dict, at):
        v = at.v
        return (p["force"] + p["dstatic"] * sp.exp(-(v / p["stribeck_velocity"]) ** 2)) * sp.tanh(v / p["v0"])

    def variants(self, stats: SiteStats) -> list[tuple[dict, float]]:
        sv = stats.v_rms
        return [({"v0": V0_FRACTION * sv, "stribeck_velocity": f * sv, "rate_rms": sv}, 1e-3 * stats.force_std)
                for f in VS_FRACTIONS]

    def variant_label(self, cand: Candidate) -> str:
        return f"stribeck_velocity = {cand.aux.get('stribeck_velocity', 0.0):.3g} m/s"

    def refit_bounds(self, cand: Candidate, record_s: float) -> dict:
        sv = float(cand.aux.get("rate_rms", 0.0))
        if sv <= 0:
            return {}
        return {"stribeck_velocity": (VS_BOUNDS[0] * sv, VS_BOUNDS[1] * sv),
                "v0": (V0_BOUNDS[0] * sv, V0_BOUNDS[1] * sv)}

    plausibility_rule = (f"a Stribeck friction's break-away force is at most {MAX_STATIC_RATIO:g} times its kinetic "
                         f"(Coulomb) level")

    def implausible(self, ctx) -> str:
        f = float(ctx.values.get("force", 0.0))
        st = f + float(ctx.values.get("dstatic", 0.0))
        if st > MAX_STATIC_RATIO * max(f, 0.0):
            return (f"its break-away force {st:.4g} N is {st / max(f, 1e-300):.3g} times its kinetic level {f:.4g} N "
                    f"(at most {MAX_STATIC_RATIO:g}): no Coulomb level, a bump of force near rest")
        return ""

    def friction_level(self, cand: Candidate, values: dict) -> float:
        return max(float(values.get("force", 0.0)), 0.0)

    def report_params(self, cand: Candidate, values: dict) -> dict:
        f = float(values.get("force", 0.0))
        return {"force": f, "static_force": f + float(values.get("dstatic", 0.0)),
                "stribeck_velocity": float(values.get("stribeck_velocity", cand.aux.get("stribeck_velocity", 0.0))),
                "v0": float(values.get("v0", cand.aux.get("v0", 0.0)))}
