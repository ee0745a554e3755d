"""Speed of the seed-002 vehicle on the finite-element rail (issue 28, item 4).

Targets: the 44-node seed-002 model (``examples/vehicle_track_talebitooti.py``,
``build_model(rail="fe")``: 40 sleepers, 43 Hermite elements, four moving Hertz contacts, 10-DOF
half vehicle) builds in under 30 s cold, and a 1 s run at 30 m/s takes under 5 s.

The 24.6 m rail of the paper's 40 sleepers carries the 6.2 m wheel span for at most
(24.6 - 6.2 - margins) / V: 0.55 s at 30 m/s with the body centre started at x = 3.2 m.  So the
moving-contact run is ``--t-end`` (default 0.55 s) long and ``run_per_s`` is its wall time per
simulated second; each run is timed with the node crossings located as events (the default) and integrated through
them (``events=False``).  The 1 s run at 30 m/s itself is the moving-irregularity variant of the same
44-node model (``moving=False``: the contacts stay put, the irregularity passes at 30 m/s,
Hertz contact; no sleeper passing), which has no length limit.  Both from the static
equilibrium, over the FRA class-4 random profile of ``examples/vehicle_track_run.py``.

"Cold": a new, empty cache directory (``LAGRANGE_GEN_CACHE_DIR``), set before lagrange_gen is
imported.  Every stage is timed in wall and CPU seconds (CPU: this process and the compiler it
runs; the machine is shared, so the CPU figures are what a quiet machine would take; ``load_avg``
is recorded).  Run::

    python benchmarks/bench_fe_rail.py [--t-end 0.55] [--out docs/results/bench_fe_rail.json]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _cpu() -> float:
    """CPU seconds of this process and its finished children (the C compiler runs as a child)."""
    import resource

    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _timed(fn, *a, **k):
    w, c = time.perf_counter(), _cpu()
    out = fn(*a, **k)
    return out, time.perf_counter() - w, _cpu() - c


def measure(moving: bool, t_end: float, speed: float = 30.0) -> dict:
    import numpy as np

    import lagrange_gen as lg
    from lagrange_gen.runtime.simulate import static_equilibrium

    sys.path.insert(0, str(ROOT / "examples"))
    import vehicle_track_run as run  # noqa: E402  (the example's inputs and equilibrium helper)

    VT = run.VT
    row: dict = {"moving": moving, "speed_m_s": speed}
    x_centre = 3.2 if moving else None
    model, row["model_s"], row["model_cpu_s"] = _timed(VT.build_model, rail="fe", moving=moving, x_centre=x_centre)
    eom, row["derive_s"], row["derive_cpu_s"] = _timed(lg.derive, model)
    system, row["build_s"], row["build_cpu_s"] = _timed(lg.build, eom, jacobian=False)
    row["build_total_s"] = row["model_s"] + row["derive_s"] + row["build_s"]
    row["build_total_cpu_s"] = row["model_cpu_s"] + row["derive_cpu_s"] + row["build_cpu_s"]
    row.update(n_coordinates=system.n, n_events=len(eom.events), n_elements=len(model.elements))
    params = {"V": speed}
    q0 = np.array([1e-3 if n.startswith(("Z_", "zs_")) else 0.0 for n in system.coordinates])
    qe = static_equilibrium(system, params=params, q0=q0)
    t = np.arange(0.0, t_end + 1e-9, 1e-3)
    w = run.irregularity_inputs(t, speed)
    y0 = np.concatenate([qe, 0 * qe])
    res, row["run_s"], row["run_cpu_s"] = _timed(lg.simulate, system, t, inputs=w, params=params, y0=y0)
    row["events_located"] = len(res.events)
    # the same run integrated through the switches (laws evaluated freely: the Hermite interpolation
    # is C1 along the rail, so the contact force stays C1 in time across a node)
    free, row["run_free_s"], row["run_free_cpu_s"] = _timed(lg.simulate, system, t, inputs=w, params=params, y0=y0,
                                                          events=False)
    row["free_vs_located_max_dF_N"] = float(max(np.abs(free.outputs[f"F_c{i}"] - res.outputs[f"F_c{i}"]).max()
                                                for i in range(1, 5)))
    row["run_free_cpu_per_s"] = row["run_free_cpu_s"] / t_end
    row.update(t_end_s=t_end, run_per_s=row["run_s"] / t_end, run_cpu_per_s=row["run_cpu_s"] / t_end,
               min_contact_force_kN=float(min(res.outputs[f"F_c{i}"].min() for i in range(1, 5))) / 1e3,
               rms_acc_body=float(np.sqrt(np.mean(res.outputs["acc_body"] ** 2))))
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=0.55, help="moving-contact run length (s)")
    ap.add_argument("--out", default=None, help="also write the JSON here")
    a = ap.parse_args(argv)
    os.environ["LAGRANGE_GEN_CACHE_DIR"] = tempfile.mkdtemp(prefix="lg_bench_fe_")
    rows = [measure(True, a.t_end), measure(False, 1.0)]
    mv, fx = rows
    doc = {"targets": {"build_under_s": 30.0, "run_1s_under_s": 5.0},
           "load_avg": os.getloadavg(), "cpu_count": os.cpu_count(), "rows": rows,
           "verdict": {"build_moving_s": mv["build_total_s"], "build_moving_cpu_s": mv["build_total_cpu_s"],
                       "run_moving_per_simulated_s": mv["run_per_s"], "run_fixed_1s_s": fx["run_s"],
                       "build_ok_wall": mv["build_total_s"] < 30.0, "build_ok_cpu": mv["build_total_cpu_s"] < 30.0,
                       "run_ok_wall": fx["run_s"] < 5.0 and mv["run_per_s"] < 5.0,
                       "run_ok_cpu": fx["run_cpu_s"] < 5.0 and mv["run_cpu_per_s"] < 5.0}}
    text = json.dumps(doc, indent=2, default=float)
    print(text)
    if a.out:
        Path(a.out).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
