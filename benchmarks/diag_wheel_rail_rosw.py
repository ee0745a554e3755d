"""The tabled freight car's 10 s run at 100 km/h with the Rosenbrock-W and the DOPRI5 integrators (issue 29 item 7).

The freight car 18-9996 on S1002/UIC60 contact tables (``WHEEL_RAIL = "profiles"``, the static wheel load,
smoothed friction as ``bench_wheel_rail.py`` measures it) over the README's track (seed 1): CPU time
(``process_time``), steps, rejected steps and right-hand sides of ``method="rosw"`` and ``"dopri5"`` at
rtol 1e-5, atol 1e-7, and the largest relative difference of the key outputs' RMS (after 1 s) against
``rosw`` at rtol 1e-7::

    OPENBLAS_NUM_THREADS=1 python benchmarks/diag_wheel_rail_rosw.py --out docs/results/freight_tables_static_rosw_10s.json
"""
from __future__ import annotations

import argparse
import runpy
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_wheel_rail as b  # noqa: E402
import lagrange_gen as lg  # noqa: E402
from _report import emit  # noqa: E402

RUNS = (("rosw", 1e-5, 1e-7), ("dopri5", 1e-5, 1e-7), ("rosw", 1e-7, 1e-9))   # the last is the reference


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=100.0, help="km/h (default 100)")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    fr = b.fr
    model = runpy.run_path(str(b.MODEL), init_globals={"FRICTION": "smooth", "WHEEL_RAIL": "profiles"})["model"]
    system = lg.build(lg.derive(model))
    t = np.arange(0.0, 10.0 + 0.5 * 5e-3, 5e-3)
    inputs = fr.track_inputs(t, args.speed, depth=10e-3, sigma=1e-3, spectrum="paper", seed=1, eom=system.eom)
    out: dict = {"speed_kmh": args.speed}
    for method, rtol, atol in RUNS:
        key = f"{method}_{rtol}"
        t0 = time.process_time()
        try:
            res = lg.simulate(system, t, inputs=inputs, params=fr.speed_params(args.speed, None),
                              rtol=rtol, atol=atol, method=method)
        except lg.SimulationError as exc:
            out[key] = {"error": str(exc)[:300]}
            continue
        cpu = time.process_time() - t0
        out[key] = {"cpu_s": round(cpu, 3), **{k: int(res.stats.get(k, 0)) for k in ("nsteps", "nrejected", "nfev")},
                    "key_rms": {k: float(np.std(res.outputs[k][t >= 1.0])) for k in fr.KEY_OUTPUTS}}
        print(method, rtol, {k: v for k, v in out[key].items() if k != "key_rms"}, flush=True)
    ref = out.get(f"{RUNS[-1][0]}_{RUNS[-1][1]}", {}).get("key_rms")
    if ref:
        for v in out.values():
            if isinstance(v, dict) and "key_rms" in v:
                v["key_err_vs_reference"] = max(abs(v["key_rms"][q] - ref[q]) / abs(ref[q]) for q in ref)
    emit(out, args.out, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
