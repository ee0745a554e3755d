"""Seed 002 studies on the vehicle-track model of examples/vehicle_track_talebitooti.py: wheel flat, sleeper count, active suspension.

Run::

    python examples/vehicle_track_run.py flat       [--speed 20] [--figures docs/figures]
    python examples/vehicle_track_run.py sleepers   [--counts 20 30 40]
    python examples/vehicle_track_run.py active     [--speeds 10 15 20 30 40] [--maxiter 4] [--popsize 4]
    python examples/vehicle_track_run.py all

Each prints one JSON document with its figures and writes small PNGs ``vt_*.png``.

* ``flat``: a 50 mm rounded wheel flat (depth L_f^2/(16 R)) on the leading wheel, first hitting
  the rail at t = 50 ms, nonlinear one-sided Hertz contact, N = 40 sleepers, 40 rail modes:
  the contact-force history, the time the force stays exactly zero (separation), the impact peak
  against the static load, and the dominant period of the force oscillation after impact (the
  spectral peak of F - P0 over the 40 ms after the peak; paper: about 10 ms).
* ``sleepers``: the same flat with N sleepers (rail (N + 1) a long, N modes): peak force,
  separation time, period, static rail deflection under the wheel.
* ``active``: the PID secondary actuators (integral states as half DOF), gains (Kp, Ki, Kd),
  shared by both actuators as the paper's three GA variables, tuned by scipy's
  differential_evolution on the RMS car-body acceleration over an FRA class-4 random
  irregularity at the lowest speed; then the reduction 1 - rms(active)/rms(passive) at every
  speed.  The model is the moving-irregularity variant (contacts fixed on the rail, bilateral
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
from lagrange_gen.evaluators.compiled import CompiledEvaluator
from lagrange_gen.linear import state_space
from lagrange_gen.runtime import static_equilibrium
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


def dominant_period(t: np.ndarray, f: np.ndarray) -> float:
    """Period (s) of the largest spectral peak of ``f - mean`` (Hann window, zero padded x8)."""
    x = (f - f.mean()) * np.hanning(f.size)
    n = 8 * f.size
    spec = np.abs(np.fft.rfft(x, n))
    freq = np.fft.rfftfreq(n, t[1] - t[0])
    spec[freq < 20.0] = 0.0                       # body and bogie motions are not the impact ringing
    return 1.0 / freq[int(np.argmax(spec))]


def flat_run(n_sleepers: int = 40, speed: float = 20.0, t_end: float = 0.15, fs: float = 50_000.0) -> dict:
    """The wheel-flat run (see the module docstring); returns the figures and the force history."""
    model, system = system_for(n_sleepers=n_sleepers)
    t = np.arange(0.0, t_end + 0.5 / fs, 1.0 / fs)
    for c in model.contacts:
        c.check_run(t[-1], {"V": speed})
    r1 = wheel_flat(t, speed, VT.R_WHEEL, FLAT_LENGTH, t_first=T_FIRST, repeat=False)
    zero = np.zeros_like(t)
    y0 = at_rest(system, {"V": speed})
    t0 = time.perf_counter()
    res = lg.simulate(system, t, inputs={"r1": r1, "r2": zero, "r3": zero, "r4": zero}, params={"V": speed},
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


class ActiveStudy:
    """The moving-irregularity model with the PID actuators, its equilibrium and its runs."""

    def __init__(self, t_end: float = 3.0, dt: float = 4e-3, t_settle: float = 1.0) -> None:
        self.model, self.system = system_for(**ACTIVE_KW)
        self.t = np.arange(0.0, t_end + 0.5 * dt, dt)
        self.mask = self.t >= t_settle
        qe = equilibrium(self.system)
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
        with ``A``, ``B0``, ``B1`` from the compiled model (:func:`lagrange_gen.linear.state_space`)
        and the response by ``scipy.signal.lsim`` (exact for inputs linear between samples, as
        ``lg.simulate(..., method="exact", intersample="foh")``, without its per-run setup).
        """
        from scipy.signal import lsim

        if speed not in self._inputs:
            w = irregularity_inputs(self.t, speed)
            W = np.column_stack([w[n] for n in self.ev.inputs])
            self._inputs[speed] = np.hstack([W, np.gradient(W, self.t, axis=0)])
        p = self.system.param_vector(dict(self.zref, Kp=gains[0], Ki=gains[1], Kd=gains[2]))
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


