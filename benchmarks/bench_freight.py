"""Freight car benchmark (issue 4, item 8): derivation, build and a 10 s run at 100 km/h.

Prints one JSON document:

* ``derive_s``: ``lg.load_model`` + ``lg.derive`` of examples/freight_18_9996.py (62 declared
  coordinates, 32 constraints -> 22 DOF + 8 half DOF), and ``linearise_s`` (eom.M, C, K);
* ``build_s``: ``lg.build`` into a fresh temporary directory (code generation + C compile;
  ``generate_s`` and ``compile_s`` split it), and ``build_cached_s`` (a second build: cache hit);
* ``run``: wall time of 10 s simulated at 100 km/h over 10 mm joint dips and 1 mm random
  vertical and lateral irregularities (the paper's spectrum), per method and tolerance, with the
  real-time factor (simulated / wall), the step statistics and the accuracy against a tight
  reference (DOPRI5 at rtol 1e-10, atol 1e-12): per key output (the paper's quantities and two
  body accelerations) the relative RMS error ``rms(y - y_ref) / rms(y_ref)``, their maximum
  (``max_rel_rms_err``, ``worst``) and the states' maximum; ``inputs_s`` is the input generation.
* ``target`` (issue 16, target 3): at least 300x real time, nonlinear; ``best`` is the fastest
  run whose error is at most that of DOPRI5 at the benchmark's tolerances (rtol 1e-5).

Run: ``python benchmarks/bench_freight.py [--repeat 3] [--runs dopri5:1e-5 rosw:1e-3 rk4:5e-4 ...]``
(``method:rtol``, atol = rtol / 100; for rk4 the number is the fixed step in s; ``rosw:rtol:N``
sets ``jac_every=N``: ``rosw:1e-3:1``, a fresh Jacobian every step, is the step count a method
with a free Jacobian would need).  Timings depend
on the machine's load (``load_avg`` is recorded).
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import lagrange_gen as lg

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "examples" / "freight_18_9996_smooth.py"  #: the smoothed friction law, as measured (true: bench_freight_friction.py)
RUN = ROOT / "examples" / "freight_run.py"
#: default runs: method:rtol (atol = rtol / 100); rk4: method:fixed step (s)
RUNS = ("dopri5:1e-5", "dopri5:1e-3", "rosenbrock:1e-5", "rosenbrock:1e-3", "rosw:1e-5", "rosw:1e-3", "rosw:1e-3:1",
        "rk4:5e-4")
TARGET_REALTIME = 300.0


def _freight_run():
    """Import examples/freight_run.py (the track-input wiring)."""
    spec = importlib.util.spec_from_file_location("freight_run", RUN)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main() -> int:
    """Run the benchmark and print the JSON document."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per method (the best is reported)")
    ap.add_argument("--runs", nargs="+", default=list(RUNS), help="method:rtol (rk4: method:step)")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--speed", type=float, default=100.0, help="km/h")
    a = ap.parse_args()
    out: dict = {"model": str(MODEL.relative_to(ROOT)), "python": platform.python_version(),
                 "machine": platform.machine(), "lagrange_gen": lg.__version__}

    t0 = time.perf_counter()
    model = lg.load_model(str(MODEL))
    eom = lg.derive(model)
    t1 = time.perf_counter()
    _ = eom.M, eom.C, eom.K
    t2 = time.perf_counter()
    out.update(derive_s=round(t1 - t0, 3), linearise_s=round(t2 - t1, 3), declared=len(model.q),
               constraints=len(model.constraints), dof=len(eom.full_dof), half_dof=len(eom.half_dof))

    with tempfile.TemporaryDirectory() as tmp:
        old = os.environ.get("LAGRANGE_GEN_BUILD_DIR")
        os.environ["LAGRANGE_GEN_BUILD_DIR"] = tmp
        try:
            t3 = time.perf_counter()
            system = lg.build(eom)
            t4 = time.perf_counter()
            again = lg.build(eom)
            t5 = time.perf_counter()
        finally:
            if old is None:
                os.environ.pop("LAGRANGE_GEN_BUILD_DIR", None)
            else:
                os.environ["LAGRANGE_GEN_BUILD_DIR"] = old
        out.update(build_s=round(t4 - t3, 3), generate_s=round(system.timings["generate"], 3),
                   compile_s=round(system.timings["compile"], 3), build_cached_s=round(t5 - t4, 3),
                   cache_hit=again.cache_hit, ops_after_cse=system.ops_after, state=system.nx)

        fr = _freight_run()
        dt = 2e-3
        t = np.arange(0.0, a.duration + 0.5 * dt, dt)
        t6 = time.perf_counter()
        inputs = fr.track_inputs(t, a.speed, depth=10e-3, sigma=1e-3, seed=1, eom=eom)
        out["inputs_s"] = round(time.perf_counter() - t6, 4)
        params = fr.speed_params(a.speed)
        keys = [k for k, _, _ in fr.REPORTED] + ["acc_z_body", "acc_y_body"]
        t8 = time.perf_counter()
        ref = lg.simulate(system, t, inputs=inputs, params=params, method="dopri5", rtol=1e-10, atol=1e-12)
        out["reference"] = {"method": "dopri5", "rtol": 1e-10, "atol": 1e-12, "wall_s": round(time.perf_counter() - t8, 3),
                            "nsteps": ref.stats["nsteps"]}
        runs = {}
        for spec in a.runs:
            method, num, every = (spec.split(":") + ["", ""])[:3]
            val = float(num) if num else 1e-5
            kw = {"dt": val} if method == "rk4" else {"rtol": val, "atol": val * 1e-2}
            if every:
                kw["jac_every"] = int(every)
            best, res = float("inf"), None
            for _ in range(a.repeat):
                t7 = time.perf_counter()
                res = lg.simulate(system, t, inputs=inputs, params=params, method=method, **kw)
                best = min(best, time.perf_counter() - t7)
            errs = {k: float(np.sqrt(np.mean((res.outputs[k] - ref.outputs[k]) ** 2) / np.mean(ref.outputs[k] ** 2)))
                    for k in keys}
            worst = max(errs, key=errs.get)
            xs = np.sqrt(np.mean((res.x - ref.x) ** 2, axis=1) / np.maximum(np.mean(ref.x ** 2, axis=1), 1e-300))
            runs[spec] = {"method": method, **kw, "wall_s": round(best, 4), "realtime_factor": round(a.duration / best, 1),
                          "max_rel_rms_err": float(f"{errs[worst]:.3g}"), "worst": worst,
                          "state_max_rel_rms_err": float(f"{np.max(xs):.3g}"),
                          "rel_rms_err": {k: float(f"{v:.3g}") for k, v in errs.items()},
                          **{k: v for k, v in res.stats.items() if k != "method"}}
            print(json.dumps({spec: {k: v for k, v in runs[spec].items() if k != "rel_rms_err"}}), file=sys.stderr,
                  flush=True)
        out["run"] = {"simulated_s": a.duration, "speed_kmh": a.speed, "output_dt_s": dt, "runs": runs,
                      "load_avg": os.getloadavg()[0]}
        base = runs.get("dopri5:1e-5", {}).get("max_rel_rms_err", float("inf"))
        ok = [k for k, r in runs.items() if r["max_rel_rms_err"] <= base]
        fastest = max(ok, key=lambda k: runs[k]["realtime_factor"]) if ok else None
        out["target"] = {"realtime_factor": TARGET_REALTIME, "accuracy": "max_rel_rms_err <= DOPRI5's at rtol 1e-5",
                         "best": fastest, "best_realtime_factor": runs[fastest]["realtime_factor"] if fastest else None,
                         "met": bool(fastest and runs[fastest]["realtime_factor"] >= TARGET_REALTIME),
                         "fastest_any_accuracy": max(runs, key=lambda k: runs[k]["realtime_factor"]) if runs else None}
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
