"""Checks of the full seed-000 model (``examples/dmu_trailer.py``): preload, air-spring dynamic stiffness, modes, APU line, 10 s runs.

Run ``python examples/dmu_trailer_run.py`` (add ``--quick`` to skip the integrator comparison)
to print the check figures of ``docs/studies/dmu_trailer.md``; ``--json`` prints them as JSON.
``--quick`` runs only dopri5 (rosenbrock takes ~100 times longer on this 116-state model: its
Jacobian costs more than the explicit steps it saves).

Functions (used by ``tests/seeds/test_dmu_full.py`` and ``benchmarks/bench_vehicles.py``):

* :func:`namespace`, :func:`eom` -- the model file's namespace and its equations (once per process);
* :func:`build` -- the compiled system (cached by the project's build cache);
* :func:`equilibrium` -- the static equilibrium and the air-spring forces in it;
* :func:`air_spring_dynamic_stiffness` -- ``|F_1|/A`` and the loss angle of one Berg air spring
  on a displacement rig at +-1 mm (Figs. 14-15);
* :func:`body_modes` -- the oscillatory modes about the static equilibrium (``lg.modes``);
* :func:`critical_speed` -- the linear critical speed (``lg.critical_speed``);
* :func:`lateral_load_equilibrium` -- the equilibrium under a steady lateral load (buffers);
* :func:`linear_response` -- RMS accelerations from ``response_psd`` of the linearisation;
* :func:`track_inputs` -- random vertical and alignment irregularities under the eight wheels
  with their per-axle delays (:func:`lagrange_gen.track.vehicle_inputs`);
* :func:`run_10s` -- a 10 s nonlinear run: build time, wall time, real-time factor, APU line.
"""
from __future__ import annotations

import argparse
import json
import math
import runpy
import sys
import time
from functools import lru_cache
from pathlib import Path

import numpy as np
import sympy as sp
from scipy import signal
from scipy.optimize import brentq

import lagrange_gen as lg
from lagrange_gen import components
from lagrange_gen.runtime.evaluators.compiled import CompiledEvaluator
from lagrange_gen.runtime.linear import static_equilibrium
from lagrange_gen.track import vehicle_inputs

HERE = Path(__file__).resolve().parent
MODEL_FILE = HERE / "dmu_trailer.py"
WHEEL_POSITIONS = (0.0, 2.5, 19.0, 21.5)   # behind wheelset 1 (m): 2 lw, 2 lc, 2 lc + 2 lw
M_C = 33142.0                              # car-body mass (kg), Table 1


@lru_cache(maxsize=None)
def namespace() -> dict:
    """The module namespace of ``examples/dmu_trailer.py`` (run once per process)."""
    return runpy.run_path(str(MODEL_FILE))


@lru_cache(maxsize=None)
def eom():
    """The derived equations of the model (once per process)."""
    return lg.derive(namespace()["model"])


_BUILD_SECONDS: dict = {}


@lru_cache(maxsize=None)
def build() -> lg.System:
    """Derive and compile ``examples/dmu_trailer.py`` (once per process; the build cache is reused)."""
    t0 = time.perf_counter()
    system = lg.build(eom())
    _BUILD_SECONDS["build"] = time.perf_counter() - t0
    return system


def equilibrium(system: lg.System | None = None, params=None) -> dict:
    """Static equilibrium (Newton on the compiled right-hand side) and the air-spring forces there.

    Returns ``q`` (array), ``coords`` (names), ``air_spring_force`` (N, each of the four: the
    force ``(p0 - pa) Ae + Kez z + Kvz (z - ws) + k_h (z - x2)`` at the equilibrium),
    ``quarter_weight`` (``mc g / 4``, N) and ``preload`` (N).
    """
    system = system or build()
    ev = CompiledEvaluator(system)
    p = ev.param_vector(params)
    q = static_equilibrium(ev, p)
    x = np.zeros(system.nx)
    x[:system.n] = q
    w = np.zeros(len(system.inputs))
    y = np.asarray(ev.output_values(0.0, x, p, w, w, w), dtype=float)
    names = list(system.coordinates)
    forces = {nm: float(y[list(system.outputs).index(f"f_{nm}")]) for nm in ("as1L", "as1R", "as2L", "as2R")}
    a = components.BergAirSpring.seed000()
    pv = dict(zip(system.params, p))
    return {"q": q, "coords": names, "air_spring_force": forces,
            "quarter_weight": pv["mc"] * pv["g"] / 4.0, "preload": a.preload}


