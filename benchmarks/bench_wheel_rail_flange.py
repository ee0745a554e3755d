"""The freight flange-contact study (docs/studies/freight_results.md 8.1) re-run on the contact tables; JSON out.

Short runs (``--duration`` s, default 10, the first 2 s dropped; track seed 1, or each of ``--seeds``): 5 mm joint dips plus
the paper's 1 mm random irregularities (as section 8.1), the PAPER parameter set of
``examples/freight_studies.py`` (K_cpsi1 = 500 kN m/rad, K_cpsi2 = 0, F_cpsi = 20 kN m), at each
speed of ``--speeds``:

* conicity law (gamma = 0.05, flange spring 50 MN/m) at the track clearances 7 and 9 mm;
* S1002/UIC60 tables at gauge 1435 mm and 1439 mm (2 mm more flangeway per side, as 7 -> 9 mm).

Per case: peaks of S_cz11, S_cy11, Delta_theta1, theta_K, Delta_psi1 after 2 s, the largest
wheel-to-rail excursion of wheel 111 and (tables) the largest |Y/Q| of wheels 111, 112; a run
that fails records its one-line error.

The tables' normal load is ``--normal`` (the model's ``NORMAL``: ``static``, the default since
session 8; ``incremental``, the model before); ``YQa`` is the derailment quotient of the lateral
force as loaded, ``min_Q`` the smallest wheel load.  ``--cases`` picks some of the four cases.

Run: ``python benchmarks/bench_wheel_rail_flange.py [--speeds 100 120] [--duration 10] [--seeds 1 ...]
[--normal static] [--cases NAME ...] [--out FILE]``.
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
from _report import emit, write  # noqa: E402

MODEL = HERE.parent / "examples" / "freight_18_9996.py"
PAPER = {"K_cpsi1": 500e3, "K_cpsi2": 0.0, "F_cpsi": 20e3}
CASES = {"conicity 7 mm": ({}, {"gamma": 0.05, "K_fl": 50e6, "delta_fl": 7e-3}),
         "conicity 9 mm": ({}, {"gamma": 0.05, "K_fl": 50e6, "delta_fl": 9e-3}),
         "tables gauge 1435": ({"WHEEL_RAIL": "profiles", "GAUGE": 1.435}, {}),
         "tables gauge 1439": ({"WHEEL_RAIL": "profiles", "GAUGE": 1.439}, {})}
PEAKS = ("S_cz11", "S_cy11", "Delta_theta1", "theta_K", "Delta_psi1")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", nargs="*", type=float, default=[100.0, 120.0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--seeds", nargs="*", type=int, default=[1],
                    help="track seeds (default 1); with several, each run is keyed '<speed>/seed<n>'")
    ap.add_argument("--normal", default="static", help="the tables' NORMAL (static, unilateral, incremental)")
    ap.add_argument("--cases", nargs="*", default=list(CASES), help=f"of {list(CASES)}")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    if set(args.cases) - set(CASES):
        ap.error(f"--cases: unknown {sorted(set(args.cases) - set(CASES))}")
    systems: dict = {}
    if not args.seeds:
        ap.error("--seeds: give at least one seed")
    out: dict = {"duration_s": args.duration, "settle_s": 2.0, "seed": args.seeds[0] if len(args.seeds) == 1 else args.seeds,
                 "depth_m": 5e-3, "sigma_m": 1e-3, "normal": args.normal, "cases": {}}
    t = np.arange(0.0, args.duration + 0.5 * 5e-3, 5e-3)
    keep = t >= 2.0
    for name, (glob, params) in CASES.items():
        if name not in args.cases:
            continue
        if glob.get("WHEEL_RAIL") == "profiles":
            glob = {**glob, "NORMAL": args.normal}
        key = tuple(sorted(glob.items()))
        if key not in systems:
            ns = runpy.run_path(str(MODEL), init_globals={"FRICTION": "smooth", **glob})  # as measured
            systems[key] = lg.build(lg.derive(ns["model"]))
            if "CONTACT" in ns:
                out.setdefault("flange_onset_mm", {})[name] = round(ns["CONTACT"].table.flange_contact_onset() * 1e3, 3)
        system = systems[key]
        for v, seed in ((v, sd) for v in args.speeds for sd in args.seeds):
            run = f"{v:g}" if len(args.seeds) == 1 else f"{v:g}/seed{seed}"
            p = {**PAPER, **params}
            inputs = fr.track_inputs(t, v, depth=5e-3, sigma=1e-3, spectrum="paper", seed=seed, eom=system.eom, params=p)
            t0 = time.process_time()
            try:
                res = lg.simulate(system, t, inputs=inputs, params=fr.speed_params(v, p), rtol=1e-5, atol=1e-7)
            except lg.SimulationError as exc:      # recorded, the other cases still run
                out["cases"].setdefault(name, {})[run] = {"cpu_s": round(time.process_time() - t0, 3),
                                                          "error": str(exc)}
                write(out, args.out)
                continue
            row = {"cpu_s": round(time.process_time() - t0, 3), "nsteps": int(res.stats["nsteps"]),
                   "nevents": int(res.stats.get("nevents", 0))}
            for k in PEAKS:
                y = np.asarray(res.outputs[k])[keep]
                row[f"peak_{k}"] = float(np.abs(y).max())
            row["y_max_111_mm"] = round(float(np.abs(np.asarray(res.outputs["d_fl111"])[keep]).max()) * 1e3, 3)
            for k in ("YQ_111", "YQ_112", "YQa_111", "YQa_112", "S_fl111", "S_fl112"):
                if k in res.outputs:
                    row[f"max_{k}"] = round(float(np.abs(np.asarray(res.outputs[k])[keep]).max()), 4)
            for k in ("Q_111", "Q_112"):
                if k in res.outputs:
                    row[f"min_{k}_kN"] = round(float(np.asarray(res.outputs[k])[keep].min()) / 1e3, 2)
            out["cases"].setdefault(name, {})[run] = row
            write(out, args.out)                   # written after each run: a long study keeps what it has
    emit(out, args.out, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
