"""A constant offset of an output channel (a sensor's zero error): ``y + offset``."""
from __future__ import annotations

from lagrange_gen.identify.effects.base import EffectKind, ParamSpec, SiteStats, register


@register
class SensorOffset(EffectKind):
    """``y_measured = y + offset`` on one output channel (``offset`` in the channel's unit, either sign).

    Unlike a constant load, it moves only its own channel and has no dynamics: a mean error in one
    channel that no load explains in the others.
    """

    name = "sensor_offset"
    short = "sensor"
    acts = "output"
    params = (ParamSpec("offset", "any"),)
    evidence = "the residual of channel {site} has a mean that no load explains in the other channels"
    shared = False
    order = 70

    def law(self, p: dict, aux: dict, at):
        return p["offset"]

    def variants(self, stats: SiteStats) -> list[tuple[dict, float]]:
        return [({}, 1e-3 * stats.channel_std)]
