"""Runtime benchmark: lagrange_gen's compiled module vs PyDy's Cython backend (and hand-written C).

Models: an n-link planar pendulum (n = 5, 10, 20; state-dependent full mass matrix) and a linear
22-DOF rail vehicle on track (body bounce/pitch/roll/bending, two bogies, four wheelsets with
roll, four rail masses; sparse K and C, eight Hertz springs, four track inputs).  For each:
derivation, generation and compile time; microseconds per right-hand-side call from Python;
wall time of a 10 s integration at rtol 1e-6, atol 1e-8 (lagrange_gen: compiled DOPRI5;
PyDy: scipy solve_ivp RK45 and LSODA), each checked against a tight-tolerance reference
(lagrange_gen DOPRI5 at rtol 1e-12, atol 1e-14).  For a linear time-invariant model (the rail
model) also lagrange_gen's exact discretisation (``method="exact"``): best of 20 cold runs (caches
cleared: eigendecomposition, matrix exponential and splines included) and of 20 warm runs; run it
with ``OPENBLAS_NUM_THREADS=1`` (BLAS threads only add overhead at these sizes on 2 cores).  For the rail model also a hand-written C
evaluation of the same equations (sparse CSR K, C), called through the same Python wrapper.

PyDy is optional (``pip install pydy``); without it its columns are null.
Run: ``python benchmarks/bench_runtime.py [--n 5 10 20] [--no-pydy] [--freight] [--cold-translation]``;
prints one JSON document, with a ``targets`` section (issue 16 items 1 and 2): lagrange_gen's
generate + compile (``lg_generate_compile_s``) at or below PyDy's on every model, the 20-link pendulum
under 20 s, and with ``--freight`` the freight car's cold CLI build under 3 s and its CLI cache hit
under 0.5 s (wall seconds of the whole ``python -m lagrange_gen`` process).

The Cython module (integrators, exact discretisation, Python API) is the same for every model of
one feature set (inputs or none, Jacobian or none): its translation and compiled object are kept
in the translation cache ``$LAGRANGE_GEN_CACHE_DIR`` (``~/.cache/lagrange_gen``) and shared.
Without options the user's cache is used.  ``--cold-translation`` measures two figures per model,
both reported and checked:

- ``lg_generate_compile_s_empty_cache``: the build with a new, empty cache of its own (Cython's
  translation and the module's compile included: a first build on a new machine);
- ``lg_generate_compile_s_installed``: the build (``force=True``) with a cache filled once at the
  start by ``python -m lagrange_gen warm`` (``lagrange_gen.builder.warm``; its own cost is reported as
  ``warm``): the figure of an installation that ran ``warm`` once.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np
import sympy as sp

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import lagrange_gen as lg  # noqa: E402
from lagrange_gen.runtime import lti as _lti  # noqa: E402
from lagrange_gen.derivation.reduce import numeric_matrix  # noqa: E402
from lagrange_gen.runtime.simulate import spline_coefficients  # noqa: E402

RTOL, ATOL, T_END = 1e-6, 1e-8, 10.0
N_EXACT = 20  # best of N cold and N warm runs of method="exact"


# ------------------------------------------------------------------ models

def _forget_caches(s) -> None:
    """Drop what the runtime keeps for system ``s`` (input splines, exact-method matrices, scratch)."""
    from lagrange_gen.runtime import lti, simulate as runtime

    runtime.run_cache(s).splines = None
    lti._LTI.clear(s)
    lti.SCRATCH.clear(s)


def lti_cache(s):
    from lagrange_gen.runtime.lti import lti_cache as _lti_cache

    return _lti_cache(s)

def pendulum(n: int) -> lg.Model:
    """Planar n-link pendulum of point masses, absolute link angles."""
    m = lg.Model(f"bench_pendulum{n}")
    t = m.t
    g = m.parameter("g", 9.81)
    ths = m.coordinates([f"th{i}" for i in range(n)])
    ms = m.parameters(**{f"m{i}": 1.0 for i in range(n)})
    ls = m.parameters(**{f"l{i}": 1.0 for i in range(n)})
    x = y = T = V = sp.S.Zero
    for th, mi, li in zip(ths, ms, ls):
        x, y = x + li * sp.sin(th), y - li * sp.cos(th)
        T += mi * (x.diff(t) ** 2 + y.diff(t) ** 2) / 2
        V += mi * g * y
    m.kinetic_energy = T
    m.potential_energy = V
    return m


def rail22() -> lg.Model:
    """Linear 22-DOF vertical/roll rail vehicle on a discretely supported track."""
    m = lg.Model("bench_rail22")
    t = m.t
    mc, Jcp, Jcr, me, ke, ce = m.parameters(mc=32000.0, Jcp=1.9e6, Jcr=5.0e4, me=8000.0, ke=8.0e7, ce=4.0e4)
    mb, Jbp, Jbr, mw, Jwr, mr = m.parameters(mb=2600.0, Jbp=1500.0, Jbr=1900.0, mw=1800.0, Jwr=700.0, mr=250.0)
    ks, cs, kp, cp, kh, kpad, cpad = m.parameters(ks=3.0e5, cs=2.0e4, kp=1.2e6, cp=1.0e4, kh=1.2e9, kpad=1.5e8, cpad=1.0e5)
    lc, lb, bs, bp, sb = m.parameters(lc=9.5, lb=1.25, bs=1.0, bp=1.0, sb=-0.6)
    zc, thc, phc, eta = m.coordinates("z_c th_c ph_c eta")
    bog = [m.coordinates(f"z_b{i} th_b{i} ph_b{i}") for i in (1, 2)]
    ws = [m.coordinates(f"z_w{j} ph_w{j}") for j in (1, 2, 3, 4)]
    rails = m.coordinates("z_r1 z_r2 z_r3 z_r4")
    w = m.inputs("w1 w2 w3 w4")
    T = mc * zc.diff(t) ** 2 + Jcp * thc.diff(t) ** 2 + Jcr * phc.diff(t) ** 2 + me * eta.diff(t) ** 2
    for zb, thb, phb in bog:
        T += mb * zb.diff(t) ** 2 + Jbp * thb.diff(t) ** 2 + Jbr * phb.diff(t) ** 2
    for zw, phw in ws:
        T += mw * zw.diff(t) ** 2 + Jwr * phw.diff(t) ** 2
    for zr in rails:
        T += mr * zr.diff(t) ** 2
    m.kinetic_energy = T / 2
    m.element("bending", eta, stiffness=ke, damping=ce)
    for i, (zb, thb, phb) in enumerate(bog):
        xb = lc if i == 0 else -lc
        for s, side in ((1, "l"), (-1, "r")):
            m.element(f"sec{i + 1}{side}", zc + xb * thc + s * bs * phc + sb * eta - (zb + s * bs * phb), stiffness=ks, damping=cs)
        for k in range(2):
            zw, phw = ws[2 * i + k]
            xw = lb if k == 0 else -lb
            for s, side in ((1, "l"), (-1, "r")):
                m.element(f"pri{2 * i + k + 1}{side}", zb + xw * thb + s * bp * phb - (zw + s * bp * phw), stiffness=kp, damping=cp)
    for j, ((zw, phw), zr) in enumerate(zip(ws, rails)):
        for s, side in ((1, "l"), (-1, "r")):
            m.element(f"hertz{j + 1}{side}", zw + s * bp * phw - zr - w[j], stiffness=kh)
        m.element(f"pad{j + 1}", zr, stiffness=kpad, damping=cpad)
    m.output("acc_body", zc.diff(t, 2))
    return m


def track_inputs(t: np.ndarray, nw: int) -> dict:
    """Vertical track irregularity under each wheelset: one profile, delayed per axle (V = 30 m/s)."""
    rng = np.random.default_rng(2)
    f = np.linspace(0.5, 20.0, 40)
    amp = 1e-3 / f
    ph = rng.uniform(0, 2 * np.pi, f.size)
    delays = np.array([0.0, 2.5, 19.0, 21.5])[:nw] / 30.0
    out = {}
    for j in range(nw):
        tt = np.maximum(t - delays[j], 0.0)[:, None]
        out[f"w{j + 1}"] = (amp * np.sin(2 * np.pi * f * tt + ph)).sum(axis=1) * np.minimum(1.0, tt[:, 0] / 0.5)
    return out


# ------------------------------------------------------------------ PyDy
def pydy_rhs(eom, solver: str = "numpy"):
    """PyDy's Cython ODE function for the same equations (q' = u)."""
    from pydy.codegen.ode_function_generators import generate_ode_function
    from sympy.physics.vector import dynamicsymbols

    qs = [dynamicsymbols(f"q{i}") for i in range(eom.n)]
    us = [dynamicsymbols(f"u{i}") for i in range(eom.n)]
    wf = [dynamicsymbols(f"w{i}") for i in range(len(eom.ws))]
    wdf = [dynamicsymbols(f"wd{i}") for i in range(len(eom.ws))]
    sub = dict(zip(eom.qs, qs)) | dict(zip(eom.us, us)) | dict(zip(eom.ws, wf)) | dict(zip(eom.wds, wdf))
    M = eom.mass.xreplace(sub)
    f = eom.forcing.xreplace(sub)
    used = set().union(*(e.free_symbols for e in f)) if eom.ws else set()
    spec = [s for s in wf + wdf]
    kw = dict(mass_matrix=M, coordinate_derivatives=sp.Matrix(us), specifieds=spec or None, generator="cython",
              linear_sys_solver=solver)
    t0 = time.perf_counter()
    fun = generate_ode_function(f, qs, us, list(eom.params), **kw)
    del used
    return fun, time.perf_counter() - t0


# ------------------------------------------------------------------ hand-written C (rail model)
HAND_PYX = r'''
# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True
from cpython.buffer cimport PyObject_GetBuffer, PyBuffer_Release, PyBUF_C_CONTIGUOUS, PyBUF_FORMAT, PyBUF_WRITABLE
cdef extern from *:
    """
    /* hand-written: x' = [u, Minv (-K q - C u + B0 w + B1 w')], K, C, B0, B1 in CSR */
    static void hand_rhs(int n, const double* x, const double* w, const double* wd, const double* minv,
                         const int* kp, const int* ki, const double* kv, const int* cp, const int* ci,
                         const double* cv, const int* bp, const int* bi, const double* b0, const double* b1,
                         double* xd) {
        const double* q = x; const double* u = x + n;
        for (int i = 0; i < n; ++i) {
            double s = 0.0;
            for (int k = kp[i]; k < kp[i + 1]; ++k) s -= kv[k] * q[ki[k]];
            for (int k = cp[i]; k < cp[i + 1]; ++k) s -= cv[k] * u[ci[k]];
            for (int k = bp[i]; k < bp[i + 1]; ++k) s += b0[k] * w[bi[k]] + b1[k] * wd[bi[k]];
            xd[i] = u[i];
            xd[n + i] = s * minv[i];
        }
    }
    """
    void hand_rhs(int n, const double* x, const double* w, const double* wd, const double* minv,
                  const int* kp, const int* ki, const double* kv, const int* cp, const int* ci,
                  const double* cv, const int* bp, const int* bi, const double* b0, const double* b1,
                  double* xd) nogil

cdef int N = 0
cdef double[:] MINV, KV, CV, B0, B1
cdef int[:] KP, KI, CP, CI, BP, BI

def setup(int n, minv, kp, ki, kv, cp, ci, cv, bp, bi, b0, b1):
    global N, MINV, KP, KI, KV, CP, CI, CV, BP, BI, B0, B1
    N = n; MINV = minv; KP = kp; KI = ki; KV = kv; CP = cp; CI = ci; CV = cv; BP = bp; BI = bi; B0 = b0; B1 = b1

def rhs(double t, x, p, w, wd, wdd, out):
    cdef Py_buffer b[6]
    PyObject_GetBuffer(x, &b[0], PyBUF_C_CONTIGUOUS | PyBUF_FORMAT)
    PyObject_GetBuffer(p, &b[1], PyBUF_C_CONTIGUOUS | PyBUF_FORMAT)
    PyObject_GetBuffer(w, &b[2], PyBUF_C_CONTIGUOUS | PyBUF_FORMAT)
    PyObject_GetBuffer(wd, &b[3], PyBUF_C_CONTIGUOUS | PyBUF_FORMAT)
    PyObject_GetBuffer(wdd, &b[4], PyBUF_C_CONTIGUOUS | PyBUF_FORMAT)
    PyObject_GetBuffer(out, &b[5], PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | PyBUF_WRITABLE)
    hand_rhs(N, <double*>b[0].buf, <double*>b[2].buf, <double*>b[3].buf, &MINV[0], &KP[0], &KI[0], &KV[0],
             &CP[0], &CI[0], &CV[0], &BP[0], &BI[0], &B0[0], &B1[0], <double*>b[5].buf)
    for i in range(6):
        PyBuffer_Release(&b[i])
    return out
'''


def hand_c_module(eom):
    """Compile the hand-written C evaluation of a linear EOM (M diagonal, sparse K, C)."""
    import importlib.util

    from Cython.Build import cythonize
    from setuptools import Distribution, Extension
    from setuptools.command.build_ext import build_ext

    d = Path(tempfile.mkdtemp(prefix="lg_hand_"))
    (d / "hand_rhs.pyx").write_text(HAND_PYX)
    exts = cythonize([Extension("hand_rhs", [str(d / "hand_rhs.pyx")], extra_compile_args=["-O3"])], quiet=True)
    cmd = build_ext(Distribution({"ext_modules": exts}))
    cmd.build_lib, cmd.build_temp = str(d), str(d / "obj")
    cmd.ensure_finalized()
    cmd.run()
    spec = importlib.util.spec_from_file_location("hand_rhs", cmd.get_ext_fullpath("hand_rhs"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    n = eom.n
    M = numeric_matrix(eom, eom.M)
    K = numeric_matrix(eom, eom.K)
    C = numeric_matrix(eom, eom.C)
    B0 = numeric_matrix(eom, eom.forcing.jacobian(eom.ws))
    B1 = numeric_matrix(eom, eom.forcing.jacobian(eom.wds))
    assert np.allclose(M, np.diag(np.diag(M)))

    def csr(A, B=None):
        mask = (A != 0) if B is None else ((A != 0) | (B != 0))
        ptr = np.concatenate([[0], np.cumsum(mask.sum(axis=1))]).astype(np.intc)
        idx = np.nonzero(mask)[1].astype(np.intc)
        return ptr, idx, A[mask].astype(float), (None if B is None else B[mask].astype(float))

    kp, ki, kv, _ = csr(K)
    cp, ci, cv, _ = csr(C)
    bp, bi, b0, b1 = csr(B0, B1)
    mod.setup(n, 1.0 / np.diag(M), kp, ki, kv, cp, ci, cv, bp, bi, b0, b1)
    return mod


# ------------------------------------------------------------------ measurements
def cpu_now() -> float:
    """CPU seconds of this process and its finished children (the compilers): robust to a loaded host."""
    import resource

    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def per_call_us(fun, args, number=20000) -> float:
    fun(*args)
    best = min(timeit.repeat(lambda: fun(*args), number=number, repeat=5))
    return best / number * 1e6


def _timed_build(eom, cache: str | None) -> tuple[object, dict]:
    """``lg.build(eom, force=True)`` with the translation cache ``cache`` (None: as set); its figures."""
    old = os.environ.get("LAGRANGE_GEN_CACHE_DIR")
    if cache is not None:
        os.environ["LAGRANGE_GEN_CACHE_DIR"] = cache
    try:
        c0 = cpu_now()
        s = lg.build(eom, force=True)
        cpu = cpu_now() - c0
    finally:
        if cache is not None:
            if old is None:
                os.environ.pop("LAGRANGE_GEN_CACHE_DIR", None)
            else:
                os.environ["LAGRANGE_GEN_CACHE_DIR"] = old
    return s, {"generate_s": s.timings["generate"], "compile_s": s.timings["compile"],
               "generate_compile_s": s.timings["generate"] + s.timings["compile"], "build_cpu_s": cpu,
               "cython_s": s.timings.get("cython"), "cc_cpu_s": s.timings.get("cc_cpu"),
               "wrapper_cc_cpu_s": s.timings.get("wrapper_cc_cpu"), "load_avg": os.getloadavg()[0]}


def bench_model(model_fn, y0_fn, inputs_fn, use_pydy: bool, hand: bool = False, pydy_sym: bool = False,
                warmed_cache: str | None = None) -> dict:
    """One model's figures; with ``warmed_cache``, built twice: with an empty cache, then with that one."""
    out: dict = {}
    t0 = time.perf_counter()
    eom = lg.derive(model_fn())
    out["derive_s"] = time.perf_counter() - t0
    builds = {}
    if warmed_cache is not None:
        s, builds["empty_cache"] = _timed_build(eom, tempfile.mkdtemp(prefix="lg_bench_tcache_"))
        s, builds["installed"] = _timed_build(eom, warmed_cache)
        first = builds["empty_cache"]
    else:
        s, first = _timed_build(eom, None)
    out["lg_build_cpu_s"] = first["build_cpu_s"]
    out.update(model=eom.name, dof=s.nf, half_dof=s.nh, ops_before=s.ops_before, ops_after=s.ops_after,
               generate_s=first["generate_s"], compile_s=first["compile_s"], mass_kind=s.info["mass_kind"],
               lg_generate_compile_s=first["generate_compile_s"],
               lg_cython_s=first["cython_s"], lg_cc_cpu_s=first["cc_cpu_s"], load_avg_build=first["load_avg"])
    for mode, b in builds.items():
        out[f"lg_generate_compile_s_{mode}"] = b["generate_compile_s"]
        out[f"lg_build_{mode}"] = b
    t = np.linspace(0.0, T_END, int(T_END * 1000) + 1)
    inputs = inputs_fn(t)
    nw = len(s.inputs)
    rng = np.random.default_rng(0)
    x = rng.normal(size=s.nx) * 0.01
    w = np.ascontiguousarray([inputs[k][100] for k in s.inputs]) if nw else np.zeros(0)
    z = np.zeros(nw)
    buf = np.empty(s.nx)
    p = s.defaults
    out["lg_rhs_us"] = per_call_us(s.module.rhs, (0.1, x, p, w, z, z, buf))
    y0 = y0_fn(s)
    ref = lg.simulate(s, t, inputs=inputs, y0=y0, rtol=1e-12, atol=1e-14)
    scale = np.max(np.abs(ref.q))
    lg.simulate(s, t, inputs=inputs, y0=y0, rtol=RTOL, atol=ATOL)  # warm (splines, imports)
    _forget_caches(s)
    t1 = time.perf_counter()
    r = lg.simulate(s, t, inputs=inputs, y0=y0, rtol=RTOL, atol=ATOL)
    out["lg_sim_s"] = time.perf_counter() - t1
    out["lg_sim_steps"] = r.stats["nsteps"]
    out["lg_sim_err"] = float(np.max(np.abs(r.q - ref.q)) / scale)
    out["lg_realtime_factor"] = T_END / out["lg_sim_s"]
    if eom.is_linear():
        out.update(_bench_exact(s, t, inputs, y0, ref, scale))
    if hand:
        h = hand_c_module(eom)
        hb = np.empty(s.nx)
        wd = rng.normal(size=nw)
        a = s.module.rhs(0.1, x, p, w, wd, z)
        b = h.rhs(0.1, x, p, w, wd, z, hb)
        out["hand_c_max_rel_diff"] = float(np.max(np.abs(a - b)) / np.max(np.abs(a)))
        out["hand_c_rhs_us"] = per_call_us(h.rhs, (0.1, x, p, w, z, z, hb))
        out["lg_over_hand_c"] = out["lg_rhs_us"] / out["hand_c_rhs_us"]
    if use_pydy:
        out.update(_bench_pydy(eom, s, t, inputs, y0, ref, scale, x, w, "numpy"))
        if pydy_sym:
            sym = _bench_pydy(eom, s, t, inputs, y0, ref, scale, x, w, "sympy", integrate=False)
            out.update({k.replace("pydy_", "pydy_symsolve_"): v for k, v in sym.items()})
    return out


