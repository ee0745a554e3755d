"""The freight car's FMU at 100 km/h over the paper's track against lg.simulate (issue 27).

Exports ``examples/freight_18_9996.py`` on the smoothed friction law (``friction="smooth"``, the
default here, unless ``LAGRANGE_GEN_FREIGHT_FRICTION`` says ``true``: the model's own default, true
stick, with its ten DryFriction contacts; docs/fmu.md) (the flange contacts' switching relations are
event indicators), runs 2 s at 100 km/h over the paper's track (joint dips
10 mm, random irregularities 1 mm, seed 1) with ``lg.simulate`` (DOPRI5, rtol 1e-8) and with the
FMU's co-simulation (its DOPRI5, tolerance 1e-8) on 5 ms communication steps, the inputs set at
each point with their first and second derivatives (``fmi2SetRealInputDerivatives``; the values and
rates from a cubic spline of the samples) and the companions ``*_dot``.  Prints JSON: the largest
difference of each output relative to its range, and the wall times.

    PYTHONPATH=$PWD LAGRANGE_GEN_BUILD_DIR=/tmp/bench_fmu nice python benchmarks/bench_fmu_freight.py
"""
import json
import os
import sys
import tempfile
import time

import numpy as np
from scipy.interpolate import CubicSpline

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "examples"))
import lagrange_gen as lg  # noqa: E402
import freight_run as fr  # noqa: E402


def main(t_end=2.0, dt=5e-3, speed=100.0, friction=None):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    eom = fr.load_eom(friction or os.environ.get(fr.FRICTION_ENV) or "smooth")
    system = lg.build(eom)
    t0 = time.perf_counter()
    path = lg.export_fmu(eom, os.path.join(tempfile.mkdtemp(prefix="bench_fmu_"), "freight.fmu"))
    t_export = time.perf_counter() - t0
    t = np.arange(0.0, t_end + 0.5 * dt, dt)
    inputs = fr.track_inputs(t, speed, eom=eom)
    params = fr.speed_params(speed)
    t0 = time.perf_counter()
    ref = lg.simulate(system, t, inputs=inputs, params=params, rtol=1e-8, atol=1e-10)
    t_lg = time.perf_counter() - t0
    ref_foh = lg.simulate(system, t, inputs=inputs, params=params, rtol=1e-8, atol=1e-10, intersample="foh")
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    sl = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier,
                   instanceName="freight")
    sp = {k: CubicSpline(t, v) for k, v in inputs.items()}
    names = list(system.outputs)
    out = np.zeros((len(t), len(names)))
    t0 = time.perf_counter()
    sl.instantiate()
    sl.setupExperiment(tolerance=1e-8, startTime=0.0)
    sl.enterInitializationMode()
    for k, v in params.items():
        if k in vr:
            sl.setReal([vr[k]], [float(v)])
    ins = list(inputs)
    iv = [vr[k] for k in ins]
    comp = [k for k in ins if k + "_dot" in vr]
    cv = [vr[k + "_dot"] for k in comp]
    for i, ti in enumerate(t):
        sl.setReal(iv, [float(sp[k](ti)) for k in ins])
        if cv:
            sl.setReal(cv, [float(sp[k](ti, 1)) for k in comp])
        if i == 0:
            sl.exitInitializationMode()
        out[i] = sl.getReal([vr[n] for n in names])
        if i + 1 < len(t):
            sl.setRealInputDerivatives(iv + iv, [1] * len(iv) + [2] * len(iv),
                                       [float(sp[k](ti, 1)) for k in ins] + [float(sp[k](ti, 2)) for k in ins])
            sl.doStep(currentCommunicationPoint=ti, communicationStepSize=dt)
    t_fmu = time.perf_counter() - t0
    sl.terminate()
    sl.freeInstance()
    err = {n: float(np.max(np.abs(out[:, j] - ref.outputs[n])) / (np.ptp(ref.outputs[n]) or 1.0))
           for j, n in enumerate(names)}
    err_foh = {n: float(np.max(np.abs(out[:, j] - ref_foh.outputs[n])) / (np.ptp(ref_foh.outputs[n]) or 1.0))
               for j, n in enumerate(names)}
    spread = {n: float(np.max(np.abs(ref.outputs[n] - ref_foh.outputs[n])) / (np.ptp(ref.outputs[n]) or 1.0))
              for n in names}
    return {"max_rel_error_vs_foh": max(err_foh.values()), "median_rel_error": float(np.median(list(err.values()))),
            "spline_vs_foh_spread_max": max(spread.values()), "speed_kmh": speed, "t_end": t_end, "comm_step": dt, "export_s": round(t_export, 2),
            "lg_simulate_s": round(t_lg, 3), "fmu_cs_s": round(t_fmu, 3),
            "max_rel_error": max(err.values()), "worst_output": max(err, key=err.get), "rel_error": err,
            "event_indicators": md.numberOfEventIndicators, "loadavg": os.getloadavg()}


if __name__ == "__main__":
    print(json.dumps(main(), indent=1))
