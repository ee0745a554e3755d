"""A Bouc-Wen hysteretic restoring force in an element (exponent 1), softening or stiffening."""
from __future__ import annotations

import sympy as sp

from lagrange_gen.identify.effects.base import (Candidate, EffectKind, ParamSpec, SiteStats, loop_within_friction,
                                                 loop_law, parallel_start, register)

#: the scored settings ``(beta_gamma, beta_delta)`` in units of 1 / the RMS deflection of the current fit:
#: softening loops (``beta_gamma + beta_delta > 0``) and stiffening ones (``beta_gamma + beta_delta < 0``)
SETTINGS = ((0.3, 0.0), (1.0, 0.0), (3.0, 0.0), (0.3, 0.3), (1.0, 1.0), (3.0, 3.0), (0.3, -0.6), (1.0, -2.0))
#: the refit keeps ``beta_gamma`` within these multiples of 1 / RMS deflection, ``|beta_delta|`` below the upper one
BOUNDS = (1e-3, 1e3)


@register
class BoucWen(EffectKind):
    r"""A Bouc-Wen hysteretic force on an element's deflection ``d``, with internal state ``s`` [m].

    .. math::

        F_h = \alpha\, (s - d), \qquad
        \dot s = \dot d - \beta\gamma\, |\dot d|\, s - \beta\delta\, \dot d\, |s|

    With the element's own force ``k d + ...`` the element then carries ``(k - alpha) d + alpha s``:
    the Bouc-Wen restoring force ``a k_0 d + (1 - a) k_0 z`` with ``k_0 = k`` the initial (small
    amplitude) stiffness, which stays the element's declared stiffness (``s`` follows ``d`` at small
    amplitude, so the added force starts at zero and only the loop's nonlinearity is added: the
    refit starts where the current fit stands).  At an element whose stiffness is not a free parameter
    of its own (shared, or fixed) the force is ``alpha s``, in parallel with the declared spring
    (:func:`~lagrange_gen.identify.effects.base.loop_law`).  The hysteretic part is the Bouc-Wen law
    ``alpha z``, ``z' = d' - beta (gamma |d'| |z|^(nu-1) z + delta d' |z|^nu)`` at the exponent
    ``nu = 1``.  There only three combinations are determined
    by the force: the scale of ``z`` trades against ``alpha`` for ``nu != 1``, and at ``nu = 1``
    ``beta`` enters only through ``beta*gamma`` and ``beta*delta``; so the kind is parameterised,
    and fitted, in exactly ``alpha`` [N/m] (the initial stiffness of the hysteretic branch),
    ``beta_gamma`` [1/m] and ``beta_delta`` [1/m].  The force is linear in ``alpha`` at fixed
    ``beta_gamma``, ``beta_delta`` (``s`` does not depend on ``alpha``), which the scoring
    regression estimates; ``alpha = 0`` switches it off.

    On loading (``d' s > 0``) the tangent stiffness of the hysteretic branch is
    ``alpha (1 - (beta_gamma + beta_delta) |s|)``, on unloading ``alpha (1 + (beta_gamma - beta_delta) |s|)``: the loop **softens** towards the
    force ``alpha / (beta_gamma + beta_delta)`` when ``beta_gamma + beta_delta > 0`` (either sign of
    ``beta_delta``), and **stiffens** when ``beta_gamma + beta_delta < 0`` (``beta_delta`` negative
    and larger than ``beta_gamma``).  ``beta_gamma > 0``: the loop dissipates energy (a negative
    ``beta_gamma`` would run it backwards, creating energy).  The state ``s`` is a first-order state
    of the element (a half degree of freedom driven by a unit damper, as the internal nodes of the
    stateful components); its value at the start of each record is estimated with the others.
    """

    name = "bouc_wen"
    short = "boucwen"
    acts = "element"
    states = 1
    params = (ParamSpec("alpha"), ParamSpec("beta_gamma", "+", False), ParamSpec("beta_delta", "any", False))
    evidence = "the residual follows a hysteresis loop of {site}'s deflection (a restoring force with memory)"
    nonlinear_in_rate = True
    #: a restoring force with memory lives in a spring element; its force a (s - d) keeps the element's
    #: stiffness k as the initial one (an element without a stiffness, a guide, has friction kinds instead)
    needs_stiffness = True
    shared = False
    order = 44
    family = "restoring"

    def law(self, p: dict, aux: dict, at):
        return loop_law(p["alpha"], at.s[0], at.d, aux)

    def state_laws(self, p: dict, aux: dict, at) -> list:
        s, v = at.s[0], at.v
        return [v - p["beta_gamma"] * sp.Abs(v) * s - p["beta_delta"] * v * sp.Abs(s)]

    def state_bound(self, cand: Candidate, values: dict) -> float:
        r"""The start ``|s_0|`` beyond which the state runs away: ``1 / (beta_delta - beta_gamma)`` when
        ``beta_delta > beta_gamma``, else ``inf``.

        On unloading (``v s < 0``) ``ds/dd = 1 - (beta_delta - beta_gamma) |s|``: with ``beta_delta >
        beta_gamma`` that slope turns negative beyond ``1 / (beta_delta - beta_gamma)`` and ``|s|`` then
        grows as ``exp((beta_delta - beta_gamma) |Delta d|)`` (Ikhouane and Rodellar's class of
        Bouc-Wen laws bounded only from such starts).  A start at the element's deflection (the
        neutral start of a switched-off state) can lie beyond it when the deflection holds a static part."""
        bg = float(values.get("beta_gamma", cand.aux.get("beta_gamma", 0.0)))
        bd = float(values.get("beta_delta", cand.aux.get("beta_delta", 0.0)))
        return 1.0 / (bd - bg) if bd > bg else float("inf")

    # ----------------------------------------------------------------- scoring
    def variants(self, stats: SiteStats) -> list[tuple[dict, float]]:
        d = stats.d_rms
        return [({"beta_gamma": g / d, "beta_delta": b / d, "d_rms": d}, 1e-3 * stats.force_std / d)
                for g, b in SETTINGS]

    def variant_label(self, cand: Candidate) -> str:
        d = float(cand.aux.get("d_rms", 1.0))
        return (f"beta_gamma = {cand.aux.get('beta_gamma', 0.0) * d:.3g}/d_rms, "
                f"beta_delta = {cand.aux.get('beta_delta', 0.0) * d:.3g}/d_rms")

    # ------------------------------------------------------------------- refit
    def refit_bounds(self, cand: Candidate, record_s: float) -> dict:
        d = float(cand.aux.get("d_rms", 0.0))
        if d <= 0:
            return {}
        return {"beta_gamma": (BOUNDS[0] / d, BOUNDS[1] / d), "beta_delta": (-BOUNDS[1] / d, BOUNDS[1] / d)}

    def refit_starts(self, cand: Candidate, setup, values: dict) -> list[dict]:
        return parallel_start(cand, setup, values, "alpha")

    plausibility_rule = ("a softening Bouc-Wen loop's saturation force exceeds the kinetic level of a friction "
                         "already at its element (a smaller saturating loop is that friction's pre-sliding shape)")

    def implausible(self, ctx) -> str:
        return loop_within_friction(ctx.cand, ctx.values, getattr(ctx, "others", []))

    def loop_force(self, cand: Candidate, values: dict) -> float:
        g = float(values.get("beta_gamma", cand.aux.get("beta_gamma", 0.0)))
        b = float(values.get("beta_delta", cand.aux.get("beta_delta", 0.0)))
        return abs(float(values.get("alpha", 0.0))) / (g + b) if g + b > 0 else float("inf")

    # ------------------------------------------------------------------ report
    def report_params(self, cand: Candidate, values: dict) -> dict:
        a = float(values.get("alpha", 0.0))
        g = float(values.get("beta_gamma", cand.aux.get("beta_gamma", 0.0)))
        b = float(values.get("beta_delta", cand.aux.get("beta_delta", 0.0)))
        out = {"alpha": a, "beta_gamma": g, "beta_delta": b}
        if g + b > 0:
            out["saturation_force"] = a / (g + b)  # the softening loop's asymptote
        return out
