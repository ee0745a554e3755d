"""An elastoplastic Jenkins element in an element: a spring in series with a friction slider."""
from __future__ import annotations

import sympy as sp

from lagrange_gen.identify.effects.base import (Candidate, EffectKind, ParamSpec, SiteStats, loop_within_friction,
                                                 loop_law, parallel_start, register)

#: the sharpness of the slider's transition from stick to slip (an odd exponent: ``|s|^(N-1) = s^(N-1)``)
N = 5
#: slip deflections scored, as multiples of the RMS deflection of the current fit
DELTA_FRACTIONS = (0.1, 0.3, 1.0)
#: the refit keeps the slip deflection within these multiples of the RMS deflection
DELTA_BOUNDS = (1e-3, 10.0)


@register
class Jenkins(EffectKind):
    r"""A Jenkins element (spring ``k_J`` in series with a slider of slip force ``F_s``) on an element's deflection.

    .. math::

        F_J = k_J\, (s - d), \qquad
        \dot s = \dot d\,\bigl(1 - H(\dot d\, s)\,|s/\delta|^{N}\bigr)
              = \dot d - \tfrac{1}{2}\,(|\dot d|\, s + \dot d\, |s|)\, s^{N-1} / \delta^{N}

    ``s`` [m] is the stretch of the spring (the element's deflection less the slider's slip), an
    internal first-order state (a half degree of freedom driven by a unit damper, as the internal
    nodes of the stateful components); ``delta = F_s / k`` [m] the stretch at which the slider
    slips.  While stuck (``|s| < delta``) the element is the spring ``k``; once ``|s|`` reaches
    ``delta`` in the direction of motion the force stays at ``F_s``, and it unloads elastically at
    the first reversal: the elastoplastic (Masing) loop.  The element then carries
    ``(k - k_J) d + k_J s`` with its own stiffness ``k``: ``k`` stays the stuck (small amplitude)
    stiffness and ``k - k_J`` is the stiffness once the slider slips, so the added force starts at
    zero and the refit starts where the current fit stands (at an element whose stiffness is not a
    free parameter of its own, shared or fixed, the force is ``k_J s``: the element in parallel with
    the declared spring, :func:`~lagrange_gen.identify.effects.base.loop_law`).  The exponent :data:`N` = 5 rounds the
    corner (a Bouc-Wen law of exponent 5 with equal loading terms; at 9 the fixed-step RK4
    error of a record at 200 Hz reached the 1 % noise), so the equations stay smooth
    enough for fixed-step RK4.  At fixed ``delta`` the force is linear in ``k_J`` (``s`` does not
    depend on it), which the scoring regression estimates; ``k_J = 0`` switches it off.  Reported as
    ``stiffness`` [N/m] (``k_J``), ``slip_force`` [N] (``k_J delta``) and ``slip_deflection`` [m] (``delta``).
    A small ``delta`` is a Coulomb friction of ``F_s`` (the spring then hardly stretches).
    """

    name = "jenkins"
    short = "jenkins"
    acts = "element"
    states = 1
    params = (ParamSpec("stiffness"), ParamSpec("slip_deflection", "+", False))
    evidence = ("the residual follows an elastoplastic loop of {site}'s deflection (a spring that slips at a "
                "friction force)")
    nonlinear_in_rate = True
    #: a restoring force with memory lives in a spring element; its force a (s - d) keeps the element's
    #: stiffness k as the initial one (an element without a stiffness, a guide, has friction kinds instead)
    needs_stiffness = True
    shared = False
    order = 46
    family = "restoring"

    def law(self, p: dict, aux: dict, at):
        return loop_law(p["stiffness"], at.s[0], at.d, aux)

    def state_laws(self, p: dict, aux: dict, at) -> list:
        s, v, dl = at.s[0], at.v, p["slip_deflection"]
        return [v - (sp.Abs(v) * s + v * sp.Abs(s)) * s ** (N - 1) / (2 * dl ** N)]

    def state_bound(self, cand: Candidate, values: dict) -> float:
        r"""The slip deflection ``delta``: a stretch started beyond it relaxes to ``delta`` on the first
        loading at the rate ``N |v| |s/delta|^(N-1) / delta``, which at a start of a few ``delta``
        (the element's deflection with its static part, the neutral start of a switched-off state)
        exceeds any fixed RK4 step; from ``delta`` the loop is the same without that transient."""
        dl = float(values.get("slip_deflection", cand.aux.get("slip_deflection", 0.0)))
        return dl if dl > 0 else float("inf")

    # ----------------------------------------------------------------- scoring
    def variants(self, stats: SiteStats) -> list[tuple[dict, float]]:
        d = stats.d_rms
        return [({"slip_deflection": f * d, "d_rms": d}, 1e-3 * stats.force_std / d) for f in DELTA_FRACTIONS]

    def variant_label(self, cand: Candidate) -> str:
        return f"slip deflection {cand.aux.get('slip_deflection', 0.0):.3g} m"

    # ------------------------------------------------------------------- refit
    def refit_bounds(self, cand: Candidate, record_s: float) -> dict:
        d = float(cand.aux.get("d_rms", 0.0))
        if d <= 0:
            return {}
        return {"slip_deflection": (DELTA_BOUNDS[0] * d, DELTA_BOUNDS[1] * d)}

    def refit_starts(self, cand: Candidate, setup, values: dict) -> list[dict]:
        return parallel_start(cand, setup, values, "stiffness")

    plausibility_rule = ("a Jenkins element's slip force exceeds the kinetic level of a friction already at "
                         "its element (a smaller saturating loop is that friction's pre-sliding shape)")

    def implausible(self, ctx) -> str:
        return loop_within_friction(ctx.cand, ctx.values, getattr(ctx, "others", []))

    def loop_force(self, cand: Candidate, values: dict) -> float:
        dl = float(values.get("slip_deflection", cand.aux.get("slip_deflection", 0.0)))
        return abs(float(values.get("stiffness", 0.0))) * dl

    # ------------------------------------------------------------------ report
    def report_params(self, cand: Candidate, values: dict) -> dict:
        k = float(values.get("stiffness", 0.0))
        dl = float(values.get("slip_deflection", cand.aux.get("slip_deflection", 0.0)))
        return {"stiffness": k, "slip_force": k * dl, "slip_deflection": dl}
