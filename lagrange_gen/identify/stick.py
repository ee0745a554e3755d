"""When a smoothed friction kind stands in for a friction that sticks (issue 26, item 6).

``fit``'s friction kinds are smooth laws of the deflection rate, ``F tanh(v/v0)`` (and the Stribeck
curve times ``tanh(v/v0)``): they can be integrated by the fit's fixed-step simulator and
differentiated for its Jacobian.  A record of a dry friction that really sticks (rate exactly zero
while the force needed stays within the static limit, ``components.DryFriction``) is then fitted
with a small ``v0``: inside ``|v| < v0`` the law is the stiff viscous coupling ``(F/v0) v``, which
holds the element nearly at rest.  This module looks at the accepted friction of the final fit and
says so when it does that.

Two measures on the final fit's deflection rate ``v`` of the element (record by record, joined):

- ``v0 / v_rms``, the smoothing velocity against the RMS rate;
- the *held share* ``h``: the share of the record with ``|v| < v0``, against the share a rate
  that only passes through zero would spend there.  A Gaussian rate of standard deviation
  ``v_rms`` spends ``erf(v0 / (sqrt(2) v_rms)) ~ 0.8 v0 / v_rms`` of its time inside ``+-v0``;
  a contact that sticks spends far more (its stuck phases).  The ratio of the two is the
  *hold excess* ``h / erf(...)``; the stretches with ``|v| < v0`` lasting at least
  :data:`MIN_HOLD_SAMPLES` samples are counted as the held intervals.

The record looks like true stick when the hold excess is at least :data:`HOLD_EXCESS` and the
held intervals cover at least :data:`MIN_HELD_SHARE` of it, or when ``v0 / v_rms`` is at most
:data:`SHARP_RATIO` (the fit sharpened the law to practically ``sign(v)``).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["stand_ins", "FRICTION_KINDS", "HOLD_EXCESS", "MIN_HELD_SHARE", "SHARP_RATIO", "MIN_HOLD_SAMPLES"]

#: the smoothed friction kinds (their ``v0`` parameter or aux entry is the smoothing velocity)
FRICTION_KINDS = ("coulomb_friction", "stribeck_friction")
#: held share at least this many times what a rate that only crosses zero would spend inside +-v0
HOLD_EXCESS = 3.0
#: the held intervals (|v| < v0 over at least MIN_HOLD_SAMPLES samples) cover at least this share
MIN_HELD_SHARE = 0.05
#: v0 at most this fraction of the RMS deflection rate: practically sign(v), whatever the held share
SHARP_RATIO = 0.05
#: shortest run of samples with |v| < v0 counted as a held interval
MIN_HOLD_SAMPLES = 5


def _runs(mask: np.ndarray, min_len: int) -> list[tuple[int, int]]:
    """``[(start, stop)]`` of the runs of True in ``mask`` at least ``min_len`` long."""
    m = np.concatenate([[False], mask.astype(bool), [False]])
    d = np.diff(m.astype(np.int8))
    starts, stops = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return [(int(a), int(b)) for a, b in zip(starts, stops) if b - a >= min_len]


def hold_measures(v_records: list[np.ndarray], v0: float) -> dict:
    """The measures of the module docstring from the deflection rates of each record.

    Parameters
    ----------
    v_records : list of ndarray
        The element's deflection rate ``v`` [m/s] of the final fit, one array per record.
    v0 : float
        The fitted smoothing velocity [m/s] (positive).

    Returns
    -------
    dict
        ``v_rms``, ``v0_over_rate`` (``v0 / v_rms``), ``held_share`` (share with ``|v| < v0``),
        ``crossing_share`` (``erf(v0 / (sqrt 2 v_rms))``), ``hold_excess``, ``held_intervals``
        (count of runs of at least :data:`MIN_HOLD_SAMPLES` samples), ``held_interval_share``
        (share of the samples in them) and ``longest_held_samples``.
    """
    v = np.concatenate([np.asarray(x, dtype=float).ravel() for x in v_records])
    v = v[np.isfinite(v)]
    if v.size == 0 or not (v0 > 0):
        raise ValueError(f"hold_measures: needs finite rates and a positive v0 (got {v.size} samples, v0 = {v0!r})")
    v_rms = float(np.sqrt(np.mean(v ** 2))) or 1e-300
    held = float(np.mean(np.abs(v) < v0))
    cross = math.erf(v0 / (math.sqrt(2.0) * v_rms))
    runs = []
    for x in v_records:
        runs += _runs(np.abs(np.asarray(x, dtype=float).ravel()) < v0, MIN_HOLD_SAMPLES)
    n_in = sum(b - a for a, b in runs)
    return {"v_rms": v_rms, "v0_over_rate": v0 / v_rms, "held_share": held, "crossing_share": cross,
            "hold_excess": held / cross if cross > 0 else math.inf, "held_intervals": len(runs),
            "held_interval_share": n_in / v.size, "longest_held_samples": max((b - a for a, b in runs), default=0)}


def _v0(kind: str, params: dict, cand) -> float:
    v0 = params.get("v0")
    if v0 is None:
        v0 = cand.aux.get("v0", 0.0)
    return float(v0)


def stand_ins(o) -> list[dict]:
    """For each accepted smoothed friction of the outcome ``o``: whether it stands in for true stick.

    Parameters
    ----------
    o : lagrange_gen.identify.search.Outcome
        The outcome of :func:`~lagrange_gen.identify.identify`.

    Returns
    -------
    list of dict
        One entry per accepted ``coulomb_friction`` / ``stribeck_friction`` step: ``kind``,
        ``site``, ``force`` [N] (the kinetic level), ``v0`` [m/s], the measures of
        :func:`hold_measures`, ``looks_like_stick`` (bool), ``why`` (the criteria met) and
        ``sentence`` (the report's wording; empty when it does not look like stick).
    """
    out = []
    if not o.steps:
        return out
    sim = o.after_setup.sim
    names = list(getattr(sim, "element_names", ()))
    sims = getattr(o.after, "sims", None) or []
    for st in o.steps:
        c = st.scored.cand
        if c.kind not in FRICTION_KINDS or c.site not in names or not sims or "v" not in sims[0]:
            continue
        params = c.report_params(st.values)
        v0 = _v0(c.kind, params, c)
        if not (v0 > 0):
            continue
        i = names.index(c.site)
        m = hold_measures([s["v"][i] for s in sims], v0)
        why = []
        if m["hold_excess"] >= HOLD_EXCESS and m["held_interval_share"] >= MIN_HELD_SHARE:
            why.append(f"the fitted deflection rate stays within +-v0 for {100 * m['held_share']:.0f} % of the record "
                       f"({m['hold_excess']:.1f}x the {100 * m['crossing_share']:.1f} % a rate only crossing zero "
                       f"would spend there; {m['held_intervals']} held intervals of {MIN_HOLD_SAMPLES} samples or more, "
                       f"the longest {m['longest_held_samples']})")
        if m["v0_over_rate"] <= SHARP_RATIO:
            why.append(f"v0 is {m['v0_over_rate']:.3g} of the RMS deflection rate {m['v_rms']:.3g} m/s")
        force = float(params.get("force", 0.0))
        e = {"kind": c.kind, "site": c.site, "force": force, "v0": v0, **m, "looks_like_stick": bool(why),
             "why": why, "sentence": ""}
        if why:
            law = "F tanh(v/v0)" if c.kind == "coulomb_friction" else "(F + dF exp(-(v/vs)^2)) tanh(v/v0)"
            e["sentence"] = (f"The record looks like true stick at `{c.site}`: {'; and '.join(why)}. The smoothed law "
                             f"`{law}` of `{c.kind}` stands in for a friction that sticks (a stiff viscous coupling "
                             f"F/v0 = {abs(force) / v0:.4g} N s/m inside |v| < v0), with F = {force:.4g} N and "
                             f"v0 = {v0:.3g} m/s; `components.DryFriction(static=..., kinetic={abs(force):.4g})` is "
                             "the sticking form (offered as a comment in `model_augmented.py`).")
        out.append(e)
    return out


def dry_friction_comment(o, entries: list[dict]) -> list[str]:
    """Comment lines for ``model_augmented.py``: the DryFriction form of each stand-in friction.

    The element's deflection is the declared element's expression; the static limit is not
    determined by a smoothed fit, so the kinetic force is offered for both (a lower bound).
    """
    els = getattr(o.before_setup.model, "elements", {})
    lines = []
    for e in entries:
        if not e["looks_like_stick"] or e["site"] not in els:
            continue
        f = abs(e["force"])
        lines += [f"# {e['kind']} at {e['site']} stands in for a friction that sticks (v0 = {e['v0']:.3g} m/s, "
                  f"{e['v0_over_rate']:.3g} of the RMS rate; held {100 * e['held_share']:.0f} % of the record).",
                  "# Its sticking form (true stick, located events; the static limit is not determined by the",
                  "# smoothed fit: at least the kinetic one), in place of the smoothed effect above:",
                  "# from lagrange_gen import components",
                  f"# model.element({e['site'] + '_dry'!r}, deflection=model.elements[{e['site']!r}].deflection, "
                  f"force=components.DryFriction(static={f:.6g}, kinetic={f:.6g}))"]
    return lines
