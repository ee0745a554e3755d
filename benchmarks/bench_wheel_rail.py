"""Freight car on S1002/UIC60 contact tables against the conicity law (issue 29, items 4 and 7); JSON out.

For the conicity version of ``examples/freight_18_9996.py`` (the default) and its table versions
(``WHEEL_RAIL = "profiles"``, ``examples/freight_18_9996_profiles.py``): the build (seconds and
bytes of emitted C), the linear critical speed (library ``critical_speed`` about the static
equilibrium), the nonlinear (ramp-down) critical speed, the cost of one right-hand-side call from
Python at a displaced state and the CPU time (``time.process_time``; best of ``--repeat`` rounds
that alternate the variants in this process, as the machine's load drifts) and the integrator's counts (steps, rejections, right-hand sides, events) of the README's 10 s run at
100 km/h over track, and the leading wheel's largest Y/Q on that run.

Table versions (``TRANSFER``, ``LOCATED`` of the example): ``profiles`` (the example's default:
a +-5 um load-transfer band at each contact jump, not located), ``profiles_located`` (the same
band, its ends located as events), ``profiles_exact`` (exact jumps, located: the run stops with
an event storm, the rails' sliding mode at two-point contact; its message is recorded) and
``profiles_kalker`` (the default band, Kalker's creep unsaturated: the model before the saturation),
``profiles_unilateral`` (the normal load kept >= 0: lift-off) and ``profiles_incremental`` (the
track-bed element without the static wheel load: the model before session 8).

Run: ``python benchmarks/bench_wheel_rail.py [--no-ramp] [--no-linear] [--repeat N] [--accuracy] [--only NAME ...]
[--speed KMH] [--ramp-start KMH] [--ramp-coordinate Q] [--ramp-kick M] [--ramp-step KMH] [--ramp-segment S]
[--seed N] [--out FILE]``.
The ramp-down starts at 130 km/h for the conicity law and at ``--ramp-start`` (250) km/h for the
tables (above each linear critical speed), from ``--ramp-coordinate`` (q4, the body's lateral)
displaced by ``--ramp-kick`` (5 mm), which it watches; a ramp that fails records its error.
"""
from __future__ import annotations

import argparse
import runpy
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "examples"))

import lagrange_gen as lg  # noqa: E402
import freight_run as fr  # noqa: E402
from _report import emit  # noqa: E402

MODEL = HERE.parent / "examples" / "freight_18_9996.py"
VARIANTS = {"conicity": {},
            "profiles": {"WHEEL_RAIL": "profiles"},
            "profiles_located": {"WHEEL_RAIL": "profiles", "LOCATED": True},
            "profiles_exact": {"WHEEL_RAIL": "profiles", "LOCATED": True, "TRANSFER": 0.0},
            "profiles_kalker": {"WHEEL_RAIL": "profiles", "CREEP": "kalker"},
            "profiles_unilateral": {"WHEEL_RAIL": "profiles", "NORMAL": "unilateral"},
            "profiles_incremental": {"WHEEL_RAIL": "profiles", "NORMAL": "incremental"}}


def rhs_cost(system, n: int = 20000) -> float:
    """Seconds per ``rhs`` call at a state with every coordinate displaced 1 mm / 1 mrad (best of 5)."""
    mod = system.module
    x = np.zeros(mod.NX)
    x[: len(mod.COORDINATES)] = 1e-3
    p = np.array(mod.DEFAULTS)
    w = wd = wdd = np.zeros(mod.NW)
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            mod.rhs(0.0, x, p, w, wd, wdd)
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def c_bytes(system) -> int:
    """Bytes of the module's emitted C (the ``*_body.c`` beside the compiled module)."""
    so = Path(system.module.__file__)
    body = so.with_name(so.name.split(".")[0] + "_body.c")
    return body.stat().st_size if body.is_file() else -1


SPEED = 100.0   # km/h of the 10 s run (--speed)
SEED = 1        # the track's random seed (--seed)


