"""Scale benchmark of vehicle–track models: modal rail + discrete supports + moving Hertz contacts.

Targets (issue 13, item 5): a 200-DOF model derives, generates and compiles in under 60 s cold,
and a 1 s simulated run of it takes under 10 s of wall time at any speed from 20 to 300 km/h.

The model (:func:`vehicle_track`): a pitch-plane bogie (frame bounce and pitch, two wheels on
primary springs and dampers, 2.5 m wheelbase, gravity loads including a car-body share) running
on one rail of length 90 m (the 1 s run at 300 km/h covers 83.3 m), simply supported, in ``N``
Euler–Bernoulli modes (UIC60), with two one-sided Hertz contacts at ``x = x0 + V t`` (speed a
parameter: one compiled module runs every speed).  Families:

- ``pads``: 150 discrete supports at 0.6 m, each a pad + ballast spring in series to the ground
  (one layer); ``n = 4 + N``.
- ``sleepers``: ``N`` sleepers (spacing ``90/N`` m) with sleeper masses on pads and ballast
  (two layers); ``n = 4 + 2 N``: the dense modal–sleeper coupling, ``N^2`` terms, which the code
  generator emits as linear coupling blocks (``block_nnz``: their non-zeros, two flops each per
  call, besides the ``ops_after`` operations of straight-line code).

For each (family, n) a fresh Python process measures: ``derive_s`` (``lg.derive``),
``generate_s`` and ``compile_s`` (``lg.build(force=True, jacobian=False)``, cold: the runs use
the explicit DOPRI5, which needs no Jacobian), ``rhs_us`` (one compiled right-hand side call
from Python), then a 1 s run (DOPRI5, rtol 1e-6, atol 1e-9, from the static equilibrium) at
each speed of ``--speeds`` km/h (``run_1s_s``: wall seconds per speed).  Growth exponents are
the least-squares slopes of log(cost) against log(n).

``build_s`` is model + derive + generate + compile; ``build_total_s`` adds the rest of
``lg.build`` (the content key, the import).  "Cold" means an empty translation cache
(``LAGRANGE_GEN_CACHE_DIR`` pointing to a new directory): ``force=True`` regenerates and
recompiles the expression bodies but reuses a cached Cython translation (and its compiled
object) of the same structure.

Run (one command; prints one JSON document; timings depend on the host's load, which is
recorded as ``load_avg``)::

    python benchmarks/bench_track.py [--pads 50 100 200 300] [--sleepers 100 200] [--speeds 20 160 300]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _growth import growth_exponent  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
L_RAIL, X0, WHEELBASE = 90.0, 3.0, 2.5
RTOL, ATOL = 1e-6, 1e-9
TARGETS = {"build_200_s": 60.0, "run_1s_200_s": 10.0}


def vehicle_track(n: int, family: str = "pads"):
    """The benchmark model with ``n`` coordinates (see the module docstring); returns (model, contacts)."""
    import lagrange_gen as lg
    from lagrange_gen import components
    from lagrange_gen.track import DiscreteSupports, EulerBernoulliRail, MovingContact, uniform_positions

    if family == "pads":
        N = n - 4
        positions = uniform_positions(L_RAIL, 0.6)
        k_series = 1.2e8 * 1.8e8 / (1.2e8 + 1.8e8)
        sup = dict(k_pad=k_series, c_pad=5.0e4)
    elif family == "sleepers":
        N = (n - 4) // 2
        positions = uniform_positions(L_RAIL, L_RAIL / N)
        sup = dict(k_pad=1.2e8, c_pad=5.0e4, sleeper_mass=125.0, k_ballast=1.8e8, c_ballast=6.0e4)
    else:
        raise ValueError(f"unknown family {family!r}")
    if N < 1:
        raise ValueError(f"n = {n} is too small for family {family!r}")
    m = lg.Model(f"bench_track_{family}_{n}")
    t = m.t
    rail = EulerBernoulliRail(length=L_RAIL, n_modes=N, EI=6.625e6, mass=60.64).add_to(m)
    DiscreteSupports(positions, **sup).add_to(m, rail)
    zb, th, z1, z2 = m.coordinates(["z_b", "theta_b", "z_w1", "z_w2"])
    mb, Ib, mw, kp, cp, g = m.parameters(m_b=1300.0, I_b=750.0, m_w=700.0, k_p=1.2e6, c_p=1.0e4, g=9.81)
    V = m.parameter("V", 20.0, description="speed (m/s)")
    a = WHEELBASE / 2
    m.kinetic_energy += (mb * zb.diff(t) ** 2 + Ib * th.diff(t) ** 2 + mw * (z1.diff(t) ** 2 + z2.diff(t) ** 2)) / 2
    # positive down; wheel 1 leads (at x0 + 2a), the frame pitches nose-down for theta > 0
    m.element("prim1", deflection=z1 - (zb + a * th), stiffness=kp, damping=cp)
    m.element("prim2", deflection=z2 - (zb - a * th), stiffness=kp, damping=cp)
    m.load("body", along=zb, force=2 * 40e3 + mb * g)
    m.load("wheels", along=z1 + z2, force=mw * g)
    contacts = [MovingContact(name, rail, wheel=z, x0=x, speed=V, law=components.Hertz(C_H=8.7e10)).add_to(m)
                for name, z, x in (("c1", z1, X0 + WHEELBASE), ("c2", z2, X0))]
    return m, contacts


def measure_one(family: str, n: int, speeds_kmh: list[float]) -> dict:
    """All stages for one model, in this process (run it in a fresh one)."""
    sys.path.insert(0, str(ROOT))
    import lagrange_gen as lg
    from lagrange_gen.runtime.simulate import static_equilibrium

    out: dict = {"family": family, "n": n}
    t0 = time.perf_counter()
    model, contacts = vehicle_track(n, family)
    out["model_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    eom = lg.derive(model)
    out["derive_s"] = time.perf_counter() - t0
    out["n"] = len(eom.q)
    s = lg.build(eom, force=True, jacobian=False)
    out.update(generate_s=s.timings["generate"], compile_s=s.timings["compile"], ops_after=s.ops_after,
               block_nnz=s.info.get("block_nnz", 0), mass_kind=s.info["mass_kind"])
    out["build_s"] = out["model_s"] + out["derive_s"] + out["generate_s"] + out["compile_s"]
    out["build_total_s"] = out["model_s"] + out["derive_s"] + s.timings["total"]  # with the cache key and import
    x = np.random.default_rng(0).normal(size=s.nx) * 1e-6
    z, buf = np.zeros(0), np.empty(s.nx)
    args = (0.1, x, s.defaults, z, z, z, buf)
    s.module.rhs(*args)
    number = 500
    out["rhs_us"] = min(timeit.repeat(lambda: s.module.rhs(*args), number=number, repeat=5)) / number * 1e6
    guess = np.zeros(s.n)
    for c in ("z_w1", "z_w2", "z_b"):
        guess[list(s.coordinates).index(c)] = 1e-3
    runs = []
    for v_kmh in speeds_kmh:
        params = {"V": v_kmh / 3.6}
        for c in contacts:
            c.check_run(1.0, params)
        q0 = static_equilibrium(s, params=params, q0=guess)
        t = np.linspace(0.0, 1.0, 2001)
        t1 = time.perf_counter()
        r = lg.simulate(s, t, params=params, y0=np.concatenate([q0, np.zeros(s.nf)]), rtol=RTOL, atol=ATOL)
        wall = time.perf_counter() - t1
        F = r.outputs["F_c1"]
        runs.append({"speed_kmh": v_kmh, "run_1s_s": wall, "steps": int(r.stats["nsteps"]),
                     "F_c1_min_kN": float(F.min() / 1e3), "F_c1_max_kN": float(F.max() / 1e3),
                     "w_c1_max_mm": float(r.outputs["w_c1"].max() * 1e3)})
    out["runs"] = runs
    out["run_1s_s"] = max(rr["run_1s_s"] for rr in runs) if runs else None
    out["load_avg"] = os.getloadavg()[0]
    return out


STAGES = ("model_s", "derive_s", "generate_s", "compile_s", "build_s", "ops_after", "rhs_us", "run_1s_s")


def exponents(rows: list[dict]) -> dict:
    """Growth exponents per stage (cost ~ n^p)."""
    rows = [r for r in rows if "error" not in r]
    ns = [r["n"] for r in rows]
    return {k: growth_exponent(ns, [r.get(k) for r in rows]) for k in STAGES}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pads", type=int, nargs="*", default=[50, 100, 200, 300])
    ap.add_argument("--sleepers", type=int, nargs="*", default=[100, 200])
    ap.add_argument("--speeds", type=float, nargs="*", default=[20.0, 160.0, 300.0], help="km/h")
    ap.add_argument("--timeout", type=float, default=3600.0, help="per model (s)")
    ap.add_argument("--one", nargs=2, metavar=("FAMILY", "N"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(measure_one(args.one[0], int(args.one[1]), args.speeds)))
        return 0
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    results: dict = {}
    for fam, sizes in (("pads", args.pads), ("sleepers", args.sleepers)):
        rows = []
        for n in sizes:
            cmd = [sys.executable, __file__, "--one", fam, str(n), "--speeds", *map(str, args.speeds)]
            try:
                p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=args.timeout)
                rows.append(json.loads(p.stdout.strip().splitlines()[-1]) if p.returncode == 0
                            else {"family": fam, "n": n, "error": p.stderr.strip().splitlines()[-1:]})
            except subprocess.TimeoutExpired:
                rows.append({"family": fam, "n": n, "error": f"timeout after {args.timeout:g} s"})
            print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
        results[fam] = {"rows": rows, "exponents": exponents(rows)}
    at200 = [r for fam in results.values() for r in fam["rows"] if r.get("n") in (200, 202) and "error" not in r]
    summary = {fam["rows"][0]["family"] if fam["rows"] else k: None for k, fam in results.items()}
    summary = {r["family"]: {"build_s": r["build_s"], "build_target_s": TARGETS["build_200_s"],
                             "run_1s_s": r["run_1s_s"], "run_target_s": TARGETS["run_1s_200_s"],
                             "meets": bool(r["build_s"] < TARGETS["build_200_s"]
                                           and (r["run_1s_s"] is None or r["run_1s_s"] < TARGETS["run_1s_200_s"]))}
               for r in at200}
    print(json.dumps({"targets": TARGETS, "results": results, "at_200_dof": summary,
                      "load_avg_end": os.getloadavg()[0]}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
