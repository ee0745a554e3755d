"""A/B of the compiled integrators on two source trees: are the results and counters bit-identical?

For a moved or rewritten integrator core (e.g. templates/integrator_core.c.j2).  Runs five test models
(quarter car, double pendulum, half DOF, a contact with switching relations, a chain) with rk4,
dopri5 (two tolerances), rosenbrock and rosw, each input as spline, zoh and foh, and stores the states
and the counters (steps, evaluations, Jacobians, rejections, events).  Run once per tree, each with
its own build folder, then compare:

    LAGRANGE_GEN_BUILD_DIR=/tmp/ab_a PYTHONPATH=/work/main python benchmarks/bench_core_ab.py run /work/main a.pkl
    LAGRANGE_GEN_BUILD_DIR=/tmp/ab_b PYTHONPATH=$PWD python benchmarks/bench_core_ab.py run $PWD b.pkl
    python benchmarks/bench_core_ab.py compare a.pkl b.pkl

``compare`` prints JSON: the number of cases, how many have identical counters, the largest state
difference relative to the state's size, and the cases that differ.  Set
``LAGRANGE_GEN_INLINE_RHS_LINES=0`` on both runs for the shared-object path (no right-hand side
compiled into the module's unit).
"""
from __future__ import annotations

import json
import pickle
import sys


def run(root: str, out: str) -> None:
    sys.path.insert(0, root)
    sys.path.insert(0, root + "/tests")
    import numpy as np

    import conftest as cf
    import lagrange_gen as lg

    models = {"quarter_car": cf.quarter_car_model, "double_pendulum": cf.double_pendulum_model,
              "half_dof": cf.half_dof_model, "contact": cf.contact_model, "chain": cf.chain_model}
    runs = (("dopri5", {}), ("rk4", {"dt": 1e-3}), ("dopri5", {"rtol": 1e-9, "atol": 1e-11}), ("rosenbrock", {}),
            ("rosw", {}))
    t = np.linspace(0, 3, 301)
    res = {}
    for key, fn in models.items():
        s = lg.build(lg.derive(fn()))
        inputs = {k: 0.01 * np.sin(2 * np.pi * (1 + i) * t) + 0.005 * (t > 1.234) for i, k in enumerate(s.inputs)}
        y0 = np.r_[np.full(s.n, 0.1), np.zeros(s.n)]
        for method, kw in runs:
            for inter in ("spline", "zoh", "foh") if s.inputs else ("spline",):
                case = f"{key} {method} {kw} {inter}"
                try:
                    r = lg.simulate(s, t, inputs=inputs, y0=y0, method=method, intersample=inter, **kw)
                    res[case] = (r.x.copy(), dict(r.stats), len(getattr(r, "events", []) or []))
                except lg.LagrangeGenError as e:
                    res[case] = f"{type(e).__name__}: {e}"
    with open(out, "wb") as f:
        pickle.dump(res, f)
    print(json.dumps({"tree": root, "cases": len(res), "errors": sorted(k for k, v in res.items() if isinstance(v, str))}))


def compare(a_path: str, b_path: str) -> None:
    import numpy as np

    with open(a_path, "rb") as f:
        a = pickle.load(f)
    with open(b_path, "rb") as f:
        b = pickle.load(f)
    differ, same, worst = [], 0, 0.0
    for k in sorted(set(a) | set(b)):
        va, vb = a.get(k), b.get(k)
        if isinstance(va, tuple) and isinstance(vb, tuple):
            d = float(np.max(np.abs(va[0] - vb[0])) / max(1e-300, float(np.max(np.abs(va[0])))))
            worst = max(worst, d)
            if va[1:] == vb[1:] and d == 0.0:
                same += 1
            else:
                differ.append({"case": k, "a": [va[1], va[2]], "b": [vb[1], vb[2]], "rel_diff": d})
        elif va == vb:
            same += 1  # the same error in both
        else:
            differ.append({"case": k, "a": str(va)[:200], "b": str(vb)[:200]})
    print(json.dumps({"cases": len(set(a) | set(b)), "identical": same, "max_rel_state_diff": worst,
                      "differ": differ}, indent=1))


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "run":
        run(sys.argv[2], sys.argv[3])
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        compare(sys.argv[2], sys.argv[3])
    else:
        sys.exit(__doc__)
