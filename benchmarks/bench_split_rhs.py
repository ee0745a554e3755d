"""A/B of the split right-hand side (``codegen.sections.split_rhs``): build time and CPU microseconds per
``module.rhs`` call, split against unsplit, in one process tree.

    PYTHONPATH=$PWD python benchmarks/bench_split_rhs.py split|whole MODEL [MODEL ...]

MODEL: a pendulum size (``20``) or ``freight`` (examples/freight_18_9996.py).  ``whole`` sets
``SPLIT_RHS_LINES`` out of reach (the unsplit body of before the split).  Use a separate, empty
``LAGRANGE_GEN_BUILD_DIR`` per variant (the module's content key does not see the setting) and run
the two variants alternately.  Prints one JSON line per model: build wall and CPU seconds, the gcc
CPU seconds of ``lg_rhs.c``, rhs us (CPU, best of 7 x 2000 calls), the sha256 of x' at a random state
(equal for the two variants: the results are the same bit for bit), the load average.
"""
import hashlib, json, os, sys, time
from pathlib import Path

root = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(root), str(root / "benchmarks")]
import numpy as np
import lagrange_gen as lg
from lagrange_gen.codegen import sections


def model(which: str):
    if which == "freight":
        from lagrange_gen.definition.loader import load_model
        return load_model(str(root / "examples" / "freight_18_9996.py"))
    from models import n_link_pendulum
    return n_link_pendulum(int(which))


def main() -> None:
    variant, names = sys.argv[1], sys.argv[2:]
    if variant == "whole":
        sections.SPLIT_RHS_LINES = 10 ** 9
    for which in names:
        eom = lg.derive(model(which))
        t0, c0 = time.perf_counter(), time.process_time()
        ch0 = os.times().children_user + os.times().children_system
        s = lg.build(eom, force=True)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        gcc = os.times().children_user + os.times().children_system - ch0
        rng = np.random.default_rng(0)
        x = rng.normal(size=s.nx) * 0.3
        nw = len(s.inputs)
        w = np.full(nw, 0.01)
        z = np.zeros(nw)
        buf = np.empty(s.nx)
        f, args = s.module.rhs, (0.1, x, s.defaults, w, z, z, buf)

        def cpu_us(n: int = 2000) -> float:
            t1 = time.process_time()
            for _ in range(n):
                f(*args)
            return (time.process_time() - t1) / n * 1e6
        us = min(cpu_us() for _ in range(7))
        f(*args)
        print(json.dumps(dict(variant=variant, model=which, build_wall=round(wall, 2), build_cpu=round(cpu, 2),
                              gcc_cpu=round(gcc, 2), rhs_us=round(us, 3),
                              xd=hashlib.sha256(np.ascontiguousarray(buf).tobytes()).hexdigest()[:16],
                              load=os.getloadavg()[0])), flush=True)


if __name__ == "__main__":
    main()