def _bench_exact(s, t, inputs, y0, ref, scale) -> dict:
    """method="exact" (LTI discretisation): cold (expm and splines included) and warm (cached) runs."""
    out: dict = {}
    lg.simulate(s, t, inputs=inputs, y0=y0, method="exact")  # symbolic LTI check (cached on the EOM), imports
    cold = []
    for _ in range(N_EXACT):
        _forget_caches(s)
        t1 = time.perf_counter()
        r = lg.simulate(s, t, inputs=inputs, y0=y0, method="exact")
        cold.append(time.perf_counter() - t1)
    warm = []
    for _ in range(N_EXACT):
        t1 = time.perf_counter()
        lg.simulate(s, t, inputs=inputs, y0=y0, method="exact")
        warm.append(time.perf_counter() - t1)
    L = _lti.lti_matrices(s)
    _forget_caches(s)
    t1 = time.perf_counter()
    _lti._lti_step_matrices(L, float(t[1] - t[0]))
    out["lg_exact_expm_s"] = time.perf_counter() - t1
    out["lg_exact_s"] = min(cold)
    out["lg_exact_warm_s"] = min(warm)
    out["lg_exact_err"] = float(np.max(np.abs(r.q - ref.q)) / scale)
    out["lg_exact_realtime_factor"] = T_END / out["lg_exact_s"]
    out["lg_exact_block_size"] = s.nx + 4 * len(s.inputs) + 1
    lg.simulate(s, t, inputs=inputs, y0=y0, method="exact")
    out["lg_exact_recursion"] = "modal" if lti_cache(s).modal not in (None, False) else "dense"
    out["lg_exact_runs"] = N_EXACT
    out["openblas_num_threads"] = os.environ.get("OPENBLAS_NUM_THREADS")
    return out


