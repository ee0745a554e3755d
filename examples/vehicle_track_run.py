"""Seed 002 studies on the vehicle-track model of examples/vehicle_track_talebitooti.py: wheel flat, sleeper count, active suspension.

Run::

    python examples/vehicle_track_run.py flat       [--speed 20] [--figures docs/figures]
    python examples/vehicle_track_run.py sleepers   [--counts 20 30 40]
    python examples/vehicle_track_run.py resonance  [--speed 20]
    python examples/vehicle_track_run.py active     [--speeds 10 15 20 30 40] [--irregularity cosine|random|both]
    python examples/vehicle_track_run.py all

Each prints one JSON document with its figures and writes small PNGs ``vt_*.png``.

* ``flat``: a 50 mm rounded wheel flat (depth L_f^2/(16 R)) on the leading wheel, first hitting
  the rail at t = 50 ms, nonlinear one-sided Hertz contact, N = 40 sleepers, 40 rail modes:
  the contact-force history, the time the force stays exactly zero (separation), the impact peak
  against the static load, and the dominant period of the force oscillation after impact (the
  spectral peak of F - P0 over the 40 ms after the peak; paper: about 10 ms).
* ``sleepers``: the same flat with N sleepers (rail (N + 1) a long, N modes): peak force,
  separation time, period, static rail deflection under the wheel.
* ``resonance``: which resonance sets the period after the flat impact: the closed form of a
  wheel on an infinite rail on a smeared pad-sleeper-ballast foundation, the peak of the
  linearised model's wheel response, and the flat run's period, for the assumed track and
  stiffer or lighter variants (parameter overrides, one compiled module).
* ``active``: the PID secondary actuators (integral states as half DOF), gains (Kp, Ki, Kd),
  shared by both actuators as the paper's three GA variables, tuned by scipy's
  differential_evolution on the RMS car-body acceleration at the lowest speed over one of three
  irregularities (``--irregularity``): a periodic profile of one wavelength (``harmonic``), one
  isolated cosine dip of that wavelength (``cosine``), or the FRA class-4 random profile
  (``random``); then the reduction 1 - rms(active)/rms(passive) at every speed, and the
  reduction against frequency from the linearised transfer functions.  The model is the moving-irregularity variant (contacts fixed on the rail, bilateral
  linearised Hertz, so linear time-invariant: the state-space matrices of the compiled model
  and ``scipy.signal.lsim``), which keeps the track's
  flexibility but not sleeper passing; a run of several seconds then fits on the 40-sleeper
  rail.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import math
import time
from pathlib import Path

import numpy as np

import lagrange_gen as lg
from lagrange_gen.runtime.evaluators.compiled import CompiledEvaluator
from lagrange_gen.runtime.linear import state_space
from lagrange_gen.runtime.simulate import static_equilibrium
from lagrange_gen.track import flat_depth, fra_psd, random_profile, wavelength_band, wheel_flat

HERE = Path(__file__).resolve().parent
FIG = HERE.parent / "docs" / "figures"
FLAT_LENGTH = 0.05          #: m, wheel-flat length (Newton and Clark's order of size)
T_FIRST = 0.05              #: s, first flat impact


def _vt():
    spec = importlib.util.spec_from_file_location("vehicle_track_talebitooti", HERE / "vehicle_track_talebitooti.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


VT = _vt()
_BUILT: dict = {}


def system_for(**kw):
    """(model, system) of ``VT.build_model(**kw)``, built once per process (and cached on disk)."""
    key = tuple(sorted(kw.items()))
    if key not in _BUILT:
        model = VT.build_model(**kw)
        _BUILT[key] = (model, lg.build(lg.derive(model)))
    return _BUILT[key]


def equilibrium(system, params=None) -> np.ndarray:
    """Static equilibrium under gravity, started inside the contacts (every vertical coordinate 1 mm down).

    With the PID actuators the integrators are frozen (``pid_on = 0``, gains 0): the passive
    equilibrium, with ``s = 0``.
    """
    q0 = np.array([1e-3 if n.startswith(("Z_", "zs_")) else 0.0 for n in system.coordinates])
    p = dict(params or {})
    if "pid_on" in system.params:
        p.update(pid_on=0.0, Kp=0.0, Ki=0.0, Kd=0.0)
    return static_equilibrium(system, params=p, q0=q0)


def at_rest(system, params=None) -> np.ndarray:
    """``y0 = [q_e, 0]``: the run starts from the static equilibrium."""
    qe = equilibrium(system, params)
    return np.concatenate([qe, np.zeros_like(qe)])


def dominant_period(t: np.ndarray, f: np.ndarray, f_min: float = 30.0) -> float:
    """Period (s) of the largest spectral peak of ``f - mean`` above ``f_min`` Hz (Hann window, zero padded x8).

    ``f_min`` leaves out the body, bogie and wheel-lift motions (below 30 Hz here); the window of
    40 ms resolves about 25 Hz, so the peak is read from the zero-padded spectrum.
    """
    x = (f - f.mean()) * np.hanning(f.size)
    n = 8 * f.size
    spec = np.abs(np.fft.rfft(x, n))
    freq = np.fft.rfftfreq(n, t[1] - t[0])
    spec[freq < f_min] = 0.0                      # body and bogie motions are not the impact ringing
    return 1.0 / freq[int(np.argmax(spec))]


def flat_run(n_sleepers: int = 40, speed: float = 20.0, t_end: float = 0.15, fs: float = 50_000.0,
             params: dict | None = None, rail: str = "modal") -> dict:
    """The wheel-flat run (see the module docstring); returns the figures and the force history.

    ``params`` overrides model parameters (e.g. ``{"Mw": 200.0}`` or the track's ``s_kp``, ``s_kb``);
    ``rail="fe"``: the finite-element rail (44 nodes for 40 sleepers, the same node spacing otherwise).
    """
    extra = {} if rail == "modal" else {"rail": rail, "n_nodes": VT.fe_nodes(n_sleepers)}
    model, system = system_for(n_sleepers=n_sleepers, **extra)
    params = dict(params or {})
    t = np.arange(0.0, t_end + 0.5 / fs, 1.0 / fs)
    for c in model.contacts:
        c.check_run(t[-1], {"V": speed})
    r1 = wheel_flat(t, speed, VT.R_WHEEL, FLAT_LENGTH, t_first=T_FIRST, repeat=False)
    zero = np.zeros_like(t)
    y0 = at_rest(system, dict(params, V=speed))
    t0 = time.perf_counter()
    res = lg.simulate(system, t, inputs={"r1": r1, "r2": zero, "r3": zero, "r4": zero}, params=dict(params, V=speed),
                      y0=y0, max_step=2e-5, intersample="foh")
    wall = time.perf_counter() - t0
    F = res.outputs["F_c1"]
    P0 = float(F[t < T_FIRST].mean())
    sep = (F == 0.0) & (t >= T_FIRST)
    i_pk = int(np.argmax(F))
    win = (t >= t[i_pk]) & (t <= t[i_pk] + 0.04)
    return {"n_sleepers": n_sleepers, "n_coordinates": system.n, "speed_m_s": speed, "flat_length_m": FLAT_LENGTH,
            "flat_depth_mm": 1e3 * flat_depth(FLAT_LENGTH, VT.R_WHEEL), "static_load_kN": P0 / 1e3,
            "static_load_expected_kN": VT.static_wheel_load() / 1e3,
            "separation_ms": 1e3 * float(sep.sum()) / fs,
            "separation_start_ms": 1e3 * float(t[sep][0]) if sep.any() else None,
            "peak_kN": float(F[i_pk]) / 1e3, "peak_time_ms": 1e3 * float(t[i_pk]), "peak_over_static": float(F[i_pk]) / P0,
            "dominant_period_ms": 1e3 * dominant_period(t[win], F[win]),
            "rail_defl_static_mm": 1e3 * float(res.outputs["w_c1"][0]), "run_wall_s": wall,
            "_t": t, "_F": F}


# --------------------------------------------------------------------------- P2 resonance
def track_point_stiffness(omega: float, EI: float, m_r: float, a: float, kp: float, ms: float, kb: float) -> float:
    """Dynamic point stiffness (N/m) of an infinite rail on a smeared two-layer foundation, undamped.

    Per support the pad ``kp`` carries the sleeper ``ms`` on the ballast ``kb``:
    ``k_s(w) = kp (kb - ms w^2) / (kp + kb - ms w^2)``; smeared over the spacing ``a`` and less the
    rail's inertia, ``k_f(w) = k_s(w) / a - m_r w^2`` (N/m^2); the rail on that Winkler foundation
    has the point stiffness ``8 EI beta^3``, ``beta = (k_f / 4 EI)^(1/4)`` (at ``w = 0`` the static
    ``2 k / beta``).  Returns ``nan`` where ``k_f <= 0`` (above the sleeper-on-ballast or the
    foundation's own resonance, where the track is mass-like).
    """
    ksw = kb - ms * omega ** 2
    den = kp + ksw
    if ksw <= 0 or den <= 0:
        return float("nan")
    kf = kp * ksw / den / a - m_r * omega ** 2
    if kf <= 0:
        return float("nan")
    return 8.0 * EI * (kf / (4.0 * EI)) ** 0.75


def p2_closed_form(Mw: float, k_H: float, EI: float, m_r: float, a: float, kp: float, ms: float, kb: float) -> float | None:
    """Frequency (Hz) of the wheel-on-track (P2-type) resonance: ``Mw w^2 = (1/k_H + 1/K_t(w))^-1``.

    ``K_t`` from :func:`track_point_stiffness`; the wheel mass ``Mw`` on the linearised Hertz
    spring ``k_H`` in series with the track (the primary suspension, 2-3 orders softer, left out).
    Solved by bisection below the first frequency where the track turns mass-like; ``None`` if
    the wheel mass is too light for a root there.
    """
    def g(w):
        kt = track_point_stiffness(w, EI, m_r, a, kp, ms, kb)
        return float("nan") if math.isnan(kt) else 1.0 / (1.0 / k_H + 1.0 / kt) - Mw * w ** 2

    lo, hi = 1.0, 1.0
    while hi < 2 * math.pi * 5e3 and not math.isnan(g(hi)) and g(hi) > 0:
        lo, hi = hi, hi * 1.05
    if math.isnan(g(hi)):                      # the track went mass-like first: refine that edge
        while hi - lo > 1e-6 * hi:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if not math.isnan(g(mid)) else (lo, mid)
        return None if g(lo) > 0 else None
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(mid) > 0 else (lo, mid)
    return 0.5 * (lo + hi) / (2 * math.pi)


def _track_values(params: dict) -> dict:
    tr, v = VT.TRACK, VT.VEHICLE
    return dict(Mw=params.get("Mw", v["Mw"]), EI=params.get("r_EI", tr["EI"]), m_r=params.get("r_m", tr["mr"]),
                a=tr["a"], kp=params.get("s_kp", tr["kp"]), ms=params.get("s_ms", tr["ms"]), kb=params.get("s_kb", tr["kb"]))


def contact_frf_peak(system, params: dict | None = None, wheel: int = 1, band=(20.0, 300.0)) -> dict:
    """Wheel-on-track (P2-type) resonance of the model linearised about its static equilibrium at ``V = 0``.

    The transfer function of the wheel's displacement ``Z_w<wheel>`` to its own defect input
    ``r<wheel>``, ``H(s) = e_w (s I - A)^-1 (B0 + s B1)``, from the compiled model (``A``, ``B0``,
    ``B1`` by :func:`lagrange_gen.runtime.linear.state_space`): the wheel follows the input through the
    contact and track springs, ``|H|`` peaks where wheel and track bounce together.  Returns the
    frequency of ``max |H|`` in ``band``, the contact's linearised stiffness (``dF/d delta``, by
    central differences of the output ``F_c<wheel>``) and the static load.
    """
    p_over = dict(params or {}, V=0.0)
    ev = CompiledEvaluator(system)
    qe = equilibrium(system, p_over)
    x = np.concatenate([qe, np.zeros(system.nx - system.n)])
    p = system.param_vector(p_over)
    ss = state_space(ev, p, x=x)
    nw = len(ev.inputs)
    iw, io = list(ev.inputs).index(f"r{wheel}"), list(ev.outputs).index(f"F_c{wheel}")
    z = np.zeros(nw)
    e = np.zeros(nw); e[iw] = 1e-9
    k_lin = -(ev.output_values(0.0, x, p, e, z, z)[io] - ev.output_values(0.0, x, p, -e, z, z)[io]) / 2e-9
    A, B0, B1 = ss["A"], ss["B0"][:, iw], ss["B1"][:, iw]
    iz = list(system.coordinates).index(f"Z_w{wheel}")
    freqs = np.linspace(band[0], band[1], 561)
    mag = np.empty_like(freqs)
    eye = np.eye(A.shape[0])
    for i, f in enumerate(freqs):
        s_ = 2j * math.pi * f
        mag[i] = abs(np.linalg.solve(s_ * eye - A, B0 + s_ * B1)[iz])
    i = int(np.argmax(mag))
    F0 = float(ev.output_values(0.0, x, p, z, z, z)[io])
    return {"frf_peak_hz": float(freqs[i]), "k_H_linear": float(k_lin), "static_load_N": F0, "_f": freqs, "_mag": mag}


def resonance_study(n_sleepers: int = 20, speed: float = 20.0, variants: dict | None = None) -> dict:
    """P2 resonance against the flat's ringing: closed form, linearised FRF peak, simulated period, per variant."""
    model, system = system_for(n_sleepers=n_sleepers)
    variants = variants if variants is not None else RESONANCE_VARIANTS
    rows = {}
    for name, prm in variants.items():
        fr = contact_frf_peak(system, prm)
        tv = _track_values(prm)
        f_cf = p2_closed_form(k_H=fr["k_H_linear"], **tv)
        fl = flat_run(n_sleepers, speed, params=prm)
        rows[name] = {"params": prm, "closed_form_hz": f_cf, "closed_form_period_ms": None if f_cf is None else 1e3 / f_cf,
                      "frf_peak_hz": fr["frf_peak_hz"], "frf_period_ms": 1e3 / fr["frf_peak_hz"],
                      "sleeper_on_ballast_hz": math.sqrt(tv["kb"] / tv["ms"]) / (2 * math.pi),
                      "flat_period_ms": fl["dominant_period_ms"],
                      "flat_peak_kN": fl["peak_kN"], "static_load_kN": fl["static_load_kN"], "k_H_linear": fr["k_H_linear"]}
    return {"n_sleepers": n_sleepers, "speed_m_s": speed, "by_variant": rows}


TR = VT.TRACK
RESONANCE_VARIANTS = {
    "assumed": {},
    "Mw 250 kg": {"Mw": 250.0},
    "track x2": {"s_kp": 2 * TR["kp"], "s_kb": 2 * TR["kb"]},
    "track x3": {"s_kp": 3 * TR["kp"], "s_kb": 3 * TR["kb"]},
}


def cmd_flat(args) -> dict:
    out = {}
    runs = {}
    for v in args.speeds:
        r = flat_run(40, v)
        runs[v] = r
        out[f"V={v:g}"] = {k: val for k, val in r.items() if not k.startswith("_")}
    if args.figures:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6.0, 3.2))
        for v, r in runs.items():
            m = (r["_t"] > T_FIRST - 0.005) & (r["_t"] < T_FIRST + 0.06)
            ax.plot(1e3 * (r["_t"][m] - T_FIRST), r["_F"][m] / 1e3, lw=1, label=f"V = {v:g} m/s")
        ax.set_xlabel("time after the flat reaches the contact (ms)")
        ax.set_ylabel("contact force, wheel 1 (kN)")
        ax.set_title("Seed 002: 50 mm wheel flat, 40 sleepers, Hertz contact", fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        path = Path(args.figures) / "vt_flat_force.png"
        fig.savefig(path, dpi=90)
        out["figure"] = str(path)
    return out


def cmd_sleepers(args) -> dict:
    rows = {}
    for n in args.counts:
        r = flat_run(n, args.speed)
        rows[n] = {k: val for k, val in r.items() if not k.startswith("_")}
    return {"speed_m_s": args.speed, "by_sleepers": rows}


# --------------------------------------------------------------------------- active suspension
ACTIVE_KW = dict(n_sleepers=40, contact="bilateral", active=True, moving=False)
GAIN_BOUNDS = [(0.0, 2.0e5), (0.0, 2.0e5), (0.0, 1.5e5)]     #: Kp N/m, Ki N/(m s), Kd N s/m


def irregularity_inputs(t: np.ndarray, speed: float, seed: int = 1, ramp: float = 0.5) -> dict:
    """FRA class-4 vertical irregularity (wavelengths 1-60 m) under the four wheels, positive down.

    Wheel i sees the profile at ``x = x_i + V t`` (x_i its offset, wheel 1 ahead); the first
    ``ramp`` seconds fade it in (a cosine window), so the run starts from rest.
    """
    span = (min(VT.WHEEL_X) - 1.0, max(VT.WHEEL_X) + speed * t[-1] + 1.0)
    prof = random_profile(fra_psd(4), span, seed=seed, band=wavelength_band(1.0, 60.0), dx=0.05)
    win = np.where(t < ramp, 0.5 * (1 - np.cos(np.pi * np.clip(t / ramp, 0, 1))), 1.0)
    return {f"r{i + 1}": win * prof(VT.WHEEL_X[i] + speed * t) for i in range(4)}


# ASSUMED: 12 m, not 10 m: with the bogie centres 2 l1 = 5 m apart a 10 m (or 10/3 m) wavelength
# reaches the two bogies in antiphase and cancels the body bounce exactly
COSINE_DIP = dict(wavelength=12.0, depth=5e-3, t_hit=0.3)   #: m, m, s: the fixed-wavelength irregularity


def harmonic_inputs(t: np.ndarray, speed: float, wavelength: float = COSINE_DIP["wavelength"],
                    amplitude: float = 0.5 * COSINE_DIP["depth"], ramp: float = 0.5) -> dict:
    """A periodic irregularity ``amplitude sin(2 pi x / wavelength)`` under each wheel, faded in over ``ramp`` s.

    One temporal frequency ``V / wavelength`` once faded in: the steady reduction is the
    transfer-function ratio at that frequency (:meth:`ActiveStudy.reduction_spectrum`).
    """
    win = np.where(t < ramp, 0.5 * (1 - np.cos(np.pi * np.clip(t / ramp, 0, 1))), 1.0)
    return {f"r{i + 1}": win * amplitude * np.sin(2 * math.pi * (VT.WHEEL_X[i] + speed * t) / wavelength) for i in range(4)}


def cosine_dip_inputs(t: np.ndarray, speed: float, wavelength: float = COSINE_DIP["wavelength"],
                      depth: float = COSINE_DIP["depth"], t_hit: float = COSINE_DIP["t_hit"]) -> dict:
    """One isolated cosine dip ``depth/2 (1 - cos(2 pi s / wavelength))``, ``0 <= s <= wavelength``, under each wheel.

    The leading wheel enters it at ``t_hit``, wheel i ``(x_1 - x_i) / V`` later (positive down).
    Its content sits at the temporal frequency ``V / wavelength``: a fixed-wavelength input moves
    up the frequency axis as the speed rises.
    """
    from lagrange_gen.track import dipped_joint

    xj = VT.WHEEL_X[0] + speed * t_hit + wavelength / 2
    return {f"r{i + 1}": dipped_joint(t, speed, xj, depth, wavelength, x0=VT.WHEEL_X[i]) for i in range(4)}


class ActiveStudy:
    """The moving-irregularity model with the PID actuators, its equilibrium and its runs."""

    def __init__(self, t_end: float = 3.0, dt: float = 4e-3, t_settle: float = 1.0, irregularity: str = "random",
                 wavelength: float = COSINE_DIP["wavelength"], built: tuple | None = None) -> None:
        if irregularity not in ("random", "cosine", "harmonic"):
            raise ValueError(f"irregularity must be 'random', 'cosine' or 'harmonic', got {irregularity!r}")
        self.irregularity, self.wavelength = irregularity, float(wavelength)
        # built: another (model, system) with the PID (e.g. a small test model), linearised at V = 0
        self.model, self.system = system_for(**ACTIVE_KW) if built is None else built
        self.t = np.arange(0.0, t_end + 0.5 * dt, dt)
        self.mask = self.t >= t_settle
        self.base = {"V": 0.0} if "V" in self.system.params else {}
        qe = equilibrium(self.system, self.base)
        names = list(self.system.coordinates)
        ic, it = names.index("Z_c"), names.index("theta_c")
        l1 = VT.VEHICLE["l1"]
        self.zref = {"zref1": qe[ic] - l1 * qe[it], "zref2": qe[ic] + l1 * qe[it]}
        self.names = names
        self.ev = CompiledEvaluator(self.system)
        self.xe = np.concatenate([qe, np.zeros(self.system.nx - self.system.n)])
        self._inputs: dict = {}

    def run(self, speed: float, gains=(0.0, 0.0, 0.0)) -> dict:
        """One run about the static equilibrium: ``{output: samples}`` for the body accelerations and ``u1``.

        The model is linear time-invariant: ``dx' = A dx + B0 w + B1 w'`` about the equilibrium,
        with ``A``, ``B0``, ``B1`` from the compiled model (:func:`lagrange_gen.runtime.linear.state_space`)
        and the response by ``scipy.signal.lsim`` (exact for inputs linear between samples, as
        ``lg.simulate(..., method="exact", intersample="foh")``, without its per-run setup).
        """
        from scipy.signal import lsim

        if speed not in self._inputs:
            w = {"random": lambda: irregularity_inputs(self.t, speed),
                 "cosine": lambda: cosine_dip_inputs(self.t, speed, self.wavelength),
                 "harmonic": lambda: harmonic_inputs(self.t, speed, self.wavelength)}[self.irregularity]()
            W = np.column_stack([w[n] for n in self.ev.inputs])
            self._inputs[speed] = np.hstack([W, np.gradient(W, self.t, axis=0)])
        p = self.system.param_vector(dict(self.base, **self.zref, Kp=gains[0], Ki=gains[1], Kd=gains[2]))
        ss = state_space(self.ev, p, x=self.xe)
        A, B = ss["A"], np.hstack([ss["B0"], ss["B1"]])
        n = self.system.n
        iv = {name: n + self.ev.full_index.index(self.names.index(name)) for name in ("Z_c", "theta_c")}
        iq = {name: self.names.index(name) for name in ("Z_c", "theta_c", "Z_b1", "s_1")}
        l1 = VT.VEHICLE["l1"]
        # outputs: accelerations are rows of x' = A x + B u; u1 from the states
        C = np.vstack([A[iv["Z_c"]], A[iv["theta_c"]], np.zeros(A.shape[0])])
        e_row = np.zeros(A.shape[0]); e_row[iq["Z_c"]], e_row[iq["theta_c"]] = 1.0, -l1
        ed_row = np.zeros(A.shape[0]); ed_row[iv["Z_c"]], ed_row[iv["theta_c"]] = 1.0, -l1
        C[2] = gains[0] * e_row + gains[2] * ed_row
        C[2, iq["s_1"]] += gains[1]
        D = np.vstack([B[iv["Z_c"]], B[iv["theta_c"]], np.zeros(B.shape[1])])
        _, y, _ = lsim((A, B, C, D), self._inputs[speed], self.t, interp=True)
        if not np.all(np.isfinite(y)) or np.abs(y).max() > 1e6:
            raise lg.LagrangeGenError("active run diverged")
        return {"acc_body": y[:, 0], "acc_body_pitch": y[:, 1], "u1": y[:, 2]}

    def reduction_spectrum(self, gains, speed: float | None, freqs) -> np.ndarray:
        """``1 - |a_active(f)| / |a_passive(f)|`` of the body vertical acceleration for one irregularity profile.

        Every wheel sees the same profile, wheel i delayed by ``(x_1 - x_i) / V``; the ratio is
        that of the transfer functions ``s e_v (s I - A)^-1 sum_i (B0_i + s B1_i) e^{-s (x_1 - x_i)/V}``
        of the linearised model, so it holds for any irregularity amplitude.  ``speed=None``:
        all wheels in phase (the body-bounce input, which no wheel spacing cancels).
        """
        n, ins = self.system.n, list(self.ev.inputs)
        iv = n + self.ev.full_index.index(self.names.index("Z_c"))
        out = []
        for g in ((0.0, 0.0, 0.0), gains):
            prm = dict(self.base, **self.zref, Kp=g[0], Ki=g[1], Kd=g[2])
            ss = state_space(self.ev, self.system.param_vector(prm), x=self.xe)
            A, eye, row = ss["A"], np.eye(ss["A"].shape[0]), []
            for f in freqs:
                s_ = 2j * math.pi * f
                b = sum((ss["B0"][:, ins.index(f"r{i + 1}")] + s_ * ss["B1"][:, ins.index(f"r{i + 1}")])
                        * (1.0 if speed is None else np.exp(-s_ * (VT.WHEEL_X[0] - VT.WHEEL_X[i]) / speed))
                        for i in range(4))
                row.append(abs(s_ * np.linalg.solve(s_ * eye - A, b)[iv]))
            out.append(np.array(row))
        return 1.0 - out[1] / out[0]

    def rms(self, res, name: str = "acc_body") -> float:
        return float(np.sqrt(np.mean(res[name][self.mask] ** 2)))

    def cost(self, gains, speed: float, passive: float) -> float:
        """RMS body acceleration relative to the passive vehicle (unstable or failed runs: 10)."""
        try:
            res = self.run(speed, gains)
        except lg.LagrangeGenError:
            return 10.0
        a = self.rms(res)
        return a / passive if math.isfinite(a) else 10.0


def active_table(irregularity: str, speeds, args) -> dict:
    """Tune the shared gains at ``speeds[0]`` on ``irregularity``, then the reductions at every speed."""
    from scipy.optimize import differential_evolution

    cosine = irregularity in ("cosine", "harmonic")
    # the isolated dip: the whole run from rest (it passes in 0.3 + 16.2 m / V s and decays);
    # random and harmonic inputs: after the fade-in, from 1 s
    st = ActiveStudy(t_end=args.t_end, dt=args.dt, t_settle=0.0 if irregularity == "cosine" else 1.0,
                     irregularity=irregularity, wavelength=args.wavelength)
    v0 = speeds[0]
    passive0 = st.rms(st.run(v0))
    t0 = time.perf_counter()
    opt = differential_evolution(st.cost, GAIN_BOUNDS, args=(v0, passive0), maxiter=args.maxiter, popsize=args.popsize,
                                 seed=0, tol=1e-3, polish=False)
    tune_s = time.perf_counter() - t0
    gains = [float(g) for g in opt.x]
    rows = {}
    for v in speeds:
        rp, ra = st.run(v), st.run(v, gains)
        ap, aa = st.rms(rp), st.rms(ra)
        pk = lambda r: float(np.abs(r["acc_body"]).max())
        rows[f"{v:g}"] = {"rms_acc_passive": ap, "rms_acc_active": aa, "reduction_pct": 100 * (1 - aa / ap),
                          "peak_reduction_pct": 100 * (1 - pk(ra) / pk(rp)),
                          "rms_pitch_acc_passive": st.rms(rp, "acc_body_pitch"),
                          "rms_pitch_acc_active": st.rms(ra, "acc_body_pitch"),
                          "rms_u1_kN": st.rms(ra, "u1") / 1e3, "max_u1_kN": float(np.abs(ra["u1"]).max()) / 1e3}
        if cosine:
            rows[f"{v:g}"]["excitation_hz"] = v / st.wavelength
    freqs = np.array([0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 15.0, 20.0])
    spec = st.reduction_spectrum(gains, None, freqs)
    return {"irregularity": irregularity, "wavelength_m": st.wavelength if cosine else None, "t_end_s": args.t_end,
            "n_coordinates": st.system.n, "half_dof": list(st.system.half_dof),
            "tuned_at_m_s": v0, "gains": {"Kp": gains[0], "Ki": gains[1], "Kd": gains[2]},
            "cost": float(opt.fun), "evaluations": int(opt.nfev), "tuning_wall_s": tune_s, "by_speed": rows,
            "reduction_spectrum_pct": {f"{f:g}": 100 * float(r) for f, r in zip(freqs, spec)}}


def cmd_active(args) -> dict:
    kinds = ["harmonic", "cosine", "random"] if args.irregularity == "all" else [args.irregularity]
    out = {k: active_table(k, args.speeds, args) for k in kinds}
    if args.figures:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(8.0, 3.2))
        for k, tab in out.items():
            rows = tab["by_speed"]
            vs = [float(v) for v in rows]
            lab = {"cosine": f"one cosine dip, {args.wavelength:g} m", "random": "FRA class 4, 1-60 m",
                   "harmonic": f"harmonic, {args.wavelength:g} m"}[k]
            sty = {"harmonic": "o-", "cosine": "^-.", "random": "s--"}[k]
            ax.plot(vs, [rows[v]["reduction_pct"] for v in rows], sty, label=lab)
            spec = tab["reduction_spectrum_pct"]
            ax2.semilogx([float(f) for f in spec], list(spec.values()), sty, label=f"gains tuned on {lab}")
        ax.axhline(60, color="grey", lw=0.8, ls=":")
        ax.set_xlabel("speed (m/s)")
        ax.set_ylabel("RMS body vertical acc. reduction (%)")
        ax.set_title(f"Seed 002: PID tuned at {args.speeds[0]:g} m/s", fontsize=9)
        ax2.set_xlabel("frequency (Hz)")
        ax2.set_ylabel("1 - |a_active| / |a_passive| (%)")
        ax2.set_title("reduction against frequency (wheels in phase)", fontsize=9)
        for a_ in (ax, ax2):
            a_.legend(fontsize=7)
            a_.grid(alpha=0.3)
        fig.tight_layout()
        path = Path(args.figures) / "vt_active_reduction.png"
        fig.savefig(path, dpi=90)
        out["figure"] = str(path)
    return out


