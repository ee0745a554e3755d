"""A harmonic load on a coordinate, or at a point (on several coordinates through lever arms)."""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from lagrange_gen.identify.effects.base import Candidate, EffectKind, ParamSpec, SiteStats, register

#: a harmonic load needs at least this many periods in the shortest record (fewer cannot be told from
#: slow model error)
MIN_CYCLES = 8.0
#: a line in the force of an effect already in the model at least this many times the median
#: around it explains a residual line at that frequency
LINE_RATIO = 100.0
#: the refit moves a harmonic's frequency by at most this many resolution bins (1/T) from its estimate
FREQ_BINS = 2.0


def line_ratio(x: np.ndarray, fs: float, freq: float) -> float:
    """How much the periodogram of ``x`` at ``freq`` stands above its median within 2 Hz around it."""
    N = x.size
    if N < 64 or not np.any(x - x.mean()):
        return 0.0
    pad = 8 * N
    P = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(N), pad)) ** 2
    f = np.fft.rfftfreq(pad, 1.0 / fs)
    df = f[1] - f[0]
    k = int(round(freq / df))
    if not 0 < k < P.size - 1:
        return 0.0
    w = max(int(2.0 / df), int(50 * pad / N))
    near = P[max(k - 4, 0): k + 5].max()
    return float(near / max(np.median(P[max(k - w, 0): k + w]), 1e-300))