def lateral_load_equilibrium(ay: float = 1.0, system: lg.System | None = None) -> dict:
    """Static equilibrium under the steady lateral load ``mc ay`` on the car body (parameter ``ay_c``).

    Returns per bogie the buffer deflection ``d_buf`` (m) and force (N), the lateral air-spring
    forces (N, both springs), their shear ``w`` (m), and ``load_per_bogie`` = ``mc ay / 2``.  At rest
    the Berg volume branch and the Haupt-Sedlan node are relaxed, so each spring carries ``Kew w``;
    the buffer engages beyond its 17 mm gap.
    """
    system = system or build()
    ev = CompiledEvaluator(system)
    p = ev.param_vector({"ay_c": ay})
    q = static_equilibrium(ev, p)
    x = np.zeros(system.nx)
    x[:system.n] = q
    w = np.zeros(len(system.inputs))
    fe = dict(zip(system.elements, np.asarray(ev.element_forces(0.0, x, p, w, w, w), dtype=float)))
    coords = dict(zip(system.coordinates, q))
    out = {"ay": ay, "load_per_bogie": M_C * ay / 2, "y_c": coords["y_c"], "bogies": {}}
    buffer = components.PolynomialBuffer(**components.polynomial_buffer.EQ8_LATERAL_BUFFER, two_sided=True,
                                         stop=40.0, stop_stiffness=5.0)
    for i in (1, 2):
        f_buf = fe[f"buf{i}"]
        shear = {s: sum(fe[f"asy{i}{s}_{part}"] for part in ("Kew", "Kvw", "hs_spring")) for s in "LR"}
        w_s = {s: fe[f"asy{i}{s}_Kew"] / float(components.BergShearAirSpring.seed000().Kew) for s in "LR"}
        # invert the buffer law for its deflection (monotone beyond the gap)
        d = brentq(lambda y: float(buffer.evaluate(y, 0.0)) - f_buf, 0.017, 0.0399) if f_buf > 100.0 else None
        out["bogies"][i] = {"buffer_force": f_buf, "d_buf": d, "air_spring_shear_force": shear, "w": w_s,
                            "secondary_lateral_sum": f_buf + sum(shear.values()) + fe[f"ld{i}L"] + fe[f"ld{i}R"]}
    return out


def _rig(kind: str):
    """A displacement rig ``w = Amp sin(om t)`` on one air spring (vertical or shear), compiled."""
    m = lg.Model(f"dmu_{kind}_rig")
    amp, om = m.parameters(Amp=1e-3, om=2 * np.pi)
    spring = components.BergAirSpring.seed000() if kind == "berg" else components.BergShearAirSpring.seed000()
    m.output("F", spring.attach(m, "as", deflection=amp * sp.sin(om * m.t)))
    return lg.build(lg.derive(m)), spring


def _first_harmonic(system, f: float, amplitude: float, periods: int, offset: float) -> tuple[float, float, float]:
    """``(|F_1| / A, loss angle in deg, energy dissipated per cycle in J)`` over the last 4 periods."""
    w = 2 * np.pi * f
    t = np.linspace(0.0, periods / f, periods * 200 + 1)
    r = lg.simulate(system, t, params={"om": w, "Amp": amplitude}, rtol=1e-9, atol=1e-12)
    sel = t >= (periods - 4) / f
    tt, F = t[sel], r.outputs["F"][sel] - offset
    span = tt[-1] - tt[0]
    fc = 2 / span * np.trapezoid(F * np.cos(w * tt), tt)
    fs = 2 / span * np.trapezoid(F * np.sin(w * tt), tt)
    return float(np.hypot(fc, fs) / amplitude), float(np.degrees(np.arctan2(fc, fs))), float(np.pi * fc * amplitude)


