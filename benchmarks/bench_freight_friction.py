"""The freight car (examples/freight_18_9996.py) on smoothed and on true dry friction, in one process.

Builds the model twice (``LAGRANGE_GEN_FREIGHT_FRICTION=smooth`` and ``=true``: the wedges and the
centre plate's yaw friction on ``components.DryFriction``), runs the demo's case (10 s at 100 km/h
over joint dips and random track, DOPRI5 at rtol 1e-5) and reports, per model: CPU seconds of the
run (best of 3), steps, right-hand sides, events, the key outputs' RMS (after 1 s), and their
relative error against a tight-tolerance run (rtol 1e-8) of the same model; where its CPU time goes
(``breakdown``: the compiled integrator's calls, i.e. the returns to Python, and the output
evaluations, timed inside one run); and the ratio of the smoothed model's CPU time to the true
one's.  Then the true model at 80, 120 and 140 km/h (seeds 1-3, 10 s, the same track): whether each run completes (an event storm or an inconsistent stick/slip
state is reported with its message), with CPU, events and right-hand sides.

Run: ``python benchmarks/bench_freight_friction.py`` (prints one JSON document).
"""
from __future__ import annotations

import importlib
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "examples"))

import lagrange_gen as lg  # noqa: E402

KEY = ("S_cz11", "S_cy11", "Delta_cz11", "Delta_psi1", "acc_z_body", "acc_y_body", "acc_y_axle11")


def build(friction: str):
    """The car on ``friction``, built, its run setup done (``runtime.prepare.prepare``) and the heap loaded so
    far frozen out of the cycle collector, as the demo does: a full collection through the ~10^5 sympy
    objects of the two models (0.15 s) would otherwise land in a random run (the ``breakdown``'s single run)."""
    from lagrange_gen.runtime.prepare import prepare

    os.environ["LAGRANGE_GEN_FREIGHT_FRICTION"] = friction
    model = lg.load_model(str(ROOT / "examples" / "freight_18_9996.py"))
    system = lg.build(lg.derive(model))
    prepare(system, freeze_heap=True)
    return system


def rms(res, t) -> dict:
    keep = t >= 1.0
    return {k: float(np.sqrt(np.mean((res[k][keep] - res[k][keep].mean()) ** 2))) for k in KEY}


def case(system, fr, rtol: float, repeat: int = 3) -> dict:
    t = np.arange(0.0, 10.0 + 0.0025, 5e-3)
    inputs = fr.track_inputs(t, 100.0, depth=10e-3, sigma=1e-3, spectrum="paper", seed=1, eom=system.eom, params=None)
    params = fr.speed_params(100.0, None)
    best, res = None, None
    for _ in range(repeat):
        c0 = time.process_time()
        res = lg.simulate(system, t, inputs=inputs, params=params, rtol=rtol, atol=rtol * 1e-2)
        c = time.process_time() - c0
        best = c if best is None else min(best, c)
    return {"cpu_s": best, "stats": {k: v for k, v in res.stats.items() if k != "method"},
            "events": len(res.events), "rms": rms(res, t)}


def breakdown(system, fr) -> dict:
    """Where the CPU time of the demo's case goes: the compiled ``integrate`` calls (each a return to
    Python: one per switch resolved in Python) and the per-stretch output evaluations ``post_t``, timed
    inside one run (after a warm-up run); the rest is Python (switch replay, splines, result)."""
    t = np.arange(0.0, 10.0 + 0.0025, 5e-3)
    inputs = fr.track_inputs(t, 100.0, depth=10e-3, sigma=1e-3, spectrum="paper", seed=1, eom=system.eom, params=None)
    params = fr.speed_params(100.0, None)
    mod = system.module
    acc = {"integrate": [0, 0.0], "post_t": [0, 0.0]}
    origs = {name: getattr(mod, name) for name in acc}

    def timed(name):
        orig = origs[name]

        def call(*a, **kw):
            c0 = time.process_time()
            out = orig(*a, **kw)
            acc[name][0] += 1
            acc[name][1] += time.process_time() - c0
            return out
        return call

    lg.simulate(system, t, inputs=inputs, params=params, rtol=1e-5, atol=1e-7)
    try:
        for name in acc:
            setattr(mod, name, timed(name))
        c0 = time.process_time()
        res = lg.simulate(system, t, inputs=inputs, params=params, rtol=1e-5, atol=1e-7)
        total = time.process_time() - c0
    finally:
        for name, f in origs.items():
            setattr(mod, name, f)
    c_s = acc["integrate"][1]
    return {"cpu_s": total, "integrate_calls": acc["integrate"][0], "integrate_cpu_s": c_s,
            "us_per_rhs_in_integrate": 1e6 * c_s / res.stats["nfev"], "post_t_calls": acc["post_t"][0],
            "post_t_cpu_s": acc["post_t"][1], "rest_python_cpu_s": total - c_s - acc["post_t"][1]}


def others(system, fr, speeds=(80.0, 120.0, 140.0), seeds=(1, 2, 3)) -> list:
    """The true-friction model at other speeds and seeds: completed or not (the error's first line)."""
    t = np.arange(0.0, 10.0 + 0.0025, 5e-3)
    rows = []
    for kmh in speeds:
        for seed in seeds:
            inputs = fr.track_inputs(t, kmh, depth=10e-3, sigma=1e-3, spectrum="paper", seed=seed, eom=system.eom,
                                     params=None)
            c0 = time.process_time()
            try:
                res = lg.simulate(system, t, inputs=inputs, params=fr.speed_params(kmh, None), rtol=1e-5, atol=1e-7)
                row = {"ok": True, "events": len(res.events), "nfev": int(res.stats["nfev"])}
            except lg.SimulationError as exc:
                row = {"ok": False, "error": str(exc).splitlines()[0][:300]}
            rows.append({"kmh": kmh, "seed": seed, "cpu_s": time.process_time() - c0, **row})
    return rows


def main() -> int:
    fr = importlib.import_module("freight_run")
    out = {"load_avg_start": os.getloadavg()}
    for friction in ("smooth", "true"):
        system = build(friction)
        run = case(system, fr, 1e-5)
        tight = case(system, fr, 1e-8, repeat=1)
        err = max(abs(run["rms"][k] - tight["rms"][k]) / abs(tight["rms"][k]) for k in KEY)
        out[friction] = {**run, "tight_rms": tight["rms"], "key_output_error_vs_tight": err,
                         "realtime_factor_cpu": 10.0 / run["cpu_s"]}
        out[friction]["breakdown"] = breakdown(system, fr)
    out["speedup_true_over_smooth_cpu"] = out["smooth"]["cpu_s"] / out["true"]["cpu_s"]
    out["true_other_speeds"] = others(system, fr)
    out["load_avg_end"] = os.getloadavg()
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
