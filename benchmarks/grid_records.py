"""Records of the detection benchmark: truth models built, effects sized to a target contribution,
records simulated with noise and written as the CSV ``fit`` reads (``bench_identify_grid.py``).

The contribution of an effect is the RMS change of the outputs when it is switched off (the
other effects of the record left on, the same inputs and initial state), over the noise standard
deviation, in its most affected measured channel.  An effect's size ``s`` is solved (secant on a
log scale, at most 6 simulations) so that its contribution alone is within 15 % of the target,
or stops at the largest size that is still the kind's effect (``grid_truth.Builder.max_size``: a
backlash's dead band at most 1.5 RMS deflections wide), keeping the contribution it reaches.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import sympy as sp

import lagrange_gen as lg

from grid_families import FAMILIES, Family
from grid_truth import BUILDERS, SiteCtx, harmonic_frequency

__all__ = ["TruthSystem", "make_record", "PRE_S"]

#: pre-roll simulated before the record starts (inputs faded in over its first half), so that the
#: record starts in motion as a measured one does
PRE_S = 3.0
RTOL, ATOL = 1e-8, 1e-11

_SYSTEMS: dict = {}


def _stat(model) -> None:
    for name, e in list(model.elements.items()):
        model.output(f"stat_d_{name}", e.deflection)
        model.output(f"stat_v_{name}", e.deflection.diff(model.t))


@dataclass
class TruthSystem:
    """A family's declared model with the record's effects (all off by default), derived and built."""

    model: object
    system: object
    tags: list


def truth_system(fam: Family, effects: list, ctxs: list) -> TruthSystem:
    """Build (or reuse, within this process) the truth model of ``fam`` with ``effects`` ``[(kind, site)]``."""
    key = (fam.name, tuple((k, s, tuple(sorted(c.point.items()))) for (k, s), c in zip(effects, ctxs)))
    if key in _SYSTEMS:
        return _SYSTEMS[key]
    model = lg.load_model(fam.model_path)
    model.name = f"{model.name}_truth_{abs(hash(key)) % 10**10}"
    tags = []
    for i, ((kind, site), ctx) in enumerate(zip(effects, ctxs)):
        tag = f"truth{i}_{kind}"
        BUILDERS[kind].add(model, site, tag, ctx)
        tags.append(tag)
    _stat(model)
    ts = TruthSystem(model, lg.build(lg.derive(model)), tags)
    _SYSTEMS[key] = ts
    return ts


def _fade(t: np.ndarray) -> np.ndarray:
    x = np.clip((t + PRE_S) / (PRE_S / 2), 0.0, 1.0)
    return x * x * (3 - 2 * x)


def _simulate(ts: TruthSystem, t: np.ndarray, funcs: dict, params: dict, delays: dict, stiff: bool):
    fade = _fade(t)
    inputs = {n: f(t - delays.get(n, 0.0)) * fade for n, f in funcs.items()}
    return lg.simulate(ts.system, t, inputs=inputs, params=params, rtol=RTOL, atol=ATOL,
                       method="rosenbrock" if stiff else "dopri5")


def _values(tags, kinds, sizes, ctxs, base):
    p = dict(base)
    delays = {}
    for tag, kind, s, ctx, in zip(tags, kinds, sizes, ctxs):
        b = BUILDERS[kind]
        v = b.off(ctx) if s is None else (s if isinstance(s, dict) else b.values(s, ctx))
        if b.where == "input":
            delays[ctx.settings["input"]] = float(v["tau"])
        else:
            p.update({f"{tag}_{k}": float(x) for k, x in v.items()})
    return p, delays


def _contribution(y_on: dict, y_off: dict, sig: dict, keep: np.ndarray) -> float:
    return max(float(np.sqrt(np.mean((y_on[c][keep] - y_off[c][keep]) ** 2))) / sig[c] for c in sig)


def _site_ctx(fam: Family, kind: str, site: str, ts0: TruthSystem, r0, keep, dt: float, T: float,
              settings: dict) -> SiteCtx:
    """The statistics of ``site`` in the run with every effect off."""
    model = ts0.model
    ctx = SiteCtx(dt=dt, T=T, settings=dict(settings))
    where = BUILDERS[kind].where
    subs = {s: fam.truth.get(s.name, v) for s, v in model.defaults.items()}
    if where == "element":
        e = model.elements[site]
        d = r0.outputs[f"stat_d_{site}"][keep]
        v = r0.outputs[f"stat_v_{site}"][keep]
        ctx.d_rms = float(np.sqrt(np.mean((d - d.mean()) ** 2))) or 1e-9
        ctx.v_rms = float(np.sqrt(np.mean(v ** 2))) or 1e-9
        ctx.force_std = float(np.std(r0.forces[site][keep])) or 1e-9
        ctx.k_el = float(sp.sympify(e.stiffness).subs(subs)) if e.stiffness is not None else 0.0
        ctx.c_el = float(sp.sympify(e.damping).subs(subs)) if e.damping is not None else 0.0
    elif where == "coordinate":
        names = [c.func.__name__ for c in model.q]
        j = names.index(site)
        T_ = model.kinetic_energy
        qd = model.q[j].diff(model.t)
        ctx.mass = float(sp.diff(T_, qd, 2).subs({c.diff(model.t): 0 for c in model.q}).subs(subs))
        ctx.force_scale = ctx.mass * float(np.std(r0.qdd[j][keep]))
        ctx.point = dict(fam.point.get(site, {})) if kind in ("harmonic_force",) and settings.get("point") else {}
    elif where == "output":
        ctx.channel_std = float(np.std(r0.outputs[site][keep]))
    return ctx


def _solve_size(target: float, contrib, linear: bool, s_max: float | None = None) -> tuple[float, float]:
    """Size ``s`` whose contribution ``contrib(s)`` is within 15 % of ``target`` (secant on a log scale).

    ``s`` never exceeds ``s_max`` (the largest size that is still the kind's effect): when the
    target needs more, the size stops there with the contribution it reaches.
    """
    cap = math.inf if s_max is None else float(s_max)
    s = min(1.0, cap)
    c = contrib(s)
    prev = None
    for _ in range(6):
        if c > 0 and abs(math.log(c / target)) < math.log(1.15):
            break
        if s >= cap and c < target:
            break
        if c <= 0 or not math.isfinite(c):
            s_new = s * 10.0
        else:
            slope = 1.0
            if prev is not None and prev[1] > 0 and prev[0] != s:
                slope = min(max(math.log(c / prev[1]) / math.log(s / prev[0]), 0.3), 3.0)
            elif not linear:
                slope = 1.0
            s_new = s * (target / c) ** (1.0 / slope)
        prev = (s, c)
        s = min(s_new, cap)
        c = contrib(s)
    return s, c


def make_record(spec: dict, csv_path) -> dict:
    """Simulate record ``spec`` and write it to ``csv_path``; returns the truth: effects, contributions, noise floor.

    ``spec`` keys: ``family``, ``T``, ``fs``, ``noise``, ``seed``, ``effects`` (a list of dicts with
    ``kind``, ``site``, ``target`` or fixed ``values``, and ``settings``).
    """
    fam = FAMILIES[spec["family"]]
    rng = np.random.default_rng(spec["seed"])
    dt = 1.0 / spec["fs"]
    n = int(round(spec["T"] * spec["fs"]))
    npre = int(round(PRE_S * spec["fs"]))
    t = (np.arange(-npre, n)) * dt
    keep = np.arange(t.size) >= npre
    funcs = fam.inputs(rng, t[0] - 1.0, t[-1] + 1.0)
    effs = spec["effects"]
    kinds = [e["kind"] for e in effs]
    stiff = any(k in ("bouc_wen", "jenkins") for k in kinds)
    # settings drawn per record (frequencies), deterministic in the seed
    settings = []
    for e in effs:
        st = dict(e.get("settings", {}))
        if e["kind"] == "harmonic_force" and "frequency" not in st:
            st["frequency"] = harmonic_frequency(rng, spec["T"], spec["fs"], st.get("on_grid", True))
        if e["kind"] == "flexible_mode" and "frequency" not in st:
            lo, hi = fam.frequencies.get(e["site"], (3.0, 8.0))
            st["frequency"] = float(min(rng.uniform(lo, hi), 0.2 * spec["fs"]))
        if e["kind"] == "input_delay":
            st.setdefault("input", e["site"])
        settings.append(st)
    # the run with every effect off: site statistics
    ctx0 = [SiteCtx(settings=st) for st in settings]
    for c, e, st in zip(ctx0, effs, settings):
        if e["kind"] == "harmonic_force" and st.get("point"):
            c.point = dict(fam.point.get(e["site"], {}))
    base = dict(fam.truth)
    ts = truth_system(fam, [(e["kind"], e["site"]) for e in effs], ctx0)
    p_off, _ = _values(ts.tags, kinds, [None] * len(effs), ctx0, base)
    r0 = _simulate(ts, t, funcs, p_off, {}, stiff)
    ctxs = [_site_ctx(fam, e["kind"], e["site"], ts, r0, keep, dt, spec["T"], st) for e, st in zip(effs, settings)]
    for c, c0 in zip(ctxs, ctx0):
        c.point = c0.point
    chans = fam.channels
    noise = spec["noise"]

    def outputs(sizes):
        p, dl = _values(ts.tags, kinds, sizes, ctxs, base)
        r = _simulate(ts, t, funcs, p, dl, stiff)
        return {c: np.asarray(r.outputs[c]) for c in chans}

    y_off_all = {c: np.asarray(r0.outputs[c]) for c in chans}
    sizes: list = []
    for i, e in enumerate(effs):
        if "values" in e:
            sizes.append(dict(e["values"]))
            continue

        def contrib(s, i=i):
            sz = [None] * len(effs)
            sz[i] = s
            y = outputs(sz)
            sig = {c: noise * float(np.std(y[c][keep])) for c in chans}
            return _contribution(y, y_off_all, sig, keep)

        b = BUILDERS[e["kind"]]
        s, _ = _solve_size(e["target"], contrib, b.linear, b.max_size(ctxs[i]) if b.max_size else None)
        sizes.append(s)
    y_on = outputs(sizes)
    sig = {c: noise * float(np.std(y_on[c][keep])) for c in chans}
    truth = []
    for i, e in enumerate(effs):
        if len(effs) == 1:
            y_off = y_off_all
        else:
            sz = list(sizes)
            sz[i] = None
            y_off = outputs(sz)
        b = BUILDERS[e["kind"]]
        vals = sizes[i] if isinstance(sizes[i], dict) else b.values(sizes[i], ctxs[i])
        truth.append({"kind": e["kind"], "site": e["site"], "target": e.get("target"),
                      "contribution": _contribution(y_on, y_off, sig, keep),
                      "values": {k: float(v) for k, v in vals.items()},
                      "expect": {k: float(v) for k, v in b.expect(vals, ctxs[i]).items()},
                      "settings": {k: v for k, v in settings[i].items()}})
    # the record: inputs as sampled (undelayed), outputs with noise
    cols = {"t": t[keep] - t[keep][0]}
    fade = _fade(t)
    for nme, f in funcs.items():
        cols[nme] = (f(t) * fade)[keep]
    floors = {}
    for c in chans:
        e_ = sig[c] * rng.standard_normal(n)
        y = y_on[c][keep] + e_
        cols[c] = y
        floors[c] = float(np.sqrt(np.mean(e_ ** 2)) / np.std(y))
    np.savetxt(csv_path, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments="",
               fmt="%.12g")
    floor_total = float(np.sqrt(np.mean([v ** 2 for v in floors.values()])))
    return {"effects": truth, "noise_floor": floors, "noise_floor_total": floor_total, "samples": n}
