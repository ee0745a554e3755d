"""Benchmark of issue 15 item 4: a 1-million-sample record fitted, whole candidate search included.

The model is the 1-DOF mass-spring-damper of ``tests/_holds.py`` (M, k, c free) driven by a random
force held per sample (zero-order hold, declared ``zoh``); the record has one hidden effect, a
Coulomb friction of 20 % of the spring force's standard deviation in the spring (smoothing
``v0`` 5 % of the RMS rate), and 1 % noise on the position.  ``fit`` runs in full (declared fit,
the other input reconstructions scored as candidates, every effect kind at every site scored,
the best refitted, the report dictionary made).  Prints JSON with the wall time of every stage,
the effect found and its fitted force against the truth.  Target: ``total_s`` < 300 s on this
machine (2 cores).  ``cpu_s`` is the process's CPU time over the fit and ``load_average_1min`` the
machine's load when it ended: on a loaded machine the wall time is the CPU time stretched by the load.

A record longer than ``lagrange_gen.identify.search.SEARCH_SAMPLES`` (100,000) is searched on a
window (the first part of every record) and the declared and final models are then refitted on
the whole record; ``--search-samples`` above ``--samples`` searches the whole record instead,
to compare the answers.

Usage: python benchmarks/bench_fit_long.py [--samples N] [--dt S] [--keep DIR]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

from _holds import model_file  # noqa: E402
from _records import write_record  # noqa: E402

TARGET_S = 300.0
FRICTION_SHARE = 0.2


def make_record(d: Path, n: int, dt: float, seed: int = 3) -> tuple[Path, Path, float]:
    """The model file (zoh declared) and a record of ``n`` samples with a hidden Coulomb friction.

    Returns ``(model file, record, true friction force)``.  The data are simulated by the fit's
    own simulator (the superset module with the friction switched on).
    """
    from lagrange_gen.identify.effects import Candidate
    from lagrange_gen.identify.search import prepare
    from lagrange_gen.identify.sim import TrialInputs

    mf = model_file(d, "zoh")
    rng = np.random.default_rng(seed)
    tiny = write_record(d / "tiny.csv", {"t": np.arange(50) * dt, "u": rng.normal(size=50),
                                         "pos": rng.normal(size=50)})
    _, _, _, setup = prepare(str(mf), [str(tiny)], None, "auto")
    t = np.arange(n) * dt
    u = 10.0 * rng.normal(size=n)
    truth = {"M": 2.0, "k": 800.0, "c": 3.0}
    trial = TrialInputs(t, {"u": u}, {"u": "zoh"})
    p = setup.vector(truth)
    o = setup.sim.simulate_batch(trial, p[:, None], np.zeros((setup.sim.nx, 1)))
    i = setup.sim.element_names.index("spring")
    F = float(np.std(o["force"][i, 0]))
    v = float(np.sqrt(np.mean(o["v"][i, 0] ** 2)))
    cand = Candidate("coulomb_friction", ("spring",), {"v0": 0.05 * v})
    pidx = {nm: k for k, nm in enumerate(setup.sim.param_names)}
    for nm, val in setup.superset.expand(cand, {"force": FRICTION_SHARE * F, "v0": 0.05 * v}).items():
        p[pidx[nm]] = val
    o = setup.sim.simulate_batch(trial, p[:, None], np.zeros((setup.sim.nx, 1)))
    y = o["outputs"][setup.sim.output_names.index("pos"), 0]
    y = y + 0.01 * np.std(y) * rng.normal(size=n)
    rec = write_record(d / "long.csv", {"t": t, "u": u, "pos": y})
    return mf, rec, FRICTION_SHARE * F


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--keep", default=None, help="folder for the model, record and report (default: temporary)")
    ap.add_argument("--search-samples", type=int, default=None,
                    help="window of the candidate search (default: lagrange_gen.identify.search.SEARCH_SAMPLES); "
                         "a number above --samples searches the whole record, to compare the answers")
    a = ap.parse_args()
    d = Path(a.keep or tempfile.mkdtemp(prefix="bench_fit_long_"))
    d.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("LAGRANGE_GEN_BUILD_DIR", str(d / "build"))
    from lagrange_gen.identify import identify, report_dict
    from lagrange_gen.identify import search

    if a.search_samples is not None:
        search.SEARCH_SAMPLES = a.search_samples
    t0 = time.perf_counter()
    mf, rec, f_true = make_record(d, a.samples, a.dt)
    gen_s = time.perf_counter() - t0
    t1, c1 = time.perf_counter(), time.process_time()
    o = identify(str(mf), [str(rec)], log=lambda m: print(f"[{time.perf_counter() - t1:7.1f} s] {m}",
                                                              file=sys.stderr))
    fit_s = time.perf_counter() - t1
    t2 = time.perf_counter()
    rep = report_dict(o)
    report_s = time.perf_counter() - t2
    cpu_s = time.process_time() - c1
    stages = {k: round(v, 2) if isinstance(v, float) else [round(x, 2) for x in v] for k, v in o.timings.items()}
    eff = [{"kind": e["kind"], "site": e["site"], "params": e["params"]} for e in rep["effects"]]
    found = next((e for e in eff if e["kind"] == "coulomb_friction"), None)
    total = fit_s + report_s
    out = {"benchmark": "bench_fit_long", "samples": a.samples, "dt": a.dt, "generate_s": round(gen_s, 2),
           "stages_s": stages, "report_dict_s": round(report_s, 3), "total_s": round(total, 2),
           "cpu_s": round(cpu_s, 2), "load_average_1min": round(os.getloadavg()[0], 2),
           "search_samples": search.SEARCH_SAMPLES, "notes": rep.get("notes", []),
           "target_s": TARGET_S, "within_target": bool(total < TARGET_S), "effects": eff,
           "friction_true": f_true, "friction_found": found["params"]["force"] if found else None,
           "nrmse_before": rep["before"]["nrmse_total"], "nrmse_after": rep["after"]["nrmse_total"],
           "params_after": rep["after"]["params"]}
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
