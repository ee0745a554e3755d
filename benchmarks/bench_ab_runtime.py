"""A/B of the runtime on two source trees: CPU microseconds per `module.rhs` call and CPU milliseconds

of a 10 s DOPRI5 run (rtol 1e-6, atol 1e-8), best of 7, for the 5-link pendulum and the 22-DOF rail model
of `bench_runtime.py`.  CPU time (`time.process_time`) is far less distorted by a loaded host than wall time.
Run it alternately on each tree, each with its own build folder, e.g.

    LAGRANGE_GEN_BUILD_DIR=/tmp/ab_main PYTHONPATH=/work/main python benchmarks/bench_ab_runtime.py /work/main
    LAGRANGE_GEN_BUILD_DIR=/tmp/ab_new PYTHONPATH=$PWD python benchmarks/bench_ab_runtime.py $PWD

Prints the tree, JSON {model: [rhs us, 10 s run ms]} and the load average.
"""
import sys, os, time, json, timeit
root = sys.argv[1]; sys.path.insert(0, root); sys.path.insert(0, root + "/benchmarks")
import numpy as np
import lagrange_gen as lg
from bench_runtime import pendulum, rail22, track_inputs, per_call_us
out = {}
for name, fn in (("p5", lambda: pendulum(5)), ("rail", rail22)):
    s = lg.build(lg.derive(fn()))
    t = np.linspace(0, 10, 10001)
    inputs = track_inputs(t, 4) if name == "rail" else {}
    rng = np.random.default_rng(0); x = rng.normal(size=s.nx) * 0.01
    nw = len(s.inputs); w = np.ascontiguousarray([inputs[k][100] for k in s.inputs]) if nw else np.zeros(0); z = np.zeros(nw)
    buf = np.empty(s.nx)
    f = s.module.rhs; args = (0.1, x, s.defaults, w, z, z, buf)
    def cpu_us(n=20000):
        t0 = time.process_time()
        for _ in range(n): f(*args)
        return (time.process_time() - t0) / n * 1e6
    us = min(cpu_us() for _ in range(7))
    y0 = np.r_[np.full(s.n, 0.1), np.zeros(s.n)] if name == "p5" else np.zeros(2 * s.n)
    lg.simulate(s, t, inputs=inputs, y0=y0, rtol=1e-6, atol=1e-8)
    best = min((lambda: (lambda t0: (lg.simulate(s, t, inputs=inputs, y0=y0, rtol=1e-6, atol=1e-8), time.process_time() - t0)[1])(time.process_time()))() for _ in range(7))
    out[name] = (round(us, 3), round(best * 1e3, 2))
print(root, json.dumps(out), os.getloadavg()[0])
