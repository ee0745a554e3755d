"""A transport delay on an input channel (actuator or sensor latency): the model is driven by ``w(t - tau)``."""
from __future__ import annotations

from lagrange_gen.identify.effects.base import Candidate, EffectKind, ParamSpec, SiteStats, register

#: the scoring's step of the delay, in sample intervals (a secant: a held input is not differentiable
#: in its delay at zero)
STEP_SAMPLES = 0.5
#: the refit keeps the delay within these many sample intervals
BOUNDS_SAMPLES = (1e-3, 50.0)


@register
class InputDelay(EffectKind):
    """The input ``w`` acts ``tau`` seconds late: the model sees ``w(t - tau)`` (``tau`` >= 0, [s]).

    ``tau`` is continuous (fractional samples): the delayed input is the declared reconstruction
    of the samples (``zoh``, ``foh`` or ``spline``, see :class:`~lagrange_gen.identify.sim.TrialInputs`)
    shifted by ``tau``; a zero-order hold then jumps between the sample times, where the
    simulator ends its steps.  ``tau = 0`` switches it off; the scoring regression estimates it
    from the secant of the outputs over :data:`STEP_SAMPLES` of a sample interval.  Before the
    first sample the input holds its first value.  Reported as ``delay`` [s] and ``samples``
    (``delay`` over the median sample interval).  An actuator's latency, a sensor's latency
    (seen as the input leading the outputs) and an unsynchronised acquisition all look like
    this: the residual is the model's response to ``-tau w'``.
    """

    name = "input_delay"
    short = "delay"
    acts = "input"
    params = (ParamSpec("tau"),)
    evidence = "the residual is the response to the rate of input {site} (the input acts late: a transport delay)"
    shared = False
    plausibility_rule = (f"an input delay must stay below {BOUNDS_SAMPLES[1]:g} sample intervals and a tenth "
                         f"of the record")
    order = 80

    def law(self, p: dict, aux: dict, at):
        return p["tau"]

    def variants(self, stats: SiteStats) -> list[tuple[dict, float]]:
        if not stats.dt > 0:
            return []
        return [({"dt": float(stats.dt)}, STEP_SAMPLES * float(stats.dt))]

    def init_values(self, cand: Candidate, beta: list[float], peak: dict | None) -> dict:
        return {"tau": float(beta[0])}

    def refit_bounds(self, cand: Candidate, record_s: float) -> dict:
        dt = float(cand.aux.get("dt", 0.0))
        if dt <= 0:
            return {}
        return {"tau": (BOUNDS_SAMPLES[0] * dt, min(BOUNDS_SAMPLES[1] * dt, 0.1 * record_s))}

    def implausible(self, ctx) -> str:
        tau = float(ctx.values.get("tau", 0.0))
        dt = float(ctx.cand.aux.get("dt", 0.0))
        if dt > 0 and tau > BOUNDS_SAMPLES[1] * dt:
            return f"a delay of {tau / dt:.3g} sample intervals"
        if tau > 0.1 * ctx.record_s:
            return f"a delay of {tau:.3g} s is more than a tenth of the record"
        return ""

    def report_params(self, cand: Candidate, values: dict) -> dict:
        tau = float(values.get("tau", 0.0))
        dt = float(cand.aux.get("dt", 0.0))
        return {"delay": tau, "samples": tau / dt if dt > 0 else float("nan")}
