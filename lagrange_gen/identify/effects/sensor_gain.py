"""A gain error of an output channel (a sensor's sensitivity error): ``gain*y``."""
from __future__ import annotations

from lagrange_gen.identify.effects.base import Candidate, EffectKind, ParamSpec, SiteStats, register


@register
class SensorGain(EffectKind):
    """``y_measured = gain*y`` on one output channel (``gain`` [-], 1 = none).

    Written as ``y + dgain*y`` so that ``dgain = gain - 1 = 0`` switches it off and the scoring
    regression estimates it.  It scales its own channel only and has no dynamics: a residual of
    one channel proportional to the simulated channel itself, which no parameter of the model
    explains together with the other channels.
    """

    name = "sensor_gain"
    short = "sgain"
    acts = "output"
    params = (ParamSpec("dgain", "any"),)
    evidence = "the residual of channel {site} is proportional to the simulated channel (a sensitivity error)"
    shared = False
    plausibility_rule = "a sensor gain must be positive (a sign-inverted channel is a wiring error, not a gain)"
    order = 75

    def law(self, p: dict, aux: dict, at):
        return p["dgain"] * at.y

    def variants(self, stats: SiteStats) -> list[tuple[dict, float]]:
        return [({}, 1e-3)]

    def implausible(self, ctx) -> str:
        g = 1.0 + float(ctx.values.get("dgain", 0.0))
        return "" if g > 0 else f"the gain {g:.3g} is not positive"

    def report_params(self, cand: Candidate, values: dict) -> dict:
        return {"gain": 1.0 + float(values.get("dgain", 0.0))}