def _check_ranges(ap: argparse.ArgumentParser, a: argparse.Namespace) -> None:
    """Refuse (argparse's usage error, exit 2) a non-positive or non-finite speed, length or count."""
    for name in ("speed", "t_end", "dt", "wavelength", "maxiter", "popsize"):
        value = getattr(a, name)
        if not (np.isfinite(value) and value > 0):
            ap.error(f"--{name.replace('_', '-')} must be a positive number, got {value}")
    for name in ("speeds", "counts"):
        for value in getattr(a, name) or ():
            if not (np.isfinite(value) and value > 0):
                ap.error(f"--{name} must hold positive numbers, got {value}")
    if min(a.counts) < 2:
        ap.error(f"--counts needs at least 2 sleepers per model, got {min(a.counts)}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", choices=["flat", "sleepers", "resonance", "active", "all"])
    ap.add_argument("--speeds", type=float, nargs="+", default=None)
    ap.add_argument("--speed", type=float, default=20.0, help="speed of the sleeper study (m/s)")
    ap.add_argument("--counts", type=int, nargs="+", default=[20, 30, 40])
    ap.add_argument("--maxiter", type=int, default=4, help="differential_evolution generations")
    ap.add_argument("--popsize", type=int, default=4, help="differential_evolution population per gain")
    ap.add_argument("--t-end", type=float, default=4.0, help="length of each active-suspension run (s)")
    ap.add_argument("--irregularity", choices=["harmonic", "cosine", "random", "all"], default="all",
                    help="active study input: a periodic profile of one wavelength, one isolated cosine dip, the "
                         "FRA class-4 random profile, or all three (default)")
    ap.add_argument("--wavelength", type=float, default=COSINE_DIP["wavelength"], help="cosine dip wavelength (m)")
    ap.add_argument("--dt", type=float, default=4e-3, help="output step of the active-suspension runs (s)")
    ap.add_argument("--figures", default=str(FIG), help="folder of the PNGs ('' for none)")
    a = ap.parse_args(argv)
    _check_ranges(ap, a)
    out = {}
    if a.study in ("flat", "all"):
        ns = argparse.Namespace(**{**vars(a), "speeds": a.speeds or [10.0, 20.0, 30.0]})
        out["flat"] = cmd_flat(ns)
    if a.study in ("sleepers", "all"):
        out["sleepers"] = cmd_sleepers(a)
    if a.study in ("resonance", "all"):
        res = resonance_study(20, a.speed)
        out["resonance"] = res
    if a.study in ("active", "all"):
        ns = argparse.Namespace(**{**vars(a), "speeds": a.speeds or [10.0, 15.0, 20.0, 30.0, 40.0]})
        out["active"] = cmd_active(ns)
    print(json.dumps(out, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
