"""The freight car's FMU at 100 km/h over the paper's track against lg.simulate (issue 27).

Exports ``examples/freight_18_9996.py`` (``--friction smooth``, this benchmark's default: the model's smoothed
option, the flange contacts' switching relations the event indicators; ``--friction true``: the model's own
default, the wedges, centre plates and side bearers on DryFriction with true stick, their stick/slip switches
event indicators too), runs 2 s at 100 km/h over the paper's track (joint dips 10 mm, random
irregularities 1 mm, seed 1) with ``lg.simulate`` (DOPRI5, rtol 1e-8) and with the FMU: co-simulation
(``--interface cs``: its DOPRI5, tolerance 1e-8, through FMPy's raw API, the inputs set at each point with
their first and second derivatives, ``fmi2SetRealInputDerivatives``, the values and rates from a cubic
spline of the samples, and the companions ``*_dot``) and/or model exchange (``--interface me``: FMPy's
``simulate_fmu`` with CVode, rtol 1e-8, the inputs and companions as a signal it interpolates linearly)
on ``--dt`` communication steps (output intervals).  Prints JSON: the largest difference of each output
relative to its range, the median, lg.simulate's own spread between spline and first-order-hold
inputs, with true friction the largest difference away from the switches, and the wall times.

    PYTHONPATH=$PWD LAGRANGE_GEN_BUILD_DIR=/tmp/bench_fmu nice python benchmarks/bench_fmu_freight.py
    PYTHONPATH=$PWD ... python benchmarks/bench_fmu_freight.py --friction true --interface both --dt 1e-3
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


def load_eom(friction="smooth"):
    """The freight car's equations on its ``friction`` option (``LAGRANGE_GEN_FREIGHT_FRICTION``: "smooth" or
    "true"), the variable put back afterwards (not ``freight_run.load_eom``: it keeps the first one)."""
    old = os.environ.get("LAGRANGE_GEN_FREIGHT_FRICTION")
    os.environ["LAGRANGE_GEN_FREIGHT_FRICTION"] = friction
    try:
        return lg.derive(lg.load_model(str(fr.MODEL_FILE)))
    finally:
        if old is None:
            os.environ.pop("LAGRANGE_GEN_FREIGHT_FRICTION", None)
        else:
            os.environ["LAGRANGE_GEN_FREIGHT_FRICTION"] = old


def run_me(path, t, inputs, params, names, rtol=1e-8, timeout=None, max_steps=20000, refine=1):
    """FMPy's model-exchange run (CVode, ``rtol``) of the FMU ``path`` on the sample times ``t``: the inputs and
    their companions ``*_dot`` (a cubic spline of the samples and its rates, sampled ``refine`` times per
    interval of ``t``) as a signal FMPy interpolates linearly; the outputs ``names`` at ``t`` (rows x names) and
    the number of extra rows FMPy recorded at events (two per event)."""
    import fmpy.sundials
    from fmpy import read_model_description, simulate_fmu

    md = read_model_description(str(path))
    vr = {v.name for v in md.modelVariables}
    ts = np.linspace(t[0], t[-1], (len(t) - 1) * refine + 1)  # the signal's samples: the spline's, refine per step
    cols = {"time": ts}
    for k, v in inputs.items():
        sp = CubicSpline(t, v)
        cols[k] = sp(ts)
        if k + "_dot" in vr:
            cols[k + "_dot"] = sp(ts, 1)
    sig = np.zeros(len(ts), dtype=[(k, float) for k in cols])
    for k, v in cols.items():
        sig[k] = v
    # FMPy's CVode takes at most 500 steps per output interval (maxNumSteps, not an option of simulate_fmu); the
    # car's wheel-rail and rail stages take it to steps of 1-5 us (it holds the inputs over each step), 500 in one
    # millisecond at times: the limit raised for this run
    plain = fmpy.sundials.CVodeSolver

    class _Solver(plain):
        def __init__(self, *a, **kw):
            kw.setdefault("maxNumSteps", max_steps)
            super().__init__(*a, **kw)

    fmpy.sundials.CVodeSolver = _Solver
    try:
        res = simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=float(t[-1]), relative_tolerance=rtol,
                           output_interval=float(t[1] - t[0]), input=sig, output=list(names), record_events=True,
                           start_values={k: float(v) for k, v in params.items() if k in vr}, timeout=timeout)
    finally:
        fmpy.sundials.CVodeSolver = plain
    tt = res["time"]
    if tt[-1] < t[-1] - 1e-9:
        raise RuntimeError(f"FMPy's model-exchange run stopped at t = {tt[-1]:.6g} s of {t[-1]:.6g} s (timeout)")
    # record_events: a row at each event besides the output points; the output points are the first row at
    # each of t's times (the state before an event there)
    rows = np.searchsorted(tt, t - 1e-12)
    return np.column_stack([res[n][rows] for n in names]), int(len(tt) - len(t))


def run_cs(path, t, inputs, params, names, rtol=1e-8, order=3, stats=None):
    """The FMU's co-simulation (its DOPRI5, tolerance ``rtol``) through FMPy's raw API on the communication points
    ``t``: the inputs set at each point with their derivatives up to ``order`` (``fmi2SetRealInputDerivatives``;
    the values and derivatives from a cubic spline of the samples: to order 3 the inputs over each step are
    the spline's own cubic) and the companions ``*_dot``; the outputs ``names`` at ``t`` (rows x names).
    ``stats``: a dict to fill with the integration statistics the FMU logs at ``fmi2Terminate`` (steps,
    right-hand sides, rejected steps, switches; the instance runs with logging on)."""
    import re
    from ctypes import byref

    from fmpy import calloc, extract, free, read_model_description
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
    from fmpy.logging import addLoggerProxy

    dt = float(t[1] - t[0])
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    sl = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier,
                   instanceName="freight")
    sp = {k: CubicSpline(t, v) for k, v in inputs.items()}
    out = np.zeros((len(t), len(names)))
    logs = []
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message: logs.append(message.decode()))
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(cb))  # the FMU's printf-style messages formatted
    sl.instantiate(callbacks=cb, loggingOn=stats is not None)
    sl.setupExperiment(tolerance=rtol, startTime=0.0)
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
            sl.setRealInputDerivatives(iv * order, [o for o in range(1, order + 1) for _ in iv],
                                       [float(sp[k](ti, o)) for o in range(1, order + 1) for k in ins])
            sl.doStep(currentCommunicationPoint=ti, communicationStepSize=dt)
    sl.terminate()
    sl.freeInstance()
    if stats is not None:
        line = [m for m in logs if m.startswith("co-simulation statistics: ")][-1]
        stats.update(zip(("steps", "rhs", "rejected", "switches"), (int(w) for w in re.findall(r"(\d+) [a-z]", line))))
    return out


def main(t_end=2.0, dt=5e-3, speed=100.0, friction="smooth", interface="cs", rtol_me=1e-8, timeout=None, cs_order=3,
         me_refine=1, rtol_cs=1e-8):
    """The FMU of the freight car on its ``friction`` option against lg.simulate (module docstring).

    ``interface``: "cs" (:func:`run_cs`), "me" (:func:`run_me`), or a tuple of them (one export and one pair of
    reference runs).  Returns the dict of figures, or with a tuple ``{interface: figures}``.
    """
    eom = load_eom(friction)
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
    names = list(system.outputs)
    runs = {}
    for kind in ((interface,) if isinstance(interface, str) else tuple(interface)):
        t0 = time.perf_counter()
        n_rows, stats = None, {}
        if kind == "me":
            out, n_rows = run_me(path, t, inputs, params, names, rtol=rtol_me, timeout=timeout, refine=me_refine)
        elif kind == "cs":
            out = run_cs(path, t, inputs, params, names, rtol=rtol_cs, order=cs_order, stats=stats)
        else:
            raise ValueError(f"interface must be 'cs' or 'me', got {kind!r}")
        t_fmu = time.perf_counter() - t0
        runs[kind] = _figures(out, ref, ref_foh, t, names, speed, t_end, dt, t_export, t_lg, t_fmu, path, friction,
                              kind, n_rows)
        if stats:
            runs[kind].update(cs_rtol=rtol_cs, cs_stats=stats)
    return runs[interface] if isinstance(interface, str) else runs


def _figures(out, ref, ref_foh, t, names, speed, t_end, dt, t_export, t_lg, t_fmu, path, friction, interface,
             n_rows) -> dict:
    """The comparison of the FMU's outputs ``out`` (rows at ``t``) with lg.simulate's: per output the largest
    difference relative to its range (and against first-order-hold inputs), their median, lg.simulate's own
    spread between the two joins of the samples; with true friction also the largest difference at the samples
    more than 0.1 ms from each of lg.simulate's switches (at a jump of a wedge force the difference is the jump
    when the two switch times fall on either side of a sample)."""
    from fmpy import read_model_description

    md = read_model_description(str(path))
    keep = np.ones(len(t), dtype=bool)
    if friction == "true":  # t = 0 left out: lg.simulate's first row holds the contacts before its first events
        keep[0] = False
    ref_o = {n: np.asarray(ref.outputs[n])[keep] for n in names}
    foh_o = {n: np.asarray(ref_foh.outputs[n])[keep] for n in names}
    out = out[keep]
    rng = {n: float(np.ptp(ref_o[n])) or 1.0 for n in names}
    err = {n: float(np.max(np.abs(out[:, j] - ref_o[n]))) / rng[n] for j, n in enumerate(names)}
    err_foh = {n: float(np.max(np.abs(out[:, j] - foh_o[n]))) / rng[n] for j, n in enumerate(names)}
    spread = {n: float(np.max(np.abs(ref_o[n] - foh_o[n]))) / rng[n] for n in names}
    r = {"friction": friction, "interface": interface, "speed_kmh": speed, "t_end": t_end, "comm_step": dt,
         "lg_simulate_switches": len(ref.events), "max_rel_error": max(err.values()),
         "worst_output": max(err, key=err.get), "median_rel_error": float(np.median(list(err.values()))),
         "max_rel_error_vs_foh": max(err_foh.values()), "median_rel_error_vs_foh": float(np.median(list(err_foh.values()))),
         "spline_vs_foh_spread_max": max(spread.values()), "export_s": round(t_export, 2),
         "lg_simulate_s": round(t_lg, 3), "fmu_s": round(t_fmu, 3), "event_indicators": md.numberOfEventIndicators}
    if n_rows is not None:
        r["fmu_me_events"] = n_rows // 2  # FMPy records two rows at each event
    if ref.events:
        te = np.array([e.t for e in ref.events])
        tk = t[keep]
        far = np.abs(tk[:, None] - te[None, :]).min(axis=1) > 1e-4
        away = {n: float(np.max(np.abs(out[far, j] - ref_o[n][far]))) / rng[n] for j, n in enumerate(names)}
        r.update(max_rel_error_off_switches=max(away.values()), worst_output_off_switches=max(away, key=away.get),
                 samples_near_switches=int((~far).sum()))
    r.update(rel_error=err, loadavg=os.getloadavg())
    return r


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=2.0)
    ap.add_argument("--dt", type=float, default=5e-3)
    ap.add_argument("--friction", choices=("smooth", "true"), default="smooth")
    ap.add_argument("--interface", choices=("cs", "me", "both"), default="cs")
    ap.add_argument("--cs-order", type=int, choices=(2, 3), default=3,
                    help="co-simulation: the inputs' derivatives set up to this order (3: the spline's cubic)")
    ap.add_argument("--cs-rtol", type=float, default=1e-8, help="co-simulation: the FMU's tolerance")
    ap.add_argument("--me-refine", type=int, default=1,
                    help="model exchange: the input signal's samples per output interval (from the spline)")
    a = ap.parse_args()
    if a.me_refine < 1:
        ap.error(f"--me-refine must be >= 1, got {a.me_refine}")
    kind = ("me", "cs") if a.interface == "both" else a.interface
    print(json.dumps(main(t_end=a.t_end, dt=a.dt, friction=a.friction, interface=kind, cs_order=a.cs_order,
                          me_refine=a.me_refine, rtol_cs=a.cs_rtol), indent=1))