def _bench_pydy(eom, s, t, inputs, y0, ref, scale, x, w, solver, integrate=True) -> dict:
    from scipy.integrate import solve_ivp
    from scipy.interpolate import CubicSpline

    out: dict = {}
    c0 = cpu_now()
    fun, tg = pydy_rhs(eom, solver)
    out["pydy_generate_compile_s"] = tg
    out["pydy_generate_compile_cpu_s"] = cpu_now() - c0
    p = s.defaults
    nw = len(s.inputs)
    r0 = np.concatenate([w, np.zeros(nw)]) if nw else None
    args = (x, 0.1, r0, p) if nw else (x, 0.1, p)
    out["pydy_rhs_us"] = per_call_us(fun, args, number=5000)
    a = fun(*args)
    b = s.module.rhs(0.1, x, p, w, np.zeros(nw), np.zeros(nw))
    out["pydy_max_rel_diff"] = float(np.max(np.abs(a - b)) / np.max(np.abs(b)))
    if not integrate:
        return out
    if nw:
        cs = CubicSpline(t, np.column_stack([inputs[k] for k in s.inputs]), axis=0)
        dcs = cs.derivative()

        def rf(xx, tt):
            return np.concatenate([cs(tt), dcs(tt)])

        def f(tt, xx):
            return fun(xx, tt, rf, p)
    else:
        def f(tt, xx):
            return fun(xx, tt, p)
    x0 = np.asarray(y0, dtype=float)
    for method in ("RK45", "LSODA"):
        t1 = time.perf_counter()
        sol = solve_ivp(f, (t[0], t[-1]), x0, t_eval=t, method=method, rtol=RTOL, atol=ATOL)
        el = time.perf_counter() - t1
        key = method.lower()
        out[f"pydy_{key}_s"] = el
        out[f"pydy_{key}_err"] = float(np.max(np.abs(sol.y[: s.n] - ref.q)) / scale) if sol.success else None
        out[f"pydy_{key}_nfev"] = int(sol.nfev)
    return out


