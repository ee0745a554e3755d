"""Freight car on S1002/UIC60 contact tables against the conicity law (issue 29, items 4 and 7); JSON out.

For both versions of ``examples/freight_18_9996.py`` (conicity: the default; profiles:
``examples/freight_18_9996_profiles.py``): the build, the linear critical speed (library
``critical_speed`` about the static equilibrium), the nonlinear (ramp-down) critical speed, the
cost of one right-hand-side call at a displaced state, the wall time and the integrator's step
counts of the README's 10 s run at 100 km/h over track, and the leading wheel's largest Y/Q on
that run (profiles).

Run: ``python benchmarks/bench_wheel_rail.py [--no-ramp] [--out FILE]``.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "examples"))

import lagrange_gen as lg  # noqa: E402
import freight_run as fr  # noqa: E402

MODELS = {"conicity": HERE.parent / "examples" / "freight_18_9996.py",
          "profiles": HERE.parent / "examples" / "freight_18_9996_profiles.py"}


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


def one(name: str, ramp: bool) -> dict:
    out: dict = {}
    t0 = time.perf_counter()
    eom = lg.derive(lg.load_model(str(MODELS[name])))
    out["derive_s"] = round(time.perf_counter() - t0, 2)
    t0 = time.perf_counter()
    system = lg.build(eom)
    out["build_s"] = round(time.perf_counter() - t0, 2)
    t0 = time.perf_counter()
    vc, fc = fr.critical_speed(eom)
    out["linear_critical_kmh"] = round(vc, 2)
    out["linear_critical_hz"] = round(fc, 3)
    out["linear_s"] = round(time.perf_counter() - t0, 2)
    out["rhs_us"] = round(rhs_cost(system) * 1e6, 3)
    walls = []
    for _ in range(3):
        row = fr.run_speed(system, 100.0, duration=10.0, settle=1.0)
        walls.append(row["wall"])
    out["run10s_wall_s"] = round(min(walls), 3)
    out["run10s_stats"] = {k: int(row["stats"][k]) for k in ("nsteps", "nrejected", "nfev")}
    if name == "profiles":
        res = row.get("result")
        if res is not None and "YQ_111" in res.outputs:
            out["max_YQ_111"] = round(float(np.nanmax(np.abs(res.outputs["YQ_111"]))), 4)
    if ramp:
        t0 = time.perf_counter()
        r = fr.ramp_down(system)
        out["nonlinear_critical_kmh"] = None if r.speed is None else round(r.speed * 3.6, 2)
        out["ramp_s"] = round(time.perf_counter() - t0, 1)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-ramp", action="store_true")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    res = {k: one(k, not args.no_ramp) for k in MODELS}
    c, p = res["conicity"], res["profiles"]
    res["ratios"] = {"rhs_profiles_over_conicity": round(p["rhs_us"] / c["rhs_us"], 3),
                     "run10s_profiles_over_conicity": round(p["run10s_wall_s"] / c["run10s_wall_s"], 3)}
    text = json.dumps(res, indent=2)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
