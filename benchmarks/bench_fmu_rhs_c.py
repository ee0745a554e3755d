"""The FMU's right-hand side against the compiled module's, both timed in C loops (issue 27: at most 1.5x).

``bench_fmu.py`` calls both from Python, where the call overhead (ctypes, Cython's argument handling) is
most of the cost.  Here a small C harness, written and compiled with the system's ``cc`` at bench time
against FMPy's FMI 2.0 headers (``fmpy/c-code``, used in place, never copied), times N calls in a C loop:

- ``fmu_ns``: the exported FMU's shipped binary, loaded with ``dlopen``; per call
  ``fmi2SetContinuousStates`` + ``fmi2GetDerivatives`` (model exchange, continuous-time mode), what an
  importer calls per evaluation;
- ``module_rhs_ns``: ``lg_rhs``, the expression body the compiled module's ``rhs`` calls, compiled from the
  same C text (the archive's ``sources/lg_*.c`` are the module's ``c_sources``) with the module's own
  compile command (``lagrange_gen.builder.toolchain._compile_command``: Python's CFLAGS, the project's
  flags, the same -O1/-O0 rule for long non-hot bodies) and called on the same context (parameters,
  inputs) that the wrapper sets up.  The module's ``lg_rhs`` symbol is hidden in its extension, so it is
  recompiled, not loaded; for small models the module compiles it into its own unit where gcc may
  inline it into the integrators, which this C-level call does not model;
- ``fmi_call_floor_ns``: two calls into the FMU's binary that do no work (``fmi2SetTime``), the part of
  ``fmu_ns`` that any FMI importer pays per evaluation whatever the model;
- ``module_py_ns``: the module's ``rhs`` called from Python (for scale: the overhead the C loop removes).

``ratio = fmu_ns / module_rhs_ns``; the derivatives of the three are compared (max abs difference).
CPU time (``CLOCK_PROCESS_CPUTIME_ID``), best of 7 repeats in each of 3 alternating runs of the two harnesses.  Run from the repository root:

    PYTHONPATH=$PWD LAGRANGE_GEN_BUILD_DIR=/tmp/bench_fmu nice python benchmarks/bench_fmu_rhs_c.py

Prints JSON {model: {...}}.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "examples"))
import lagrange_gen as lg  # noqa: E402
from bench_fmu import quarter_car  # noqa: E402
from bench_runtime import rail22  # noqa: E402

#: The harness: one source, two builds.  Without LG_DIRECT it dlopens the FMU binary (argv[1]); with
#: LG_DIRECT it includes the archive's fmu_wrapper.c (for its instance layout and set-up) and is linked
#: with the bodies compiled by the module's command, and it times lg_rhs on the wrapper's context.
HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <time.h>
#include <dlfcn.h>
#ifdef LG_DIRECT
#include "fmu_wrapper.c"
#else
#include "fmi2Functions.h"
#endif

static double cpu(void) { struct timespec ts; clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts); return ts.tv_sec + 1e-9 * ts.tv_nsec; }
static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {
    (void)e; (void)n; (void)s; (void)c; fprintf(stderr, "fmu: %s\n", m); }

int main(int argc, char** argv) {
    /* argv: so guid nx n reps nin [vr value]... */
    if (argc < 7) { fprintf(stderr, "usage\n"); return 2; }
    const char* guid = argv[2];
    int nx = atoi(argv[3]); long n = atol(argv[4]); int reps = atoi(argv[5]); int nin = atoi(argv[6]);
    fmi2InstantiateTYPE* inst; fmi2SetupExperimentTYPE* setup; fmi2EnterInitializationModeTYPE* enter;
    fmi2ExitInitializationModeTYPE* exitm; fmi2EnterContinuousTimeModeTYPE* ctm; fmi2SetRealTYPE* setr;
    fmi2SetContinuousStatesTYPE* setx; fmi2GetDerivativesTYPE* getd; fmi2SetTimeTYPE* sett;
#ifdef LG_DIRECT
    inst = fmi2Instantiate; setup = fmi2SetupExperiment; enter = fmi2EnterInitializationMode;
    exitm = fmi2ExitInitializationMode; ctm = fmi2EnterContinuousTimeMode; setr = fmi2SetReal;
    setx = fmi2SetContinuousStates; getd = fmi2GetDerivatives; sett = fmi2SetTime;
#else
    void* h = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!h) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    inst = (fmi2InstantiateTYPE*)dlsym(h, "fmi2Instantiate"); setup = (fmi2SetupExperimentTYPE*)dlsym(h, "fmi2SetupExperiment");
    enter = (fmi2EnterInitializationModeTYPE*)dlsym(h, "fmi2EnterInitializationMode");
    exitm = (fmi2ExitInitializationModeTYPE*)dlsym(h, "fmi2ExitInitializationMode");
    ctm = (fmi2EnterContinuousTimeModeTYPE*)dlsym(h, "fmi2EnterContinuousTimeMode");
    setr = (fmi2SetRealTYPE*)dlsym(h, "fmi2SetReal"); sett = (fmi2SetTimeTYPE*)dlsym(h, "fmi2SetTime");
    setx = (fmi2SetContinuousStatesTYPE*)dlsym(h, "fmi2SetContinuousStates");
    getd = (fmi2GetDerivativesTYPE*)dlsym(h, "fmi2GetDerivatives");
    if (!inst || !setx || !getd) { fprintf(stderr, "dlsym failed\n"); return 2; }
#endif
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = inst("bench", fmi2ModelExchange, guid, "", &cb, fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 2; }
    setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    enter(c);
    for (int k = 0; k < nin; ++k) {
        fmi2ValueReference vr = (fmi2ValueReference)atol(argv[7 + 2 * k]); double v = atof(argv[8 + 2 * k]);
        setr(c, &vr, 1, &v);
    }
    if (exitm(c) != fmi2OK) { fprintf(stderr, "fmi2ExitInitializationMode failed\n"); return 2; }
    ctm(c);
    sett(c, 0.1);
    double* x = malloc(sizeof(double) * nx); double* xd = malloc(sizeof(double) * nx);
    for (int i = 0; i < nx; ++i) x[i] = 0.01 * sin(1.0 + i);
    double best = 1e300, sink = 0.0;
    for (int r = 0; r < reps; ++r) {
        double t0 = cpu();
        for (long k = 0; k < n; ++k) {
            x[0] += 1e-12;  /* a changing state: no call is skipped as a repeat */
#ifdef LG_DIRECT
            Inst* s = (Inst*)c;
            if (lg_rhs(&s->ctx, s->t, x, s->w, s->wd, s->wdd, xd)) { fprintf(stderr, "lg_rhs failed\n"); return 2; }
#else
            if (setx(c, x, nx) != fmi2OK || getd(c, xd, nx) != fmi2OK) { fprintf(stderr, "call failed\n"); return 2; }
#endif
            sink += xd[nx - 1];
        }
        double dt = (cpu() - t0) / n;
        if (dt < best) best = dt;
    }
    /* the floor of the FMI calls: two calls of the library per evaluation that do no work (fmi2SetTime) */
    double floor = 1e300;
    for (int r = 0; r < reps; ++r) {
        double t0 = cpu();
        for (long k = 0; k < n; ++k) { sett(c, 0.1); sett(c, 0.1); }
        double dt = (cpu() - t0) / n;
        if (dt < floor) floor = dt;
    }
    x[0] = 0.01 * sin(1.0);
#ifdef LG_DIRECT
    { Inst* s = (Inst*)c; lg_rhs(&s->ctx, s->t, x, s->w, s->wd, s->wdd, xd); }
#else
    setx(c, x, nx); getd(c, xd, nx);
#endif
    printf("{\"ns\": %.4f, \"floor_ns\": %.4f, \"sink\": %.17g, \"xd\": [", best * 1e9, floor * 1e9, sink);
    for (int i = 0; i < nx; ++i) printf("%s%.17g", i ? ", " : "", xd[i]);
    printf("]}\n");
    return 0;
}
"""


