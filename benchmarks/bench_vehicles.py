"""Rebuilt vehicles of issue 12: a 10 s nonlinear run of each, with its stiffest component.

Per vehicle, one JSON entry with

* ``cold_build_s``: ``lg.build`` of the derived model into a fresh, empty build directory
  (``LAGRANGE_GEN_BUILD_DIR`` set to a temporary folder: code generation + C compile; also split
  into ``generate_s`` and ``compile_s``), after ``derive_s`` (load + derive);
* ``state``: the size of the integrated state ``[q, q'_f]``, with the full and half DOF;
* ``runs``: per integrator (``dopri5``, ``rosenbrock``, ``rosw``; rtol 1e-6, atol 1e-8, outputs every
  ``dt``), the best warm wall time of ``--repeat`` runs of ``--duration`` simulated seconds, the
  real-time factor (simulated / wall) and the step statistics; ``best`` names the faster one.

The vehicles and what makes each stiff:

* ``lrv_simple``, ``lrv_nishimura``: seed 004, ``examples/lrv_bayraktar.py`` (16 DOF / 16 + 3 half
  DOF) on the paper's 0.1 m, 20 m sine at 60 km/h; stiffest: the wheel-rail Hertz springs
  kh = 1.0e9 N/m under 200-275 kg wheelsets (~300 Hz).
* ``dmu_trailer_nonlinear``: seed 000 vertical with Berg air springs (14 coordinates, 4 half DOF)
  over the German high-disturbance track at 160 km/h; stiffest: the Haupt-Sedlan node (its
  damping c_h / (|z'| + zeta) grows as the deflection rate goes to 0) and the bilinear dampers' knees.
* ``dmu_trailer``: the full seed-000 model (``examples/dmu_trailer.py``) when it is present, through
  ``examples/dmu_trailer_run.py``'s ``run_10s``; stiffest: wheel-rail creep (f / V).
* ``freight``: ``examples/freight_18_9996.py`` (22 DOF + 8 half DOF) at 100 km/h over 10 mm joint
  dips and 1 mm random irregularities; stiffest: friction wedges smoothed at v_f = 0.01 m/s and the
  side bearers (50 MN/m after their gap).

Target (issue 12 section 5): report build time and real-time factor; no pass/fail threshold.
Run (quiet machine): ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_vehicles.py
[--only lrv_simple ...] [--repeat 3] [--duration 10]``. Prints one JSON document.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Callable

import numpy as np

import lagrange_gen as lg

ROOT = Path(__file__).resolve().parent.parent
EX = ROOT / "examples"
METHODS = ("dopri5", "rosenbrock", "rosw")


def _module(path: Path):
    """Import an example file as a module."""
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@contextmanager
def _fresh_build_dir():
    """``LAGRANGE_GEN_BUILD_DIR`` pointed at a new empty folder for the duration."""
    with tempfile.TemporaryDirectory() as tmp:
        old = os.environ.get("LAGRANGE_GEN_BUILD_DIR")
        os.environ["LAGRANGE_GEN_BUILD_DIR"] = tmp
        try:
            yield tmp
        finally:
            if old is None:
                os.environ.pop("LAGRANGE_GEN_BUILD_DIR", None)
            else:
                os.environ["LAGRANGE_GEN_BUILD_DIR"] = old


# ------------------------------------------------------------------ vehicles: (model, t, inputs, params, y0)
def _lrv(variant: str, duration: float, dt: float):
    lrv = _module(EX / "lrv_bayraktar.py")
    model = lrv.build_model(variant)
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    return model, t, lrv.track_inputs(), {}, None


def _dmu_nonlinear(duration: float, dt: float):
    loop = _module(EX / "dmu_closing_loop.py")
    model = lg.load_model(EX / "dmu_trailer_nonlinear.py")
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    return model, t, loop.track_inputs(t, 44.0, "high", seed=1), {}, "static"


def _freight(duration: float, dt: float):
    fr = _module(EX / "freight_run.py")
    model = lg.load_model(EX / "freight_18_9996_smooth.py")  # the smoothed law, as measured (its default: true friction)
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    return model, t, None, fr.speed_params(100.0), fr


VEHICLES: dict[str, Callable] = {
    "lrv_simple": lambda d, dt: _lrv("simple", d, dt),
    "lrv_nishimura": lambda d, dt: _lrv("nishimura", d, dt),
    "dmu_trailer_nonlinear": _dmu_nonlinear,
    "freight": _freight,
}


def bench_one(name: str, duration: float, dt: float, repeat: int) -> dict:
    """Cold build and warm runs of one vehicle."""
    t0 = time.perf_counter()
    model, t, inputs, params, extra = VEHICLES[name](duration, dt)
    eom = lg.derive(model)
    t1 = time.perf_counter()
    with _fresh_build_dir():
        system = lg.build(eom)
    t2 = time.perf_counter()
    if name == "freight":                     # the freight inputs need the derived model
        inputs = extra.track_inputs(t, 100.0, depth=10e-3, sigma=1e-3, seed=1, eom=eom)
    y0 = None
    if extra == "static":
        from lagrange_gen.runtime.simulate import static_equilibrium
        q0 = static_equilibrium(system, {k: float(np.asarray(v)[0]) for k, v in inputs.items()}, params=params)
        y0 = np.concatenate([q0, np.zeros_like(q0)])
    out = {"model": model.name, "derive_s": round(t1 - t0, 2), "cold_build_s": round(t2 - t1, 2),
           "generate_s": round(system.timings.get("generate", float("nan")), 2),
           "compile_s": round(system.timings.get("compile", float("nan")), 2),
           "full_dof": len(eom.full_dof), "half_dof": len(eom.half_dof), "state": int(system.nx),
           "simulated_s": duration, "output_dt_s": dt, "rtol": 1e-6, "atol": 1e-8, "runs": {}}
    for method in METHODS:
        best, res, err = float("inf"), None, None
        for _ in range(repeat):
            t3 = time.perf_counter()
            try:
                res = lg.simulate(system, t, inputs=inputs, params=params, y0=y0, method=method,
                                  rtol=1e-6, atol=1e-8)
            except lg.LagrangeGenError as exc:
                err = f"{type(exc).__name__}: {exc}"
                break
            best = min(best, time.perf_counter() - t3)
        if err:
            out["runs"][method] = {"error": err[:300]}
            continue
        out["runs"][method] = {"wall_s": round(best, 4), "realtime_factor": round(duration / best, 1),
                               "finite": bool(np.all(np.isfinite(res.x))),
                               **{k: v for k, v in res.stats.items() if k != "method"}}
    ok = {m: r for m, r in out["runs"].items() if "wall_s" in r}
    out["best"] = min(ok, key=lambda m: ok[m]["wall_s"]) if ok else None
    return out


def bench_full_dmu(duration: float, repeat: int) -> dict:
    """The full seed-000 model through ``examples/dmu_trailer_run.py`` (``build``, ``run_10s``), if present.

    ``run_10s`` runs at 100 km/h over the German low-disturbance track from the static equilibrium;
    its ``wall_s`` times the integration only.  (Its own ``real_time_factor`` is wall / simulated;
    the one reported here is simulated / wall, as for the other vehicles.)
    """
    path = EX / "dmu_trailer_run.py"
    if not (path.is_file() and (EX / "dmu_trailer.py").is_file()):
        return {"skipped": "examples/dmu_trailer.py / dmu_trailer_run.py not present"}
    run = _module(path)
    t0 = time.perf_counter()
    eom = run.eom()
    t1 = time.perf_counter()
    with _fresh_build_dir():
        system = run.build()
    t2 = time.perf_counter()
    out = {"model": "dmu_trailer", "derive_s": round(t1 - t0, 2), "cold_build_s": round(t2 - t1, 2),
           "generate_s": round(system.timings.get("generate", float("nan")), 2),
           "compile_s": round(system.timings.get("compile", float("nan")), 2),
           "full_dof": len(eom.full_dof), "half_dof": len(eom.half_dof), "state": int(system.nx),
           "simulated_s": duration, "speed_kmh": 100.0, "track": "german-low", "runs": {}}
    for method in METHODS:
        best, res = float("inf"), None
        try:
            for _ in range(repeat):
                res = run.run_10s(method=method, duration=duration)
                best = min(best, res["wall_s"])
        except lg.LagrangeGenError as exc:
            out["runs"][method] = {"error": f"{type(exc).__name__}: {exc}"[:300]}
            continue
        r = res["result"]
        out["runs"][method] = {"wall_s": round(best, 4), "realtime_factor": round(duration / best, 2),
                               "rtol": 1e-5, "atol": 1e-8, "finite": bool(np.all(np.isfinite(r.x))),
                               **{k: v for k, v in res["stats"].items() if k != "method"}}
    ok = {m: r for m, r in out["runs"].items() if "wall_s" in r}
    out["best"] = min(ok, key=lambda m: ok[m]["wall_s"]) if ok else None
    return out


def main() -> int:
    """Run the benchmark and print the JSON document."""
    names = list(VEHICLES) + ["dmu_trailer"]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", choices=names, default=names)
    ap.add_argument("--repeat", type=int, default=3, help="warm runs per integrator (the best is reported)")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
    ap.add_argument("--dt", type=float, default=2e-3, help="output spacing (s)")
    a = ap.parse_args()
    out: dict = {"benchmark": "bench_vehicles", "target": "issue 12 s.5: build time and real-time factor, "
                 "10 s nonlinear run per rebuilt vehicle (report only)", "python": platform.python_version(),
                 "machine": platform.machine(), "cpus": os.cpu_count(), "lagrange_gen": lg.__version__,
                 "vehicles": {}}
    for name in a.only:
        out["vehicles"][name] = (bench_full_dmu(a.duration, a.repeat) if name == "dmu_trailer"
                                 else bench_one(name, a.duration, a.dt, a.repeat))
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
