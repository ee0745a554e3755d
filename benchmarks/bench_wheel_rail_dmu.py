"""DMU trailer car on S1002/UIC60 contact tables against its conicity law (issue 29, item 4); JSON out.

For ``examples/dmu_trailer.py`` (conicity lam = 0.15, the default) and
``examples/dmu_trailer_profiles.py`` (the tables, Polach at the normal load): build and the linear
critical speed (``lg.critical_speed`` on V about the static equilibrium, compiled evaluator, as
``examples/dmu_trailer_run.py`` does) and, with ``--run T``, a ``T`` s run at ``--speed`` km/h over
the German low-disturbance track (``dmu_trailer_run.track_inputs``, seed 1) from the static
equilibrium (DOPRI5, rtol 1e-5, atol 1e-8): CPU time, the integrator's counts, the largest Y/Q of
the leading wheelset, or the run's one-line error.  ``--transfer W`` / ``--not-located`` give the
table variant a load-transfer band / unlocated jumps (the model's ``TRANSFER``, ``LOCATED``).
Run: ``python benchmarks/bench_wheel_rail_dmu.py [--no-linear] [--run T] [--speed KMH] [--transfer W]
[--not-located] [--only conicity|profiles ...] [--out FILE]``.
"""
from __future__ import annotations

import argparse
import runpy
import sys
import time
from pathlib import Path

import numpy as np

import lagrange_gen as lg
from lagrange_gen.runtime.evaluators.compiled import CompiledEvaluator
from lagrange_gen.runtime.linear import static_equilibrium
from _report import emit  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "examples"))
MODEL = HERE.parent / "examples" / "dmu_trailer.py"
#: the variants: globals of examples/dmu_trailer.py (``profiles`` is examples/dmu_trailer_profiles.py)
MODELS = {"conicity": {}, "profiles": {"WHEEL_RAIL": "profiles"}}


def short_run(system, duration: float, speed_kmh: float) -> dict:
    """``duration`` s at ``speed_kmh`` over the random track from the static equilibrium (or the error)."""
    import dmu_trailer_run as dr

    ev = CompiledEvaluator(system)
    p = {"V": speed_kmh / 3.6}
    y0 = np.zeros(system.nx)
    y0[:system.n] = static_equilibrium(ev, ev.param_vector(p))
    t = np.arange(0.0, duration + 5e-4, 1e-3)
    inputs = dr.track_inputs(t, speed_kmh / 3.6, seed=1)
    out: dict = {"duration_s": duration, "speed_kmh": speed_kmh}
    t0 = time.process_time()
    try:
        r = lg.simulate(system, t, inputs=inputs, params=p, y0=y0, rtol=1e-5, atol=1e-8)
    except lg.SimulationError as exc:
        out.update(cpu_s=round(time.process_time() - t0, 2), error=str(exc))
        return out
    out["cpu_s"] = round(time.process_time() - t0, 2)
    out.update({k: int(r.stats.get(k, 0)) for k in ("nsteps", "nrejected", "nfev", "nevents")})
    yq = [np.nanmax(np.abs(v)) for k, v in r.outputs.items() if k.startswith("YQ")]
    if yq:
        out["max_YQ_leading"] = round(float(max(yq)), 4)
    out["rms_acc_c_y"] = round(float(np.std(r.outputs["acc_c_y"][t >= min(1.0, duration / 2)])), 5)
    return out


def one(init: dict, linear: bool = True, run: float = 0.0, speed: float = 100.0) -> dict:
    """Derive and build examples/dmu_trailer.py with the globals ``init``; its linear critical speed; a short run."""
    t0 = time.perf_counter()
    ns = runpy.run_path(str(MODEL), init_globals=dict(init))
    eom = lg.derive(ns["model"])
    system = lg.build(eom)
    out = {"globals": dict(init), "build_s": round(time.perf_counter() - t0, 1), "relations": len(eom.events)}
    if linear:
        info: dict = {}
        t0 = time.perf_counter()
        cs = lg.critical_speed(eom, "V", (36.0 / 3.6, 540.0 / 3.6), n_grid=15,
                               evaluator=CompiledEvaluator(system), info=info)
        out["linear_s"] = round(time.perf_counter() - t0, 1)
        if cs is None:
            out.update(linear_critical_kmh=None, reason=info.get("reason"))
        else:
            top = sorted(cs.mode.energy.items(), key=lambda kv: -kv[1])[:3]
            out.update(linear_critical_kmh=round(cs.speed * 3.6, 1), frequency_hz=round(cs.frequency, 3),
                       main=[(k, round(float(v), 3)) for k, v in top])
    if run > 0:
        out["run"] = short_run(system, run, speed)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-linear", action="store_true")
    ap.add_argument("--run", type=float, default=0.0, help="seconds of a run over track (0: none)")
    ap.add_argument("--speed", type=float, default=100.0, help="km/h of that run")
    ap.add_argument("--transfer", type=float, default=None, help="the table variant's TRANSFER (m)")
    ap.add_argument("--not-located", action="store_true", help="the table variant's LOCATED = False")
    ap.add_argument("--only", nargs="*", choices=list(MODELS), default=None)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    if args.run < 0 or args.speed <= 0:
        ap.error(f"--run must be >= 0 s and --speed > 0 km/h, got {args.run} and {args.speed}")
    init = {}
    if args.transfer is not None:
        init["TRANSFER"] = args.transfer
    if args.not_located:
        init["LOCATED"] = False
    res = {k: one({**g, **(init if k == "profiles" else {})}, not args.no_linear, args.run, args.speed)
           for k, g in MODELS.items() if args.only is None or k in args.only}
    emit(res, args.out, indent=2)
    return 0

if __name__ == "__main__":
    raise SystemExit(main())