def targets(res: dict) -> dict:
    """Issue 16, items 1 and 2: each figure against its target (None where not measured)."""
    out: dict = {}
    for m in res["models"]:
        lg_s, py_s = m.get("lg_generate_compile_s"), m.get("pydy_generate_compile_s")
        row = out[m["model"]] = {"lg_generate_compile_s": lg_s, "pydy_generate_compile_s": py_s,
                                 "at_or_below_pydy": None if py_s is None else lg_s <= py_s,
                                 "lg_build_cpu_s": m.get("lg_build_cpu_s"), "pydy_cpu_s": m.get("pydy_generate_compile_cpu_s")}
        for mode in ("empty_cache", "installed"):
            v = m.get(f"lg_generate_compile_s_{mode}")
            if v is not None:
                row[f"lg_generate_compile_s_{mode}"] = v
                row[f"at_or_below_pydy_{mode}"] = None if py_s is None else v <= py_s
                if m["model"] == "bench_pendulum20":
                    row[f"under_20_s_{mode}"] = v < 20.0
        if m["model"] == "bench_pendulum20":
            row["under_20_s"] = lg_s < 20.0
    f = res.get("freight_cli")
    if f:
        out["freight_cold_build_under_3_s"] = f["cold_wall_s"] < 3.0
        if f.get("installed_wall_s") is not None:
            out["freight_installed_build_under_3_s"] = f["installed_wall_s"] < 3.0
        out["freight_cli_cache_hit_under_0_5_s"] = f["hit_wall_s"] < 0.5
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="*", default=[5, 10, 20], help="pendulum sizes")
    ap.add_argument("--no-pydy", action="store_true", help="skip PyDy")
    ap.add_argument("--no-rail", action="store_true", help="skip the rail model")
    ap.add_argument("--freight", action="store_true", help="also the freight car's cold CLI build and CLI cache hit")
    ap.add_argument("--cold-translation", action="store_true",
                    help="build each model twice: with a new empty translation cache (a first build on a new machine) "
                         "and with a cache warmed once by `python -m lagrange_gen warm` (an installed runtime)")
    args = ap.parse_args(argv)
    os.environ.setdefault("LAGRANGE_GEN_BUILD_DIR", tempfile.mkdtemp(prefix="lg_bench_"))
    warmed, warm_rec = None, None
    if args.cold_translation:
        from lagrange_gen.builder.warm import warm

        warmed = tempfile.mkdtemp(prefix="lg_bench_warmed_")
        os.environ["LAGRANGE_GEN_CACHE_DIR"] = warmed
        c0, t0 = cpu_now(), time.perf_counter()
        rows = warm()
        warm_rec = {"wall_s": time.perf_counter() - t0, "cpu_s": cpu_now() - c0, "feature_sets": rows,
                    "load_avg": os.getloadavg()[0]}
    use_pydy = not args.no_pydy
    if use_pydy:
        try:
            import pydy  # noqa: F401
        except ImportError:
            use_pydy = False
    res = {"machine": {"python": sys.version.split()[0], "cpus": os.cpu_count(), "load_avg_start": os.getloadavg()},
           "pydy": use_pydy,
           "rtol": RTOL, "atol": ATOL, "t_end": T_END, "warm": warm_rec, "models": []}
    for n in args.n:
        res["models"].append(bench_model(lambda n=n: pendulum(n), lambda s: np.r_[np.full(s.n, 0.1), np.zeros(s.n)],
                                         lambda t: {}, use_pydy, warmed_cache=warmed))
        print(json.dumps(res["models"][-1]), file=sys.stderr)
    if not args.no_rail:
        res["models"].append(bench_model(rail22, lambda s: np.zeros(2 * s.n), lambda t: track_inputs(t, 4), use_pydy,
                                         hand=True, pydy_sym=use_pydy, warmed_cache=warmed))
    if args.freight:
        from bench_scale import freight_cli

        res["freight_cli"] = freight_cli(runs=3, installed_cache=warmed)
    res["targets"] = targets(res)
    res["machine"]["load_avg_end"] = os.getloadavg()
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