def run10(system, repeat: int = 1) -> tuple[dict, float]:
    """The README's 10 s run at ``SPEED`` (100 km/h) over track: best CPU of ``repeat``, counts, largest Y/Q 111."""
    t = np.arange(0.0, 10.0 + 0.5 * 5e-3, 5e-3)
    inputs = fr.track_inputs(t, SPEED, depth=10e-3, sigma=1e-3, spectrum="paper", seed=SEED, eom=system.eom)
    best, res = np.inf, None
    for _ in range(repeat):
        t0 = time.process_time()
        res = lg.simulate(system, t, inputs=inputs, params=fr.speed_params(SPEED, None), rtol=1e-5, atol=1e-7)
        best = min(best, time.process_time() - t0)
    out = {k: int(res.stats.get(k, 0)) for k in ("nsteps", "nrejected", "nfev", "nevents")}
    if "YQ_111" in res.outputs:
        out["max_YQ_111"] = round(float(np.nanmax(np.abs(res.outputs["YQ_111"]))), 4)
    out["rms_Delta_psi1_mrad"] = round(float(np.std(res.outputs["Delta_psi1"][t >= 1.0]) * 1e3), 5)
    return out, best


def key_rms(system, rtol: float, atol: float) -> dict:
    """RMS (after 1 s) of ``freight_run.KEY_OUTPUTS`` on the 10 s run at ``rtol``, ``atol``."""
    t = np.arange(0.0, 10.0 + 0.5 * 5e-3, 5e-3)
    inputs = fr.track_inputs(t, SPEED, depth=10e-3, sigma=1e-3, spectrum="paper", seed=SEED, eom=system.eom)
    res = lg.simulate(system, t, inputs=inputs, params=fr.speed_params(SPEED, None), rtol=rtol, atol=atol)
    return {k: float(np.std(res.outputs[k][t >= 1.0])) for k in fr.KEY_OUTPUTS}


