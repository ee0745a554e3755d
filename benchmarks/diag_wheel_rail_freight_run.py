"""The freight car on S1002/UIC60 tables: what its 10 s run over track does (issue 29); JSON out.

``examples/freight_18_9996_profiles.py`` (the +-5 um band, not located), the README's 10 s run
(``freight_run.track_inputs``: 10 mm dips, 1 mm random, the paper's spectrum, seed 1; DOPRI5,
rtol 1e-5, atol 1e-7) at ``--speed`` km/h: the largest excursion of wheel 111 toward its rail
(``d_fl111``), the range of its track-bed force ``S_Bz111`` (about the static load), and at the
largest ``|Y/Q|`` of that wheel its time, ``Y_n``, ``S_Bz111`` and excursion; or the run's error.
Run: ``python benchmarks/diag_wheel_rail_freight_run.py [--speed KMH] [--out FILE]``.
"""
from __future__ import annotations

import argparse
import runpy
import sys
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "examples"))

import lagrange_gen as lg  # noqa: E402
import freight_run as fr  # noqa: E402
from _report import emit  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=100.0, help="km/h")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    if not args.speed > 0:
        ap.error(f"--speed must be > 0 km/h, got {args.speed}")
    warnings.filterwarnings("ignore", message="q = q' = 0 is not an equilibrium")
    ns = runpy.run_path(str(HERE.parent / "examples" / "freight_18_9996.py"), init_globals={"WHEEL_RAIL": "profiles", "FRICTION": "smooth"})
    system = lg.build(lg.derive(ns["model"]))
    t = np.arange(0.0, 10.0 + 0.5 * 5e-3, 5e-3)
    inputs = fr.track_inputs(t, args.speed, depth=10e-3, sigma=1e-3, spectrum="paper", seed=1, eom=system.eom)
    res: dict = {"speed_kmh": args.speed}
    try:
        r = lg.simulate(system, t, inputs=inputs, params=fr.speed_params(args.speed, None), rtol=1e-5, atol=1e-7)
    except lg.SimulationError as exc:
        res["error"] = str(exc)
    else:
        o = r.outputs
        k = int(np.nanargmax(np.abs(o["YQ_111"])))
        res.update(d_fl111_max_mm=round(float(np.max(np.abs(o["d_fl111"]))) * 1e3, 3),
                   d_fl111_rms_last5s_mm=round(float(np.std(o["d_fl111"][t > 5.0])) * 1e3, 3),
                   S_Bz111_range_kN=[round(float(np.min(o["S_Bz111"])) / 1e3, 1), round(float(np.max(o["S_Bz111"])) / 1e3, 1)],
                   max_YQ_111={"t": float(t[k]), "YQ": round(float(o["YQ_111"][k]), 3),
                               "Yn_N": round(float(o["Yn_111"][k]), 1), "S_Bz111_kN": round(float(o["S_Bz111"][k]) / 1e3, 2),
                               "d_fl111_mm": round(float(o["d_fl111"][k]) * 1e3, 3)})
    emit(res, args.out, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
