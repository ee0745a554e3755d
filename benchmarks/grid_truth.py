"""Truth builders of the detection benchmark (``bench_identify_grid.py``): each physical effect written
directly with the Model API, independently of the fitter's effect kinds.

A truth model is the declared model of a family plus one or two effects added here as element
force laws, loads, extra coordinates or output expressions.  Nothing here imports
``lagrange_gen.identify``: the benchmark tests the fitter's library against physics written out
on its own.  Each builder (:data:`BUILDERS`, one per kind name of the fitter's vocabulary) has

- ``where``: the kind of site (``element``, ``coordinate``, ``output``, ``input``);
- ``add(model, site, tag, ctx)``: declares the parameters ``<tag>_<key>`` (default 0 = off) and adds
  the effect at ``site``;
- ``values(s, ctx)``: the parameter values of size ``s`` (``s = 1`` is a modest effect scaled on the
  site's statistics; the benchmark solves for ``s`` to reach a target contribution);
- ``off(ctx)``: values that switch it off;
- ``expect(vals, ctx)``: what ``report.json`` should hold (the identifiable parameters, by key).

``ctx`` (:class:`SiteCtx`) carries the statistics of the site in the run with every effect off
(RMS deflection and rate, force standard deviation, the element's stiffness and damping values,
the coordinate's mass), the record's sample interval and length, and a per-record random
generator for settings such as a harmonic frequency.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import sympy as sp

__all__ = ["SiteCtx", "Builder", "BUILDERS", "element_law"]


@dataclass
class SiteCtx:
    """What a builder knows about its site (from the run with every effect off) and its record.

    Attributes
    ----------
    d_rms, v_rms, force_std : float
        Element: RMS deflection, RMS deflection rate, standard deviation of its force.
    k_el, c_el : float
        Element: its stiffness and damping coefficients at the truth values (0 when absent).
    mass, force_scale : float
        Coordinate: diagonal mass-matrix entry, standard deviation of ``M_jj q_j''``.
    channel_std : float
        Output channel: standard deviation of the noise-free channel.
    dt, T : float
        Sample interval and record length [s].
    settings : dict
        Per-effect settings drawn once per record (harmonic frequency, Bouc-Wen variant, ...).
    point : dict
        Coordinate loads at a point: ``{coordinate: lever arm}`` of the other coordinates moved.
    """

    d_rms: float = 1.0
    v_rms: float = 1.0
    force_std: float = 1.0
    k_el: float = 0.0
    c_el: float = 0.0
    mass: float = 1.0
    force_scale: float = 1.0
    channel_std: float = 1.0
    dt: float = 0.01
    T: float = 10.0
    settings: dict = field(default_factory=dict)
    point: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Builder:
    """One effect written as physics: where it acts, how it is added, sized, switched off and reported."""

    kind: str
    where: str
    add: Callable
    values: Callable
    off: Callable
    expect: Callable
    #: the kind needs an element with a stiffness
    needs_stiffness: bool = False
    #: monotone in the size but not linear (the size solver then bisects on a log scale)
    linear: bool = True
    #: the largest size that is still this kind of effect (``max_size(ctx)``; None: no limit): the size
    #: solver stops there, and the record keeps the contribution it reaches
    max_size: Callable | None = None


def _par(model, tag: str, key: str, value: float = 0.0):
    return model.parameter(f"{tag}_{key}", float(value))


def element_law(model, site: str, tag: str, law) -> None:
    """Add element ``tag`` on the deflection of element ``site`` with force ``law(d, v)`` (acts to reduce d)."""
    model.element(tag, deflection=model.elements[site].deflection, force=law)


def _stiffness_expr(model, site: str):
    e = model.elements[site]
    if e.stiffness is None:
        raise ValueError(f"element {site!r} has no stiffness")
    return e.stiffness


# --------------------------------------------------------------------------- element kinds
def _coulomb_add(model, site, tag, ctx):
    F, v0 = _par(model, tag, "F"), _par(model, tag, "v0", 1.0)
    element_law(model, site, tag, lambda d, v: F * sp.tanh(v / v0))


def _coulomb_values(s, ctx):
    return {"F": s * 0.1 * ctx.force_std, "v0": 0.05 * ctx.v_rms}


def _stribeck_add(model, site, tag, ctx):
    Fc, Fs, vs, v0 = (_par(model, tag, k, d) for k, d in (("Fc", 0), ("Fs", 0), ("vs", 1), ("v0", 1)))
    element_law(model, site, tag, lambda d, v: (Fc + (Fs - Fc) * sp.exp(-(v / vs) ** 2)) * sp.tanh(v / v0))


def _stribeck_values(s, ctx):
    Fc = s * 0.1 * ctx.force_std
    return {"Fc": Fc, "Fs": 1.8 * Fc, "vs": 0.3 * ctx.v_rms, "v0": 0.03 * ctx.v_rms}


def _quad_add(model, site, tag, ctx):
    c2 = _par(model, tag, "c2")
    element_law(model, site, tag, lambda d, v: c2 * v * sp.Abs(v))


def _cubic_add(model, site, tag, ctx):
    k3 = _par(model, tag, "k3")
    element_law(model, site, tag, lambda d, v: k3 * d ** 3)


def _asym_add(model, site, tag, ctx):
    a = _par(model, tag, "a")
    # the damper is stiffer by a in rebound (v > 0) and softer by a in compression
    element_law(model, site, tag, lambda d, v: sp.Piecewise((a * v, v > 0), (-a * v, True)))


def _asym_values(s, ctx):
    return {"a": min(s * 0.1 * ctx.force_std / ctx.v_rms, 0.8 * ctx.c_el)}


def _clearance_add(model, site, tag, ctx):
    kc, g = _par(model, tag, "kc"), _par(model, tag, "g", 1.0)
    # a bump stop on either side: nothing inside |d| < g, a spring kc beyond
    element_law(model, site, tag, lambda d, v: sp.Piecewise((kc * (d - g), d > g), (kc * (d + g), d < -g), (0, True)))


def _clearance_values(s, ctx):
    return {"kc": s * 0.5 * max(ctx.k_el, ctx.force_std / ctx.d_rms), "g": 1.5 * ctx.d_rms}


def _backlash_add(model, site, tag, ctx):
    g = _par(model, tag, "g")
    k = _stiffness_expr(model, site)
    # the element's own spring carries nothing inside the dead band |d| < g and k (d -+ g) beyond it:
    # this element takes away k d inside and k g sign(d) outside
    element_law(model, site, tag, lambda d, v: sp.Piecewise((-k * g, d > g), (k * g, d < -g), (-k * d, True)))


def _bouc_wen_add(model, site, tag, ctx):
    """Bouc-Wen (n = 1): force ``kh z`` on the deflection, ``z' = v - beta |v| z - gamma v |z|`` (z in m).

    ``z`` is a massless coordinate whose own equation ``0 = cz (f(v, z) - z')`` is the evolution law
    (a half degree of freedom: first order, linear in ``z'``); ``cz`` only scales that equation.
    """
    kh, beta, gamma = _par(model, tag, "kh"), _par(model, tag, "beta", 1.0), _par(model, tag, "gamma")
    t = model.t
    d = model.elements[site].deflection
    z = model.coordinate(f"{tag}_z")
    v = d.diff(t)
    f = v - beta * sp.Abs(v) * z - gamma * v * sp.Abs(z)
    model.load(f"{tag}_force", along=d, force=-kh * z)
    model.load(f"{tag}_law", along=z, force=1.0e3 * (f - z.diff(t)))


def _bouc_wen_values(s, ctx):
    zu = 0.5 * ctx.d_rms
    if ctx.settings.get("variant", "softening") == "softening":
        beta, gamma = 0.6 / zu, 0.4 / zu
    else:  # stiffening on loading: beta + gamma < 0
        beta, gamma = 0.2 / zu, -0.5 / zu
    return {"kh": s * 0.2 * max(ctx.k_el, ctx.force_std / ctx.d_rms), "beta": beta, "gamma": gamma}


#: relaxation time of the Jenkins slider's viscoplastic regularisation [s] (exact elastoplastic as it -> 0)
JENKINS_TAU = 5e-4


def _jenkins_add(model, site, tag, ctx):
    """Jenkins element: spring ``kj`` in series with a slider of slip force ``Fy``.

    Slider position ``s`` (massless coordinate): ``kn tau s' = F - clip(F, -Fy, Fy)`` (``kn = kj``) with
    ``F = kj (d - s)`` the spring force: the slider sticks while ``|F| < Fy`` and slips
    (viscoplastically, relaxation time ``tau``) beyond; the force on the deflection is ``F``.
    """
    kj, Fy, kn = _par(model, tag, "kj"), _par(model, tag, "Fy", 1.0), _par(model, tag, "kn", 1.0)
    t = model.t
    d = model.elements[site].deflection
    sl = model.coordinate(f"{tag}_s")
    F = kj * (d - sl)
    excess = F - (sp.Abs(F + Fy) - sp.Abs(F - Fy)) / 2  # F - clip(F, -Fy, Fy)
    model.load(f"{tag}_spring", along=d, force=-F)
    # the slider's equation, divided by the nominal stiffness kn (= kj when on; any positive value when
    # off, so that its first-order equation stays regular)
    model.load(f"{tag}_slider", along=sl, force=excess / kn - JENKINS_TAU * sl.diff(t))


def _jenkins_values(s, ctx):
    kj = s * 0.3 * max(ctx.k_el, ctx.force_std / ctx.d_rms)
    return {"kj": kj, "Fy": kj * 0.5 * ctx.d_rms, "kn": kj}


# --------------------------------------------------------------------------- coordinate kinds
def _along(model, site, ctx):
    q = {c.func.__name__: c for c in model.q}
    r = q[site]
    for other, arm in ctx.point.items():
        r = r + arm * q[other]
    return r


def _harmonic_add(model, site, tag, ctx):
    A, f, ph = _par(model, tag, "A"), _par(model, tag, "f", 1.0), _par(model, tag, "phase")
    model.load(tag, along=_along(model, site, ctx), force=A * sp.sin(2 * sp.pi * f * model.t + ph))


def _harmonic_values(s, ctx):
    return {"A": s * 0.1 * ctx.force_scale, "f": ctx.settings["frequency"], "phase": ctx.settings.get("phase", 0.3)}


def _harmonic_expect(v, ctx):
    out = {"frequency": v["f"], "amplitude": abs(v["A"])}
    out.update({f"arm_{k}": a for k, a in ctx.point.items()})
    return out


def _constant_add(model, site, tag, ctx):
    F = _par(model, tag, "F")
    model.load(tag, along=_along(model, site, ctx), force=F)


def _flex_add(model, site, tag, ctx):
    """A mass ``m`` on a spring ``m w^2`` and a damper ``2 zeta m w`` attached at coordinate ``site``."""
    # the default mass is the typical one (a default of 1e-9 kg made the truth model's mass matrix singular
    # by the derivation's tolerance wherever a record's values are not the defaults: the pair records)
    m = _par(model, tag, "m", 0.03 * ctx.mass)
    f, zeta = _par(model, tag, "f", 1.0), _par(model, tag, "zeta", 0.03)
    zf = model.coordinate(f"{tag}_z")
    x = _along(model, site, ctx)
    w = 2 * sp.pi * f
    model.kinetic_energy = model.kinetic_energy + m * zf.diff(model.t) ** 2 / 2
    model.element(tag, deflection=zf - x, stiffness=m * w ** 2, damping=2 * zeta * m * w)


def _flex_values(s, ctx):
    return {"m": s * 0.03 * ctx.mass, "f": ctx.settings["frequency"], "zeta": 0.03}


# --------------------------------------------------------------------------- output kinds
def _gain_add(model, site, tag, ctx):
    g = _par(model, tag, "g")
    model.outputs[site] = (1 + g) * model.outputs[site]


def _offset_add(model, site, tag, ctx):
    o = _par(model, tag, "o")
    model.outputs[site] = model.outputs[site] + o


def _none_add(model, site, tag, ctx):
    """Input kinds act on the signal the model sees (the benchmark delays the input), not in the equations."""


#: the widest backlash dead band (half width) of a record, in RMS deflections of its element
BACKLASH_MAX_GAP = 1.5


def _lin(key, unit):
    """values(s) of a kind with one amplitude ``key`` = ``s * unit(ctx)``."""
    return lambda s, ctx: {key: s * unit(ctx)}


BUILDERS: dict[str, Builder] = {b.kind: b for b in [
    Builder("coulomb_friction", "element", _coulomb_add, _coulomb_values, lambda c: {"F": 0.0},
            lambda v, c: {"force": v["F"]}),
    Builder("stribeck_friction", "element", _stribeck_add, _stribeck_values, lambda c: {"Fc": 0.0, "Fs": 0.0},
            lambda v, c: {"force": v["Fc"], "static_force": v["Fs"], "stribeck_velocity": v["vs"]}),
    Builder("quadratic_damping", "element", _quad_add, _lin("c2", lambda c: 0.1 * c.force_std / c.v_rms ** 2),
            lambda c: {"c2": 0.0}, lambda v, c: {"c2": v["c2"]}),
    Builder("cubic_stiffness", "element", _cubic_add, _lin("k3", lambda c: 0.1 * c.force_std / c.d_rms ** 3),
            lambda c: {"k3": 0.0}, lambda v, c: {"k3": v["k3"]}, needs_stiffness=True),
    Builder("asymmetric_damping", "element", _asym_add, _asym_values, lambda c: {"a": 0.0},
            lambda v, c: {"c_compression": c.c_el - v["a"], "c_rebound": c.c_el + v["a"]}),
    Builder("clearance", "element", _clearance_add, _clearance_values, lambda c: {"kc": 0.0},
            lambda v, c: {"gap": v["g"], "stiffness": v["kc"]}),
    Builder("backlash", "element", _backlash_add, _lin("g", lambda c: 0.2 * c.d_rms), lambda c: {"g": 0.0},
            lambda v, c: {"gap": v["g"]}, needs_stiffness=True, linear=False,
            # a dead band wider than the deflections is no backlash but the spring taken away, which is the
            # declared model at k = 0 (backlash_04 of the round-robin run: g = 4.6 m, the declared fit took
            # ks to 0.2 % and sat at the noise floor): the gap stays within 1.5 x the RMS deflection (the
            # clearance's own gap), where the spring still engages on the larger strokes
            max_size=lambda c: BACKLASH_MAX_GAP / 0.2),
    Builder("bouc_wen", "element", _bouc_wen_add, _bouc_wen_values, lambda c: {"kh": 0.0},
            # the identifiable combinations at n = 1 (the hysteretic branch's initial stiffness and the two
            # loop-shape coefficients in 1/m): F_h = kh z, z' = v - beta |v| z - gamma v |z|
            lambda v, c: {"alpha": v["kh"], "beta_gamma": v["beta"], "beta_delta": v["gamma"]}, needs_stiffness=True),
    Builder("jenkins", "element", _jenkins_add, _jenkins_values, lambda c: {"kj": 0.0},
            lambda v, c: {"stiffness": v["kj"], "slip_force": v["Fy"]}, needs_stiffness=True),
    Builder("harmonic_force", "coordinate", _harmonic_add, _harmonic_values, lambda c: {"A": 0.0}, _harmonic_expect),
    Builder("constant_force", "coordinate", _constant_add, _lin("F", lambda c: 0.1 * c.force_scale),
            lambda c: {"F": 0.0}, lambda v, c: {"force": v["F"]}),
    Builder("flexible_mode", "coordinate", _flex_add, _flex_values, lambda c: {"m": 1e-9 * c.mass},
            lambda v, c: {"mass": v["m"], "frequency": v["f"], "damping_ratio": v["zeta"]}),
    Builder("sensor_gain", "output", _gain_add, _lin("g", lambda c: 0.01), lambda c: {"g": 0.0},
            lambda v, c: {"gain": 1.0 + v["g"]}),
    Builder("sensor_offset", "output", _offset_add, _lin("o", lambda c: 0.1 * c.channel_std), lambda c: {"o": 0.0},
            lambda v, c: {"offset": v["o"]}),
    Builder("input_delay", "input", _none_add, _lin("tau", lambda c: c.dt), lambda c: {"tau": 0.0},
            lambda v, c: {"delay": v["tau"]}),
]}

#: reported keys whose error is taken on their deviation from a neutral value (a gain of 1 is none)
NEUTRAL = {("sensor_gain", "gain"): 1.0}

#: other names a kind's implementation may give the same identifiable quantity (kinds whose
#: vocabulary is not fixed by the design document yet)
SYNONYMS = {
    ("jenkins", "stiffness"): ("stiffness", "k", "kj", "spring_stiffness", "k_series"),
    ("jenkins", "slip_force"): ("slip_force", "yield_force", "force", "fy", "f_slip"),
    ("bouc_wen", "alpha"): ("alpha", "stiffness", "kh", "hysteretic_stiffness"),
    ("bouc_wen", "beta_gamma"): ("beta_gamma", "beta"),
    ("bouc_wen", "beta_delta"): ("beta_delta", "gamma"),
}


def param_errors(kind: str, reported: dict, expected: dict) -> dict:
    """Relative error of each expected identifiable parameter (``None`` when the report lacks it).

    A frequency is compared in Hz (absolute error, key ``frequency_hz``) as well as relatively; a gain
    on its deviation from 1 (:data:`NEUTRAL`).
    """
    out: dict = {}
    for key, true in expected.items():
        names = SYNONYMS.get((kind, key), (key,))
        got = next((reported[n] for n in names if n in reported and reported[n] is not None), None)
        if got is None:
            out[key] = None
            continue
        ref = NEUTRAL.get((kind, key), 0.0)
        den = abs(true - ref)
        out[key] = float(abs(got - true) / den) if den > 0 else float(abs(got - true))
        if key == "frequency":
            out["frequency_hz"] = float(abs(got - true))
    return out


def harmonic_frequency(rng: np.random.Generator, T: float, fs: float, on_grid: bool) -> float:
    """A harmonic line between max(0.5, 10/T) Hz and 0.35 fs (log-uniform), on or off the record's grid 1/T."""
    lo, hi = max(0.5, 10.0 / T), 0.35 * fs
    f = math.exp(rng.uniform(math.log(lo), math.log(hi)))
    k = max(1, int(round(f * T)))
    return (k if on_grid else k + float(rng.uniform(0.25, 0.75))) / T
