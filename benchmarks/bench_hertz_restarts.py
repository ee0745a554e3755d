"""Seed 003's coach on the modal track with events: runs that complete, and their distance to events=False.

The eight one-sided Hertz contacts switch at located events; each restart puts a wheel on its
switch (``|d|`` at round-off).  Before ``lagrange_gen/codegen/domains.py`` some runs stopped with
"the rate of 'z_w2' became non-finite" (a Hertz branch taking the power of a negative computed
base).  This script runs both bump readings at six speeds and three step caps, with and without
events, and prints JSON: the runs, the failed ones (reading, speed, step cap, message) and the
largest difference of ``rail_defl1`` between the runs with and without events (mm).

    nice python benchmarks/bench_hertz_restarts.py
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))

import lagrange_gen as lg  # noqa: E402
import lateral_35dof as coach  # noqa: E402
from lagrange_gen.runtime.simulate import static_equilibrium  # noqa: E402

SPEEDS = (15.0, 25.0, 35.0, 45.0, 55.0, 60.0)
MAX_STEPS = (5e-5, 1e-4, 2e-4)


def main() -> dict:
    """Run the grid; return the summary (also printed as JSON)."""
    system = lg.build(lg.derive(coach.build_model("modal")))
    q0 = np.array([-1e-3 if n.startswith(("z_w", "z_b", "z_c", "z_rail", "z_slp", "z_bal")) else
                   (1e-3 if n.startswith(("zs_", "zb_")) else 0.0) for n in system.coordinates])
    qe = static_equilibrium(system, q0=q0)
    y0 = np.concatenate([qe, np.zeros_like(qe)])
    fails, runs, worst, events = [], 0, 0.0, 0
    cpu = time.process_time()
    for reading in ("left", "opposite"):
        for v in SPEEDS:
            t_end = max(0.1 + (coach.axle_offsets()[-1] + 1.0) / v + 0.4, 1.2)
            t = np.linspace(0.0, t_end, int(t_end * 5000) + 1)
            inp = coach.bump_inputs(t, v, 0.005, 1.0, t_start=0.1, reading=reading)
            for ms in MAX_STEPS:
                runs += 1
                try:
                    a = lg.simulate(system, t, inputs=inp, y0=y0, max_step=ms)
                except lg.SimulationError as ex:
                    fails.append({"reading": reading, "speed": v, "max_step": ms, "error": str(ex)})
                    continue
                events += len(a.events)
                b = lg.simulate(system, t, inputs=inp, y0=y0, max_step=ms, events=False)
                worst = max(worst, 1e3 * float(np.abs(a.outputs["rail_defl1"] - b.outputs["rail_defl1"]).max()))
    out = {"runs": runs, "failed": len(fails), "failures": fails, "events": events,
           "max_abs_rail_defl1_events_vs_free_mm": worst, "cpu_s": time.process_time() - cpu}
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