def lateral_loop(amplitudes=(0.002, 0.005, 0.01, 0.02), f: float = 1.0, periods: int = 8) -> dict:
    """The lateral air spring (eqs. 4-5, Fig. 16 values) on a rig at ``f`` Hz: ``K = |F_1|/A``,
    loss angle and energy per cycle at each amplitude (Fig. 16 shows its hysteresis loop)."""
    system, spring = _rig("shear")
    rows = [_first_harmonic(system, f, a, periods, 0.0) for a in amplitudes]
    return {"f_hz": f, "amplitude_m": list(amplitudes), "K_N_per_m": [r[0] for r in rows],
            "loss_deg": [r[1] for r in rows], "energy_J": [r[2] for r in rows],
            "K_static": float(spring.Kew + spring.k_h), "K_locked": float(spring.Kew + spring.Kvw + spring.k_h)}


def air_spring_dynamic_stiffness(freqs=(0.5, 3.0, 5.0, 6.0, 6.7, 7.0, 7.25, 7.5, 8.0, 9.0, 10.0, 15.0),
                                 amplitude: float = 1e-3, periods: int = 14) -> dict:
    """Dynamic stiffness ``|F_1| / A`` (N/m) and loss angle (deg) of one air spring at ``amplitude``.

    A displacement rig ``z = A sin(2 pi f t)`` drives ``BergAirSpring.seed000()`` (compiled);
    the first harmonic of ``F - F0`` over the last 4 of ``periods`` periods gives
    ``K = |F_1| / A`` and the loss angle ``atan2(F_cos, F_sin)`` (Figs. 14-15 of the paper).
    """
    system, spring = _rig("berg")
    K, loss = [], []
    for f in freqs:
        k, d, _ = _first_harmonic(system, f, amplitude, periods, float(spring.preload))
        K.append(k)
        loss.append(d)
    k = np.array(K)
    return {"f_hz": list(freqs), "K_N_per_m": K, "loss_deg": loss, "f_peak_hz": float(freqs[int(np.argmax(k))]),
            "K_peak_N_per_m": float(k.max()), "air_mass_resonance_hz": spring.resonance_hz()}


def body_modes(system: lg.System | None = None, params=None, f_max: float = 12.0) -> list[dict]:
    """Oscillatory modes (0 < damping ratio < 1) below ``f_max`` about the static equilibrium.

    Each: ``f_hz`` (natural frequency), ``f_damped_hz``, ``zeta`` and ``main`` (the three
    coordinates with the largest shares of the modal kinetic energy).
    """
    system = system or build()
    ms = lg.modes(eom(), params=params, evaluator=CompiledEvaluator(system))
    out = []
    for m in ms:
        if 0.0 < m.damping_ratio < 0.999 and m.natural_frequency <= f_max:
            top = sorted(m.energy.items(), key=lambda kv: -kv[1])[:3]
            out.append({"f_hz": m.natural_frequency, "f_damped_hz": m.frequency, "zeta": m.damping_ratio,
                        "main": [(k, round(float(v), 3)) for k, v in top]})
    return out


def critical_speed(bounds_kmh=(36.0, 540.0), system: lg.System | None = None) -> dict:
    """The linear critical speed (``lg.critical_speed`` on ``V`` about the static equilibrium)."""
    system = system or build()
    info: dict = {}
    cs = lg.critical_speed(eom(), "V", (bounds_kmh[0] / 3.6, bounds_kmh[1] / 3.6), n_grid=15,
                           evaluator=CompiledEvaluator(system), info=info)
    if cs is None:
        return {"speed_kmh": None, "reason": info.get("reason")}
    top = sorted(cs.mode.energy.items(), key=lambda kv: -kv[1])[:4]
    return {"speed_kmh": cs.speed * 3.6, "frequency_hz": cs.frequency,
            "main": [(k, round(float(v), 3)) for k, v in top]}


