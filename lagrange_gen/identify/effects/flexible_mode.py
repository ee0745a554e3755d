"""A missing flexible mode: a mass on a spring and damper attached at a coordinate's point."""
from __future__ import annotations

import sympy as sp

from lagrange_gen.identify.effects.base import Candidate, EffectKind, ParamSpec, SiteStats, register

#: the mode's frequencies scored, as multiples of the residual's spectral peak
F_FACTORS = (0.9, 1.0, 1.1)
#: the damping ratios scored
ZETAS = (0.03, 0.1)
#: the refit may move the frequency within this factor of its start, the damping ratio within these bounds
F_BOUND = 1.25
ZETA_BOUNDS = (0.002, 0.7)
#: the scoring's mass step, as a fraction of the site's mass (see :meth:`FlexibleMode.variants`)
MASS_STEP = 0.05
#: a mode needs at least this many periods in the shortest record
MIN_CYCLES = 8.0


@register
class FlexibleMode(EffectKind):
    """A mass ``m`` on a spring ``m w^2`` and damper ``2 zeta m w`` (``w = 2 pi f``) attached at coordinate ``x``.

    The mode's coordinate ``z`` (absolute, [m]) obeys ``z'' = -w^2 (z - x) - 2 zeta w (z' - x')``, which
    does not depend on ``m``, and loads ``x`` with ``m (w^2 (z - x) + 2 zeta w (z' - x'))``; so
    ``mass = 0`` switches the mode off (its coordinate then follows ``x`` and loads nothing) and
    the load is linear in ``mass``, which the scoring regression estimates at the frequencies
    around the residual's spectral peak.  This is exactly a mass ``m`` on that spring and
    damper for every ``m > 0`` (its weight, a static load, is left to the static equilibrium).
    Reported as ``mass`` [kg], ``frequency`` [Hz] (of the mode on a fixed base) and
    ``damping_ratio`` [-].  A rigid car body misses its first bending mode this way: the
    residual shows a resonance, coherent with the input (so no harmonic load explains it).
    """

    name = "flexible_mode"
    short = "flex"
    acts = "coordinate"
    states = 1
    params = (ParamSpec("mass"), ParamSpec("frequency", "+", False), ParamSpec("damping_ratio", "+", False))
    evidence = ("the residual spectrum has a resonance at {frequency:.3f} Hz that a mass on a spring and damper "
                "attached at {site} explains")
    plausibility_rule = (f"a flexible mode needs at least {MIN_CYCLES:.0f} periods in the record and a frequency "
                         f"below a quarter of the sample rate")
    order = 55

    def law(self, p: dict, aux: dict, at):
        return -p["mass"] * self.state_laws(p, aux, at)[0]

    def state_laws(self, p: dict, aux: dict, at) -> list:
        w, zeta = 2 * sp.pi * p["frequency"], p["damping_ratio"]
        return [-w ** 2 * (at.z[0] - at.x) - 2 * zeta * w * (at.zd[0] - at.xd)]

    # ----------------------------------------------------------------- scoring
    def variants(self, stats: SiteStats) -> list[tuple[dict, float]]:
        # the mode is driven by the motion, hence coherent with the inputs: an 'explained' peak counts
        if stats.peak is None:
            return []
        f0 = float(stats.peak["frequency"])
        # amplitude step: a finite mass, MASS_STEP of the coordinate's own.  The load is linear in the
        # mass only at a fixed motion of the site; near the mode's frequency a lightly damped mode
        # changes that motion at first order, so the derivative at zero mass (a sharp line) has not
        # the shape of the residual (a resonance split in two).  The secant at a finite mass has.
        eps = MASS_STEP * stats.mass
        return [({"frequency": a * f0, "damping_ratio": z, "peak": f0}, eps) for a in F_FACTORS for z in ZETAS]

    def search_width(self, peak: dict | None) -> int:
        """Tests one candidate stands for: every frequency bin scanned for the peak."""
        return int(peak["bins"]) if peak else 1

    def variant_label(self, cand: Candidate) -> str:
        return f"{cand.aux.get('frequency', 0.0):.3f} Hz, damping ratio {cand.aux.get('damping_ratio', 0.0):.3g}"

    # ------------------------------------------------------------------- refit
    def refit_bounds(self, cand: Candidate, record_s: float) -> dict:
        f = float(cand.init.get("frequency", cand.aux.get("frequency", 0.0)))
        if f <= 0:
            return {}
        return {"frequency": (f / F_BOUND, f * F_BOUND), "damping_ratio": ZETA_BOUNDS}

    def implausible(self, ctx) -> str:
        f = float(ctx.values.get("frequency", ctx.cand.aux.get("frequency", 0.0)))
        if f * ctx.record_s < MIN_CYCLES:
            return f"{f:.3f} Hz makes only {f * ctx.record_s:.1f} periods in the record (at least {MIN_CYCLES:.0f})"
        t = ctx.setup.records[0].t
        fs = (t.size - 1) / float(t[-1] - t[0])
        if f > fs / 4:
            return f"{f:.3f} Hz is above a quarter of the sample rate ({fs:.4g} Hz)"
        return ""

    # ------------------------------------------------------------------ report
    def report_params(self, cand: Candidate, values: dict) -> dict:
        return {"mass": float(values.get("mass", 0.0)),
                "frequency": float(values.get("frequency", cand.aux.get("frequency", 0.0))),
                "damping_ratio": float(values.get("damping_ratio", cand.aux.get("damping_ratio", 0.0)))}