@register
class HarmonicForce(EffectKind):
    """``a cos(2 pi f t) + b sin(2 pi f t)`` along a coordinate, at a residual line the inputs do not explain.

    Reported as ``frequency`` [Hz], ``amplitude`` [N] and ``phase`` [rad]
    (``amplitude*sin(2 pi frequency t + phase)``); a load at a point adds ``arm_<coordinate>`` [m].
    """

    name = "harmonic_force"
    short = "harmonic"
    acts = "coordinate"
    params = (ParamSpec("a", "any"), ParamSpec("b", "any"), ParamSpec("frequency", "+", False))
    evidence = "the residual spectrum has a peak at {frequency:.3f} Hz that the inputs do not explain"
    slots = 2
    plausibility_rule = (f"a harmonic load needs at least {MIN_CYCLES:.0f} periods in the record and a frequency "
                         f"that is not a spectral line ({LINE_RATIO:.0f}x the local median) of the force of an "
                         f"effect already in the model")
    order = 50

    def law(self, p: dict, aux: dict, at):
        wt = 2 * sp.pi * p["frequency"] * at.t
        return p["a"] * sp.cos(wt) + p["b"] * sp.sin(wt)

    def extra_param_names(self, cand: Candidate) -> dict:
        return {f"arm_{c}": f"{cand.label}_arm_{c}" for c in cand.aux.get("arms", {})}

    # ----------------------------------------------------------------- scoring
    def variants(self, stats: SiteStats) -> list[tuple[dict, float]]:
        if stats.peak is None or stats.peak["explained"]:
            return []
        return [({"frequency": stats.peak["frequency"]}, 1e-3 * stats.force_std)]

    def search_width(self, peak: dict | None) -> int:
        """Tests one candidate stands for: every frequency bin scanned for the peak."""
        return int(peak["bins"]) if peak else 1

    def combine(self, cands: list, perp, r_p: np.ndarray, mass: dict, peak: dict | None) -> list:
        """A load at a point: one joint regression on every coordinate's slot, lever arms from the ratios.

        ``cands`` holds ``(candidate, sensitivity columns)`` of the per-coordinate candidates;
        returns ``[(candidate, columns, keys, extra)]`` (empty when one coordinate dominates).
        """
        if len(cands) < 2:
            return []
        A = np.hstack([C for _, C in cands])
        beta, *_ = np.linalg.lstsq(perp(A), -r_p, rcond=None)
        g = np.hypot(beta[0::2], beta[1::2])
        Mjj = np.array([abs(mass.get(c.sites[0], 1.0)) or 1.0 for c, _ in cands])
        w = g / np.sqrt(Mjj)
        j = int(np.argmax(w))
        arms = {}
        for kk, (c, _) in enumerate(cands):
            if kk != j and w[kk] > 0.05 * w[j]:
                arms[c.sites[0]] = float((beta[2 * kk] * beta[2 * j] + beta[2 * kk + 1] * beta[2 * j + 1])
                                         / max(g[j] ** 2, 1e-300))
        if not arms:
            return []
        main = cands[j][0]
        idx = [j] + [kk for kk, (c, _) in enumerate(cands) if c.sites[0] in arms]
        cols = np.hstack([cands[kk][1] for kk in idx])
        cand = Candidate(self.name, (main.sites[0],) + tuple(arms), {"frequency": main.aux["frequency"], "arms": arms},
                         slot=main.slot)
        return [(cand, cols, ["a", "b"] + [str(x) for x in range(2 * len(arms))], {"point": True})]

    def init_values(self, cand: Candidate, beta: list, peak: dict | None) -> dict:
        init = {"a": float(beta[0]), "b": float(beta[1]), "frequency": float(cand.aux.get("frequency", 0.0))}
        init.update({f"arm_{k}": v for k, v in cand.aux.get("arms", {}).items()})
        return init

    def describe(self, cand: Candidate, peak: dict | None) -> str:
        ev = super().describe(cand, peak)
        if peak:
            ev += (f" (periodogram peak {peak['ratio']:.0f}x its median; largest coherence with an input "
                   f"{peak['coherence']:.2f})")
        return ev

    def variant_label(self, cand: Candidate) -> str:
        return f"{cand.aux.get('frequency', 0.0):.3f} Hz" + (" at a point" if cand.aux.get("arms") else " on the coordinate")

    # ------------------------------------------------------------------- refit
    def refit_bounds(self, cand: Candidate, record_s: float) -> dict:
        """The frequency moves within ``FREQ_BINS`` resolution bins ``1/T`` of its estimate.

        The estimate (:func:`~lagrange_gen.identify.trace.line_frequency`) is good to a small
        fraction of a bin; a refit that runs to the edge of ``FREQ_BINS`` bins has wandered from
        the line (the output error is periodic in the frequency with period ~``1/T``), so the
        bound is the width the estimate can be wrong by, not the basin of a fit.  A record of
        ``T`` s cannot resolve better than ``1/T``; the relative floor ``1e-4 f`` keeps a
        very long record's interval from collapsing below rounding of the frequency.
        """
        if "frequency" not in cand.init:
            return {}
        f = float(cand.init["frequency"])
        half = max(FREQ_BINS / record_s, 1e-4 * f)
        return {"frequency": (max(f - half, 0.5 * f), f + half)}

    def implausible(self, ctx) -> str:
        setup, c = ctx.setup, ctx.cand
        f = float(ctx.values.get("frequency", c.aux.get("frequency", 0.0)))
        T = ctx.record_s
        if f * T < MIN_CYCLES:
            return f"{f:.3f} Hz makes only {f * T:.1f} periods in the record (at least {MIN_CYCLES:.0f} needed)"
        sim = setup.sim
        fs = 1.0 / float(np.median(np.diff(setup.records[0].t)))
        for e in setup.effects:
            if e.spec.acts != "element":
                continue
            for el in e.sites:
                name = f"{setup.superset.prefix}_{el}"
                if name not in sim.element_names:
                    continue
                i = sim.element_names.index(name)
                if line_ratio(ctx.current.sims[0]["force"][i], fs, f) > LINE_RATIO:
                    return f"{f:.3f} Hz is a line of the force of {e.kind} at {e.site} already in the model"
        return ""

    # ------------------------------------------------------------------ report
    def report_params(self, cand: Candidate, values: dict) -> dict:
        a, b = values.get("a", 0.0), values.get("b", 0.0)
        out = {"frequency": float(values.get("frequency", cand.aux.get("frequency", 0.0))),
               "amplitude": float(math.hypot(a, b)),
               # a cos(wt) + b sin(wt) = A sin(wt + phase)
               "phase": float(math.atan2(a, b))}
        out.update({k: float(v) for k, v in values.items() if k.startswith("arm_")})
        return out
