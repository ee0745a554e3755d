"""The freight car on S1002/UIC60 tables: the forces on the leading wheelset through a flange climb (issue 29); JSON out.

``examples/freight_18_9996.py`` with ``WHEEL_RAIL = "profiles"`` and ``NORMAL = --normal``
(``incremental``: the model before session 8; ``static``; ``unilateral``), the README's 10 s run
(10 mm dips, 1 mm random, the paper's spectrum, ``--seed``; DOPRI5 rtol 1e-5, atol 1e-7) at
``--speed`` km/h, sampled every 1 ms.  A run that fails is re-run up to 5 ms before the failure.
Per wheel of wheelset 11 (111 left, 112 right): its excursion toward its rail, the load ``Q``,
the contact angle, the lateral creepage and creep force, the lateral force of the rail on the
wheel as loaded (``Ya``: the element's ``-F dz_p/dy`` plus ``Fy``) and the table's ``Yn``, and
``Y/Q`` both ways; at the largest ``|Y/Q|`` of either wheel and at a few instants before it; the
smallest load of each wheel.  Run: ``python benchmarks/diag_wheel_rail_freight_climb.py
[--normal incremental|static|unilateral] [--speed KMH] [--seed N] [--duration S] [--depth M] [--gauge M]
[--paper] [--out FILE]``.
"""
from __future__ import annotations

import argparse
import re
import runpy
import sys
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "examples"))

import lagrange_gen as lg  # noqa: E402
import freight_run as fr  # noqa: E402
from _report import emit  # noqa: E402

KEYS = ("Q", "tan", "xiy", "Fy", "Fx", "Ya", "Yn", "YQ", "YQa")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--normal", default="incremental")
    ap.add_argument("--speed", type=float, default=100.0, help="km/h")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--depth", type=float, default=10e-3, help="joint dip depth (m)")
    ap.add_argument("--gauge", type=float, default=1.435, help="track gauge (m), the model's GAUGE")
    ap.add_argument("--paper", action="store_true",
                    help="the PAPER parameter set of the flange study (bench_wheel_rail_flange.py)")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore", message="q = q' = 0 is not an equilibrium")
    ns = runpy.run_path(str(HERE.parent / "examples" / "freight_18_9996.py"),
                        init_globals={"WHEEL_RAIL": "profiles", "FRICTION": "smooth", "NORMAL": args.normal,
                                      "GAUGE": args.gauge})
    params = {"K_cpsi1": 500e3, "K_cpsi2": 0.0, "F_cpsi": 20e3} if args.paper else None
    system = lg.build(lg.derive(ns["model"]))
    dt = 1e-3
    res: dict = {"normal": args.normal, "speed_kmh": args.speed, "seed": args.seed, "depth_m": args.depth,
                 "gauge_m": args.gauge, "paper": args.paper}
    end = args.duration
    for attempt in range(2):
        t = np.arange(0.0, end + 0.5 * dt, dt)
        inputs = fr.track_inputs(t, args.speed, depth=args.depth, sigma=1e-3, spectrum="paper", seed=args.seed,
                                 eom=system.eom, params=params)
        t0 = time.process_time()
        try:
            r = lg.simulate(system, t, inputs=inputs, params=fr.speed_params(args.speed, params), rtol=1e-5, atol=1e-7)
        except lg.SimulationError as exc:
            res["error"] = str(exc)[:400]
            m = re.search(r"t = ([0-9.]+)", str(exc))
            if m is None or attempt:
                break
            res["failed_at_s"] = float(m.group(1))
            end = float(m.group(1)) - 5e-3
            continue
        res["cpu_s"] = round(time.process_time() - t0, 3)
        res["until_s"] = float(t[-1])
        res["nsteps"] = int(r.stats["nsteps"])
        o = {k: np.asarray(v) for k, v in r.outputs.items()}
        yq = np.maximum(np.abs(o["YQ_111"]), np.abs(o["YQ_112"]))
        k = int(np.nanargmax(yq))

        def at(i: int) -> dict:
            row = {"t": round(float(t[i]), 4), "d_fl111_mm": round(float(o["d_fl111"][i]) * 1e3, 3)}
            for n in ("111", "112"):
                for key in KEYS:
                    v = float(o[f"{key}_{n}"][i])
                    row[f"{key}_{n}"] = round(v / 1e3, 2) if key in ("Q", "Fy", "Fx", "Ya", "Yn") else round(v, 4)
            return row

        res["at_max_YQ"] = at(k)
        res["before"] = [at(max(0, k - int(round(s / dt)))) for s in (0.2, 0.1, 0.05, 0.02, 0.01, 0.005)]
        res["min_Q_kN"] = {n: round(float(o[f"Q_{n}"].min()) / 1e3, 2) for n in ("111", "112")}
        res["max_abs_YQ"] = {n: round(float(np.abs(o[f"YQ_{n}"]).max()), 3) for n in ("111", "112")}
        res["max_abs_YQa"] = {n: round(float(np.abs(o[f"YQa_{n}"]).max()), 3) for n in ("111", "112")}
        res["max_abs_d_fl111_mm"] = round(float(np.abs(o["d_fl111"]).max()) * 1e3, 3)
        break
    emit(res, args.out, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