def track_inputs(t: np.ndarray, speed_ms: float, seed: int = 1, spectrum: str = "german-low",
                 ramp_length: float = 20.0) -> dict:
    """Random rail-top elevation and alignment under the 8 wheels (delays ``xi_j / V``), model input names.

    The profiles of :func:`lagrange_gen.track.vehicle_inputs` are faded in over the first
    ``ramp_length`` metres of track, ``(1 - cos(pi s / L)) / 2`` at track position ``s = V t - xi_j``
    of wheelset j (0 before it), so that a run started at the static equilibrium with zero
    inputs does not begin with a step of a few millimetres under every wheel.
    """
    raw = vehicle_inputs(t, speed_ms, WHEEL_POSITIONS, "eta_{d}_{wheel1}_{s}", positive_down=False,
                         vertical_psd=f"{spectrum}:vertical", alignment_psd=f"{spectrum}:alignment", seed=seed)
    out = {}
    for name, v in raw.items():
        s_pos = speed_ms * np.asarray(t) - WHEEL_POSITIONS[int(name.split("_")[2]) - 1]
        ramp = 0.5 * (1.0 - np.cos(np.pi * np.clip(s_pos / ramp_length, 0.0, 1.0))) if ramp_length > 0 else 1.0
        out[name] = v * ramp
    return out


def linear_response(speed_kmh: float = 100.0, outputs=("acc_c_z", "acc_c_y", "acc_b1_z"),
                    spectrum: str = "german-low", system: lg.System | None = None) -> dict:
    """RMS of ``outputs`` from the linearisation about the static equilibrium under the track
    spectra (:func:`lagrange_gen.analysis.response_psd`, the same profiles and wheel delays as
    :func:`track_inputs`; 800 frequencies 0.05-30 Hz: the spectra end at 28 Hz), to set beside
    the nonlinear runs (:func:`run_10s` with ``me_apu = 0``).  Under a loaded machine set
    ``OPENBLAS_NUM_THREADS=1``: the batched solves are otherwise many times slower."""
    from lagrange_gen.analysis import response_psd, vehicle_excitations

    system = system or build()
    exc = vehicle_excitations(WHEEL_POSITIONS, "eta_{d}_{wheel1}_{s}", vertical_psd=f"{spectrum}:vertical",
                              alignment_psd=f"{spectrum}:alignment", inputs=system.inputs)
    res = response_psd(eom(), list(outputs), exc, speed_kmh / 3.6, f=np.geomspace(0.05, 30.0, 800),
                       params={"V": speed_kmh / 3.6}, evaluator=CompiledEvaluator(system))
    return {"speed_kmh": speed_kmh, "rms": {k: float(v) for k, v in res.rms().items()}, "psd": res}


def line_psd(t: np.ndarray, a: np.ndarray, f0: float = 50.0, nperseg: int = 2048) -> dict:
    """Welch PSD of ``a``: the ratio of its value at ``f0`` to the median over ``2 < |f - f0| < 10`` Hz,
    and the amplitude of the line, ``sqrt(2 P)`` with ``P`` the power within ``f0 +- 2`` Hz above that floor."""
    fs = 1.0 / float(np.median(np.diff(t)))
    f, S = signal.welch(a - a.mean(), fs=fs, nperseg=min(nperseg, a.size))
    k = int(np.argmin(abs(f - f0)))
    near = (abs(f - f0) < 10.0) & (abs(f - f0) > 2.0)
    band = abs(f - f0) <= 2.0
    power = float(np.trapezoid(S[band], f[band]) - np.median(S[near]) * (f[band][-1] - f[band][0]))
    return {"f": f, "S": S, "f_line_hz": float(f[k]), "S_line": float(S[k]),
            "line_to_floor": float(S[k] / np.median(S[near])), "line_amplitude": math.sqrt(max(power, 0.0) * 2.0)}


def _max_force(r, prefixes) -> float:
    """Largest |element force| among the elements ``<prefix><digit>...`` (e.g. ``sd1L``)."""
    vals = [np.max(np.abs(v)) for k, v in r.forces.items() if k.startswith(prefixes) and k[2:3].isdigit()]
    return float(max(vals)) if vals else float("nan")


def apu_force(params=None) -> float:
    """APU force amplitude ``F0 = m e (2 pi f)^2`` (N) at the model's defaults and ``params``."""
    d = {"me_apu": 0.02, "f_apu": 50.0, **dict(params or {})}
    return d["me_apu"] * (2 * math.pi * d["f_apu"]) ** 2