def cmd_active(args) -> dict:
    from scipy.optimize import differential_evolution

    st = ActiveStudy(t_end=args.t_end, dt=args.dt)
    v0 = args.speeds[0]
    passive0 = st.rms(st.run(v0))
    t0 = time.perf_counter()
    opt = differential_evolution(st.cost, GAIN_BOUNDS, args=(v0, passive0), maxiter=args.maxiter, popsize=args.popsize,
                                 seed=0, tol=1e-3, polish=False)
    tune_s = time.perf_counter() - t0
    gains = [float(g) for g in opt.x]
    rows = {}
    for v in args.speeds:
        rp, ra = st.run(v), st.run(v, gains)
        ap, aa = st.rms(rp), st.rms(ra)
        rows[f"{v:g}"] = {"rms_acc_passive": ap, "rms_acc_active": aa, "reduction_pct": 100 * (1 - aa / ap),
                          "rms_pitch_acc_passive": st.rms(rp, "acc_body_pitch"),
                          "rms_pitch_acc_active": st.rms(ra, "acc_body_pitch"),
                          "rms_u1_kN": st.rms(ra, "u1") / 1e3}
    out = {"n_coordinates": st.system.n, "half_dof": list(st.system.half_dof),
           "tuned_at_m_s": v0, "gains": {"Kp": gains[0], "Ki": gains[1], "Kd": gains[2]},
           "cost": float(opt.fun), "evaluations": int(opt.nfev), "tuning_wall_s": tune_s, "by_speed": rows}
    if args.figures:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(5.5, 3.2))
        vs = [float(k) for k in rows]
        ax.plot(vs, [rows[k]["reduction_pct"] for k in rows], "o-", label="body vertical")
        ax.plot(vs, [100 * (1 - rows[k]["rms_pitch_acc_active"] / rows[k]["rms_pitch_acc_passive"]) for k in rows],
                "s--", label="body pitch")
        ax.axhline(60, color="grey", lw=0.8, ls=":")
        ax.set_xlabel("speed (m/s)")
        ax.set_ylabel("RMS acceleration reduction (%)")
        ax.set_title(f"Seed 002: PID secondary actuators tuned at {v0:g} m/s", fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        path = Path(args.figures) / "vt_active_reduction.png"
        fig.savefig(path, dpi=90)
        out["figure"] = str(path)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", choices=["flat", "sleepers", "active", "all"])
    ap.add_argument("--speeds", type=float, nargs="+", default=None)
    ap.add_argument("--speed", type=float, default=20.0, help="speed of the sleeper study (m/s)")
    ap.add_argument("--counts", type=int, nargs="+", default=[20, 30, 40])
    ap.add_argument("--maxiter", type=int, default=4, help="differential_evolution generations")
    ap.add_argument("--popsize", type=int, default=4, help="differential_evolution population per gain")
    ap.add_argument("--t-end", type=float, default=3.0, help="length of each active-suspension run (s)")
    ap.add_argument("--dt", type=float, default=4e-3, help="output step of the active-suspension runs (s)")
    ap.add_argument("--figures", default=str(FIG), help="folder of the PNGs ('' for none)")
    a = ap.parse_args(argv)
    out = {}
    if a.study in ("flat", "all"):
        ns = argparse.Namespace(**{**vars(a), "speeds": a.speeds or [10.0, 20.0, 30.0]})
        out["flat"] = cmd_flat(ns)
    if a.study in ("sleepers", "all"):
        out["sleepers"] = cmd_sleepers(a)
    if a.study in ("active", "all"):
        ns = argparse.Namespace(**{**vars(a), "speeds": a.speeds or [10.0, 15.0, 20.0, 30.0, 40.0]})
        out["active"] = cmd_active(ns)
    print(json.dumps(out, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
