"""The FMU's right-hand side against the Cython module's (issue 27: at most 1.5x).

For each model, CPU microseconds per right-hand-side evaluation, best of 7 repeats of 20000 calls:

- ``cython``: ``module.rhs(t, x, p, w, wd, wdd, out)`` of the compiled module (a Python call);
- ``fmu``: ``fmi2SetContinuousStates`` + ``fmi2GetDerivatives`` of the exported FMU's binary, called
  through ctypes (two foreign calls from Python, as an importer calls them from C without the overhead);
- ``ctypes_floor``: the same two ctypes calls' cost on a 0-state no-op (``fmi2SetTime``), i.e. what the
  Python side adds to ``fmu``; ``fmu_c = fmu - ctypes_floor`` estimates the C cost alone.

The derivatives of both are compared (max abs difference printed).  Models: the README's quarter
car and the linear 22-DOF rail vehicle of ``bench_runtime.py``.  Run from the repository root:

    PYTHONPATH=$PWD LAGRANGE_GEN_BUILD_DIR=/tmp/bench_fmu nice python benchmarks/bench_fmu.py

Prints JSON {model: {...}}.
"""
import ctypes
import json
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lagrange_gen as lg  # noqa: E402
from bench_runtime import rail22  # noqa: E402


def quarter_car() -> lg.Model:
    m = lg.Model("bench_fmu_quarter_car")
    t = m.t
    ms, mu = m.parameters(ms=250.0, mu=40.0)
    ks, cs, kt = m.parameters(ks=16000.0, cs=1000.0, kt=160000.0)
    zs, zu = m.coordinates("z_s z_u")
    w = m.input("w")
    m.kinetic_energy = (ms * zs.diff(t) ** 2 + mu * zu.diff(t) ** 2) / 2
    m.element("susp", deflection=zs - zu, stiffness=ks, damping=cs)
    m.element("tyre", deflection=zu - w, stiffness=kt)
    m.output("acc_body", zs.diff(t, 2))
    return m


def cpu_us(fn, n=20000):
    t0 = time.process_time()
    for _ in range(n):
        fn()
    return (time.process_time() - t0) / n * 1e6


def bench(model):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model

    eom = lg.derive(model)
    s = lg.build(eom)
    tmp = tempfile.mkdtemp(prefix="bench_fmu_")
    path = lg.export_fmu(eom, os.path.join(tmp, "m.fmu"))
    md = read_model_description(str(path))
    fmu = FMU2Model(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.modelExchange.modelIdentifier,
                    instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.enterContinuousTimeMode()
    rng = np.random.default_rng(0)
    nx, nw = s.nx, len(s.inputs)
    x = rng.normal(size=nx) * 0.01
    w = rng.normal(size=nw) * 0.01 if nw else np.zeros(0)
    z = np.zeros(nw)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    if nw:
        fmu.setReal([vr[k] for k in s.inputs], list(w))
    lib, comp = fmu.dll, fmu.component
    setx, getd, sett = lib.fmi2SetContinuousStates, lib.fmi2GetDerivatives, lib.fmi2SetTime
    setx.argtypes = getd.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.c_size_t]
    sett.argtypes = [ctypes.c_void_p, ctypes.c_double]
    xc = (ctypes.c_double * nx)(*x)
    dc = (ctypes.c_double * nx)()
    buf = np.empty(nx)
    f = s.module.rhs
    args = (0.0, x, s.defaults, w, z, z, buf)

    def fmu_call():
        setx(comp, xc, nx)
        getd(comp, dc, nx)

    def floor():
        sett(comp, 0.0)
        sett(comp, 0.0)

    fmu_call()
    f(*args)
    diff = float(np.max(np.abs(np.array(dc[:]) - buf)))
    cy = min(cpu_us(lambda: f(*args)) for _ in range(7))
    fm = min(cpu_us(fmu_call) for _ in range(7))
    fl = min(cpu_us(floor) for _ in range(7))
    fmu.terminate()
    fmu.freeInstance()
    return {"nx": nx, "cython_us": round(cy, 3), "fmu_us": round(fm, 3), "ctypes_floor_us": round(fl, 3),
            "fmu_c_us": round(max(fm - fl, 0.0), 3), "ratio_fmu_over_cython": round(fm / cy, 3),
            "ratio_c_only": round(max(fm - fl, 0.0) / cy, 3), "max_abs_diff": diff}


if __name__ == "__main__":
    out = {m.name: bench(m) for m in (quarter_car(), rail22())}
    out["loadavg"] = os.getloadavg()
    print(json.dumps(out, indent=1))