def run_10s(speed_kmh: float = 100.0, method: str = "dopri5", duration: float = 10.0, seed: int = 1,
            dt_out: float = 1e-3, rtol: float = 1e-5, atol: float = 1e-8, params=None,
            spectrum: str = "german-low") -> dict:
    """A nonlinear run over a random track (``spectrum``: German low-disturbance by default), from the static equilibrium.

    Returns ``build_s`` (derive + compile, or the load from the build cache, the first time
    :func:`build` ran in this process), ``wall_s``,
    ``real_time_factor`` (wall / simulated time), ``method``, ``stats``, the RMS car-body
    accelerations and the APU line (``apu_line_to_floor``: PSD of the car-body vertical
    acceleration at 50 Hz over its median within 40-60 Hz; statistics after the first 2 s, or
    the first half of shorter runs, when the track is faded in), ``apu_line_amplitude`` (the 50 Hz
    amplitude of that acceleration, m/s^2) against ``apu_force_over_mc`` (``F0 / mc``: the car
    body, far above its suspension modes, responds as a free mass) and ``result`` (the Result).
    """
    system = build()
    build_s = _BUILD_SECONDS["build"]
    p = dict(params or {})
    p["V"] = speed_kmh / 3.6
    eq = equilibrium(system, p)
    y0 = np.zeros(system.nx)
    y0[:system.n] = eq["q"]
    t = np.arange(0.0, duration + dt_out / 2, dt_out)
    inputs = track_inputs(t, speed_kmh / 3.6, seed=seed, spectrum=spectrum)
    t1 = time.perf_counter()
    r = lg.simulate(system, t, inputs=inputs, params=p, y0=y0, method=method, rtol=rtol, atol=atol)
    wall = time.perf_counter() - t1
    skip = t >= min(2.0, duration / 2)
    az, ay = r.outputs["acc_c_z"][skip], r.outputs["acc_c_y"][skip]
    line = line_psd(t[skip], az)
    return {"model": "dmu_trailer", "speed_kmh": speed_kmh, "method": method, "duration_s": duration,
            "spectrum": spectrum,
            "build_s": build_s, "wall_s": wall, "real_time_factor": wall / duration,
            "n_states": system.nx, "stats": {k: v for k, v in r.stats.items()},
            "rms_acc_c_z": float(np.std(az)), "rms_acc_c_y": float(np.std(ay)),
            "rms_acc_b1_z": float(np.std(r.outputs["acc_b1_z"][skip])),
            "max_buffer_force_N": float(np.max(np.abs(np.r_[r.outputs["f_buf1"], r.outputs["f_buf2"]]))),
            "max_secondary_damper_force_N": _max_force(r, ("sd", "ld")),
            "max_primary_damper_force_N": _max_force(r, ("pd",)),
            "apu_line_hz": line["f_line_hz"], "apu_line_to_floor": line["line_to_floor"],
            "apu_line_amplitude": line["line_amplitude"], "apu_force_over_mc": apu_force(p) / M_C, "result": r}


def report(compare: bool = True) -> dict:
    """All check figures (see ``docs/studies/dmu_trailer.md``)."""
    system = build()
    out: dict = {"build_s": _BUILD_SECONDS.get("build"), "n_coordinates": system.n, "n_half_dof": system.nh,
                 "n_states": system.nx}
    eq = equilibrium(system)
    f = eq["air_spring_force"]
    out["preload"] = {"quarter_body_weight_N": eq["quarter_weight"], "preload_N": eq["preload"],
                      "air_spring_force_N": f, "preload_rel_diff": (eq["quarter_weight"] - eq["preload"])
                      / eq["quarter_weight"]}
    out["air_spring"] = air_spring_dynamic_stiffness()
    out["lateral_air_spring"] = lateral_loop()
    out["modes"] = body_modes(system)
    out["lateral_load"] = lateral_load_equilibrium(1.0, system)
    out["critical_speed"] = critical_speed(system=system)
    runs = []
    cases = [dict(method="dopri5"), dict(method="dopri5", speed_kmh=160.0),
             dict(method="dopri5", speed_kmh=160.0, spectrum="german-high")]
    if compare:
        cases.insert(1, dict(method="rosenbrock"))
    for case in cases:
        r = run_10s(**case)
        r.pop("result")
        runs.append(r)
    out["runs"] = runs
    lin = linear_response(100.0, system=system)
    lin.pop("psd")
    nonlin = []
    for seed in (1, 2, 3):
        r = run_10s(params={"me_apu": 0.0}, seed=seed)
        nonlin.append({k: r[k] for k in ("rms_acc_c_z", "rms_acc_c_y", "rms_acc_b1_z")})
    out["linear_vs_nonlinear"] = {"linear": lin["rms"], "nonlinear_seeds_1_3": nonlin}
    return out


