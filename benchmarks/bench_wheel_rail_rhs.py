"""One right-hand side of the freight car on S1002/UIC60 tables against the conicity law (issue 29, item 7); JSON out.

The cost of ``module.rhs`` called from Python (CPU time, ``time.process_time``; best of
``--rounds`` rounds that alternate the variants, as the machine's load drifts) at two sets of
states: ``random`` (``--n`` states, every state uniform in +-2e-3 m, m/s, rad: the wheels spread
over the tread, the contact jumps at +-0.209 mm and the transfer bands) and ``bench_state`` (every
coordinate 1e-3, the state of ``bench_wheel_rail.py``'s "one rhs call").  Variants: the conicity
car (``examples/freight_18_9996.py``, the smoothed friction as in ``bench_wheel_rail.py``) and
its table version (``WHEEL_RAIL = "profiles"``); ``--before PATH`` adds the compiled module of an
earlier build of the table version (its ``.so``; loaded by path) and reports the largest
difference of its right-hand side from this build's at ``--n`` random states (relative to the
largest component of each).

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_wheel_rail_rhs.py [--n N] [--rounds R]
[--before SO] [--out FILE]``.
"""
from __future__ import annotations

import argparse
import importlib.machinery
import importlib.util
import runpy
import time
from pathlib import Path

import numpy as np

import lagrange_gen as lg
from _report import emit  # noqa: E402

MODEL = Path(__file__).resolve().parent.parent / "examples" / "freight_18_9996.py"


def build(glob: dict):
    """The compiled module of the freight car with the model file's globals ``glob``."""
    model = runpy.run_path(str(MODEL), init_globals={"FRICTION": "smooth", **glob})["model"]
    return lg.build(lg.derive(model)).module


def load(path: Path):
    """A compiled module loaded from its file (an earlier build)."""
    name = path.name.split(".")[0]
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    mod = importlib.util.module_from_spec(importlib.util.spec_from_file_location(name, str(path), loader=loader))
    loader.exec_module(mod)
    return mod


def cost(mod, X: np.ndarray, rounds: int = 3) -> float:
    """Seconds of CPU per ``rhs`` call over the states ``X`` (best of ``rounds``)."""
    p, w = np.array(mod.DEFAULTS), np.zeros(mod.NW)
    best = np.inf
    for _ in range(rounds):
        t0 = time.process_time()
        for x in X:
            mod.rhs(0.0, x, p, w, w, w)
        best = min(best, (time.process_time() - t0) / len(X))
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4000, help="random states (default 4000)")
    ap.add_argument("--rounds", type=int, default=7, help="alternated rounds (default 7)")
    ap.add_argument("--before", type=Path, default=None, help="compiled module of an earlier table build")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    if args.n < 1 or args.rounds < 1:
        ap.error("--n and --rounds must be >= 1")
    mods = {"conicity": build({}), "tables": build({"WHEEL_RAIL": "profiles"})}
    if args.before is not None:
        if not args.before.is_file():
            ap.error(f"--before: no file {args.before}")
        mods["tables_before"] = load(args.before)
    nx = mods["conicity"].NX
    sets = {"random": np.random.default_rng(1).uniform(-2e-3, 2e-3, (args.n, nx)),
            "bench_state": np.tile(np.r_[np.full(len(mods["conicity"].COORDINATES), 1e-3),
                                         np.zeros(nx - len(mods["conicity"].COORDINATES))], (args.n, 1))}
    best = {k: {s: np.inf for s in sets} for k in mods}
    for _ in range(args.rounds):
        for k, m in mods.items():
            for s, X in sets.items():
                best[k][s] = min(best[k][s], cost(m, X))
    out: dict = {"what": __doc__.splitlines()[0], "n": args.n, "rounds": args.rounds,
                 "rhs_us": {k: {s: round(v * 1e6, 4) for s, v in d.items()} for k, d in best.items()},
                 "ratio_to_conicity": {k: {s: round(best[k][s] / best["conicity"][s], 3) for s in sets}
                                       for k in mods if k != "conicity"}}
    if "tables_before" in mods:
        new, old = mods["tables"], mods["tables_before"]
        p, w = np.array(new.DEFAULTS), np.zeros(new.NW)
        worst = 0.0
        for x in np.random.default_rng(3).uniform(-8e-3, 8e-3, (args.n, nx)):
            a, b = np.asarray(new.rhs(0.0, x, p, w, w, w)), np.asarray(old.rhs(0.0, x, p, w, w, w))
            ok = np.isfinite(b)
            if not np.array_equal(np.isfinite(a), ok):
                raise SystemExit("the two builds' right-hand sides differ in where they are finite")
            if ok.any():
                worst = max(worst, float(np.max(np.abs(a[ok] - b[ok])) / np.max(np.abs(b[ok]))))
        out["before_module"] = str(args.before)
        out["max_rel_difference_to_before"] = float("%.3g" % worst)
    emit(out, args.out, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