def one(name: str, linear: bool) -> tuple[dict, object]:
    """Derive and build one variant; its linear critical speed; its 10 s run's counts (or error)."""
    out: dict = {"globals": VARIANTS[name]}
    t0 = time.perf_counter()
    # the smoothed friction law, as measured (the model's default is true friction)
    model = runpy.run_path(str(MODEL), init_globals={"FRICTION": "smooth", **VARIANTS[name]})["model"]
    eom = lg.derive(model)
    out["derive_s"] = round(time.perf_counter() - t0, 2)
    out["relations"] = len(eom.events)
    t0 = time.perf_counter()
    system = lg.build(eom)
    out["build_s"] = round(time.perf_counter() - t0, 2)
    out["c_bytes"] = c_bytes(system)
    if linear:
        t0 = time.perf_counter()
        vc, fc = fr.critical_speed(eom)
        out["linear_critical_kmh"] = round(vc, 2) if np.isfinite(vc) else None
        out["linear_critical_hz"] = round(fc, 3) if np.isfinite(fc) else None
        out["linear_s"] = round(time.perf_counter() - t0, 2)
    try:
        out["run10s"], _ = run10(system)
    except lg.SimulationError as exc:
        out["run10s"] = {"error": str(exc)}
    return out, system


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-ramp", action="store_true")
    ap.add_argument("--no-linear", action="store_true")
    ap.add_argument("--repeat", type=int, default=5, help="alternated timing rounds (best of each)")
    ap.add_argument("--only", nargs="*", choices=list(VARIANTS), default=None)
    ap.add_argument("--accuracy", action="store_true", help="key outputs' RMS against a run at rtol 1e-8")
    ap.add_argument("--speed", type=float, default=100.0, help="km/h of the 10 s run (default 100)")
    ap.add_argument("--ramp-start", type=float, default=250.0, help="km/h where the tables' ramp-down starts (default 250)")
    ap.add_argument("--seed", type=int, default=1, help="random seed of the track (default 1)")
    ap.add_argument("--ramp-coordinate", default="q4",
                    help="the ramp's kicked and watched coordinate (default q4, the body's lateral; q12: the leading bogie's)")
    ap.add_argument("--ramp-kick", type=float, default=5e-3, help="the ramp's start displacement (m, default 5e-3)")
    ap.add_argument("--ramp-step", type=float, default=2.0, help="the ramp's speed step (km/h, default 2)")
    ap.add_argument("--ramp-segment", type=float, default=3.0, help="seconds per ramp step (default 3)")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    if not args.speed > 0:
        ap.error(f"--speed must be > 0 km/h, got {args.speed}")
    global SPEED, SEED
    SPEED, SEED = args.speed, args.seed
    res: dict = {"run_speed_kmh": SPEED, "seed": SEED}
    names = args.only or list(VARIANTS)
    if "conicity" not in names:
        names = ["conicity"] + names
    systems = {}
    for k in names:
        res[k], systems[k] = one(k, not args.no_linear)
    timed = [k for k in names if "error" not in res[k]["run10s"]]
    cpu = {k: np.inf for k in timed}
    rhs = {k: np.inf for k in timed}
    for _ in range(args.repeat):        # alternated A/B rounds in this process: the machine's load drifts
        for k in timed:
            cpu[k] = min(cpu[k], run10(systems[k])[1])
            rhs[k] = min(rhs[k], rhs_cost(systems[k], 5000))
    for k in timed:
        r = res[k]["run10s"]
        r["cpu_s"] = round(cpu[k], 4)
        r["cpu_per_rhs_us"] = round(cpu[k] / r["nfev"] * 1e6, 3)
        res[k]["rhs_us"] = round(rhs[k] * 1e6, 3)
    if args.accuracy:   # key outputs' RMS at the run's rtol against the located band (else each own) at rtol 1e-8
        ref_name = "profiles_located" if "profiles_located" in timed else None
        refs = {}
        for k in timed:
            refs[k] = key_rms(systems[k], 1e-8, 1e-10)
        for k in timed:
            mine, ref = key_rms(systems[k], 1e-5, 1e-7), refs[ref_name if ref_name and k != "conicity" else k]
            res[k]["key_rms_rel_err"] = float("%.3g" % max(abs(mine[n] - ref[n]) / ref[n] for n in ref))
            res[k]["key_rms_reference"] = (ref_name if ref_name and k != "conicity" else k) + " at rtol 1e-8"
    if not args.no_ramp:
        for k in names:                                    # also where the 10 s run failed
            start = 130.0 if k == "conicity" else args.ramp_start   # above the linear critical speed of each
            t0 = time.process_time()
            res[k]["ramp_start_kmh"] = start
            try:
                r = fr.ramp_down(systems[k], start_kmh=start, coordinate=args.ramp_coordinate, kick=args.ramp_kick,
                                 step_kmh=args.ramp_step, segment=args.ramp_segment)
            except lg.SimulationError as exc:
                res[k]["ramp_error"] = str(exc)
            else:
                res[k]["nonlinear_critical_kmh"] = None if r.speed is None else round(r.speed * 3.6, 2)
                res[k]["ramp_reason"] = getattr(r, "reason", None)
                res[k]["ramp"] = {"coordinate": args.ramp_coordinate, "kick_m": args.ramp_kick, "step_kmh": args.ramp_step,
                                  "segment_s": args.ramp_segment,
                                  "speeds_kmh": [round(float(v) * 3.6, 2) for v in r.speeds],
                                  "amplitudes_mm": [round(float(a) * 1e3, 4) for a in r.amplitudes]}
            res[k]["ramp_cpu_s"] = round(time.process_time() - t0, 1)
    c = res["conicity"]
    res["ratios"] = {}
    for k in timed[1:]:
        p = res[k]
        res["ratios"][k] = {"rhs_call": round(p["rhs_us"] / c["rhs_us"], 3),
                            "run10s_cpu": round(p["run10s"]["cpu_s"] / c["run10s"]["cpu_s"], 3),
                            "cpu_per_rhs_in_run": round(p["run10s"]["cpu_per_rhs_us"] / c["run10s"]["cpu_per_rhs_us"], 3)}
    emit(res, args.out, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