def freight():
    import freight_run as fr

    return fr.load_eom("smooth")  # the smoothed friction law, as measured (the model's default: true friction)


def _run(cmd: list[str]) -> None:
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode:
        raise RuntimeError(f"{cmd[0]} failed:\n{r.stderr[-3000:]}")


def bench(eom, n: int, reps: int = 7, rounds: int = 3) -> dict:
    from fmpy import read_model_description

    from lagrange_gen.builder.toolchain import HOT_PARTS, O0_BODY_LINES, O1_BODY_LINES, _compile_command
    from lagrange_gen.fmu import fmi_headers

    s = lg.build(eom)
    tmp = Path(tempfile.mkdtemp(prefix="bench_fmu_rhs_c_"))
    fmu = lg.export_fmu(eom, tmp / "m.fmu")
    md = read_model_description(str(fmu))
    with zipfile.ZipFile(fmu) as z:
        z.extractall(tmp / "x")
    src = tmp / "x" / "sources"
    so = next((tmp / "x" / "binaries").rglob("*.so"))
    hdr = fmi_headers()
    (tmp / "harness.c").write_text(HARNESS)
    cc = (os.environ.get("CC") or "cc").split()
    # (1) the harness of the shipped FMU binary
    _run(cc + ["-O2", f"-I{hdr}", str(tmp / "harness.c"), "-o", str(tmp / "h_fmu"), "-ldl", "-lm"])
    # (2) the bodies with the module's compile command, the wrapper included for its set-up
    comp, _ = _compile_command()
    objs = []
    for u in sorted(p.name for p in src.glob("lg_*.c")):
        part, lines = u[3:-2], (src / u).read_text().count("\n")
        level = [] if part in HOT_PARTS else ["-O0"] if lines > O0_BODY_LINES else ["-O1"] if lines > O1_BODY_LINES else []
        obj = tmp / (u[:-2] + ".o")
        _run(comp + level + [f"-I{src}", "-c", str(src / u), "-o", str(obj)])
        objs.append(str(obj))
    _run(comp + [f"-I{hdr}", f"-I{src}", "-DLG_DIRECT", str(tmp / "harness.c"), *objs, "-o", str(tmp / "h_direct"),
                 "-ldl", "-lm"])
    rng = np.random.default_rng(0)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    names = [v.name for v in md.modelVariables if v.causality == "input"]
    vals = {k: float(rng.normal() * 0.01) for k in names}
    nx = s.nx
    args = [md.guid, str(nx), str(n), str(reps), str(len(vals))] + [a for k in vals for a in (str(vr[k]), repr(vals[k]))]
    runs: dict = {}
    for _ in range(rounds):  # the two harnesses alternate, the best of each kept: a load burst on the shared host
        for key, exe in (("fmu", [str(tmp / "h_fmu"), str(so)]), ("direct", [str(tmp / "h_direct"), "-"])):
            r = subprocess.run(exe + args, capture_output=True, text=True)
            if r.returncode:
                raise RuntimeError(f"harness {key} failed: {r.stderr[-2000:]}")
            got = json.loads(r.stdout)
            if key not in runs or got["ns"] < runs[key]["ns"]:
                runs[key] = got
    # the module from Python, at the same point
    x = np.array([0.01 * np.sin(1.0 + i) for i in range(nx)])
    w = np.array([vals.get(k, 0.0) for k in s.inputs])
    wd = np.array([vals.get(k + "_dot", 0.0) for k in s.inputs])
    wdd = np.array([vals.get(k + "_ddot", 0.0) for k in s.inputs])
    mod, out, pv = s.module, np.zeros(nx), np.asarray(s.defaults, float)
    mod.rhs(0.1, x, pv, w, wd, wdd, out)
    xd_py = out.copy()
    best = 1e300
    for _ in range(reps):
        t0 = time.process_time()
        for _ in range(20000):
            mod.rhs(0.1, x, pv, w, wd, wdd, out)
        best = min(best, (time.process_time() - t0) / 20000)
    a, b = np.array(runs["fmu"]["xd"]), np.array(runs["direct"]["xd"])
    res = {"states": nx, "inputs_set": len(vals), "calls": n, "fmu_ns": round(runs["fmu"]["ns"], 1),
           "module_rhs_ns": round(runs["direct"]["ns"], 1), "ratio": round(runs["fmu"]["ns"] / runs["direct"]["ns"], 3),
           "fmi_call_floor_ns": round(runs["fmu"]["floor_ns"], 1),
           "max_abs_diff_fmu_vs_rhs": float(np.max(np.abs(a - b)))}
    res["module_py_ns"] = round(best * 1e9, 1)
    res["max_abs_diff_fmu_vs_module_py"] = float(np.max(np.abs(a - xd_py)))
    return res


def main() -> dict:
    out = {}
    for name, make, n in (("quarter_car", lambda: lg.derive(quarter_car()), 2_000_000),
                          ("rail22", lambda: lg.derive(rail22()), 500_000),
                          ("freight_18_9996", freight, 100_000)):
        out[name] = bench(make(), n)
    out["loadavg"] = os.getloadavg()
    return out


if __name__ == "__main__":
    print(json.dumps(main(), indent=1))