def figures(outdir: Path | str = HERE.parent / "docs" / "figures") -> list[Path]:
    """Write ``dmu_air_spring.png`` (Figs. 14-15: K and loss angle at +-1 mm against f) and
    ``dmu_psd.png`` (car-body floor acceleration PSDs over the random track at 100 km/h, with the
    50 Hz APU line) to ``outdir``; return the paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    a = air_spring_dynamic_stiffness(freqs=tuple(np.round(np.arange(0.5, 16.01, 0.5), 2)))
    fig, ax = plt.subplots(2, 1, figsize=(5.5, 4.8), sharex=True)
    ax[0].plot(a["f_hz"], np.array(a["K_N_per_m"]) / 1e3, "o-", ms=3)
    ax[0].axvline(a["air_mass_resonance_hz"], ls=":", c="k", lw=0.8)
    ax[0].set_ylabel("K (kN/m)")
    ax[0].set_title("Berg air spring, +-1 mm (seed 000 Figs. 14-15 values)", fontsize=9)
    ax[1].plot(a["f_hz"], a["loss_deg"], "o-", ms=3)
    ax[1].set_ylabel("loss angle (deg)")
    ax[1].set_xlabel("f (Hz)")
    for x in ax:
        x.grid(alpha=0.3)
    fig.tight_layout()
    paths = [outdir / "dmu_air_spring.png"]
    fig.savefig(paths[0], dpi=90)
    plt.close(fig)
    r = run_10s()
    res = r["result"]
    skip = res.t >= 2.0
    fig, ax = plt.subplots(figsize=(5.5, 3.4))
    for name, label in (("acc_c_z", "car body vertical"), ("acc_c_y", "car body lateral"),
                        ("acc_b1_z", "bogie 1 vertical")):
        lp = line_psd(res.t[skip], res.outputs[name][skip])
        ax.semilogy(lp["f"], lp["S"], lw=0.9, label=label)
    ax.set_xlim(0, 80)
    ax.set_ylim(1e-9, None)
    ax.set_xlabel("f (Hz)")
    ax.set_ylabel("PSD ((m/s^2)^2/Hz)")
    ax.set_title("10 s at 100 km/h, German low spectra; 50 Hz: the APU", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(outdir / "dmu_psd.png")
    fig.savefig(paths[1], dpi=90)
    plt.close(fig)
    return paths


def _print(rep: dict) -> None:
    p = rep["preload"]
    print(f"model dmu_trailer: {rep['n_coordinates']} coordinates ({rep['n_half_dof']} half DOF), "
          f"{rep['n_states']} states; build {rep['build_s']:.1f} s")
    print(f"static air-spring force {min(p['air_spring_force_N'].values()) / 1e3:.3f} kN = mc g/4 "
          f"{p['quarter_body_weight_N'] / 1e3:.3f} kN; preload (p0-pa)Ae {p['preload_N'] / 1e3:.3f} kN "
          f"({100 * p['preload_rel_diff']:.3f} % less)")
    a = rep["air_spring"]
    print(f"air spring at +-1 mm: peak {a['K_peak_N_per_m'] / 1e3:.0f} kN/m at {a['f_peak_hz']} Hz "
          f"(air-mass resonance {a['air_mass_resonance_hz']:.2f} Hz)")
    print("  f (Hz)    " + " ".join(f"{f:6.2f}" for f in a["f_hz"]))
    print("  K (kN/m)  " + " ".join(f"{k / 1e3:6.0f}" for k in a["K_N_per_m"]))
    print("  loss (deg)" + " ".join(f"{x:6.1f}" for x in a["loss_deg"]))
    b = rep["lateral_air_spring"]
    print(f"lateral air spring at {b['f_hz']} Hz (static Kew + k_h = {b['K_static'] / 1e3:.0f} kN/m, "
          f"locked {b['K_locked'] / 1e3:.0f} kN/m):")
    print("  A (mm)    " + " ".join(f"{a * 1e3:6.1f}" for a in b["amplitude_m"]))
    print("  K (kN/m)  " + " ".join(f"{k / 1e3:6.0f}" for k in b["K_N_per_m"]))
    print("  loss (deg)" + " ".join(f"{x:6.1f}" for x in b["loss_deg"]))
    print("  E (J)     " + " ".join(f"{x:6.2f}" for x in b["energy_J"]))
    ll = rep["lateral_load"]
    b1 = ll["bogies"][1]
    print(f"steady lateral load mc*{ll['ay']} m/s^2 on the car body ({ll['load_per_bogie'] / 1e3:.2f} kN per bogie): "
          f"buffer 1 {b1['buffer_force'] / 1e3:.2f} kN at {1e3 * (b1['d_buf'] or 0):.2f} mm, air springs "
          f"{sum(b1['air_spring_shear_force'].values()) / 1e3:.2f} kN (shear {1e3 * b1['w']['L']:.2f} mm)")
    cs = rep["critical_speed"]
    if cs["speed_kmh"] is not None:
        print(f"linear critical speed {cs['speed_kmh']:.0f} km/h at {cs['frequency_hz']:.2f} Hz: {cs['main']}")
    print("modes about the static equilibrium (0 < zeta < 1, f < 12 Hz):")
    for m in rep["modes"]:
        print(f"  {m['f_hz']:7.3f} Hz  zeta {m['zeta']:.3f}  {m['main']}")
    for r in rep["runs"]:
        print(f"10 s at {r['speed_kmh']:.0f} km/h, {r['spectrum']}, {r['method']}: wall {r['wall_s']:.1f} s, real-time factor "
              f"{r['real_time_factor']:.2f}, steps {r['stats'].get('nsteps')}; rms car body z "
              f"{r['rms_acc_c_z']:.3f} y {r['rms_acc_c_y']:.3f} m/s^2; APU line at {r['apu_line_hz']:.1f} Hz, "
              f"{r['apu_line_to_floor']:.3g} x the floor, amplitude {r['apu_line_amplitude']:.4f} m/s^2 "
              f"(F0/mc = {r['apu_force_over_mc']:.4f}); largest damper forces: secondary "
              f"{r['max_secondary_damper_force_N']:.0f} N, primary {r['max_primary_damper_force_N']:.0f} N "
              f"(knees 3069 N, 4080 N); buffers {r['max_buffer_force_N']:.0f} N")


def _print_linear(rep: dict) -> None:
    lv = rep["linear_vs_nonlinear"]
    print("RMS under German low spectra at 100 km/h, APU off: linear (response_psd) "
          + ", ".join(f"{k} {v:.3f}" for k, v in lv["linear"].items()))
    for i, r in enumerate(lv["nonlinear_seeds_1_3"], start=1):
        print(f"  nonlinear 10 s, seed {i}: " + ", ".join(f"{k[4:]} {v:.3f}" for k, v in r.items()))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one integrator only (dopri5)")
    ap.add_argument("--json", action="store_true", help="print JSON")
    ap.add_argument("--figures", action="store_true", help="write docs/figures/dmu_*.png and stop")
    args = ap.parse_args(argv)
    if args.figures:
        for path in figures():
            print(path)
        return 0
    rep = report(compare=not args.quick)
    if args.json:
        print(json.dumps(rep, indent=1, default=float))
    else:
        _print(rep)
        _print_linear(rep)
    return 0


if __name__ == "__main__":
    sys.exit(main())
