"""Derivation time: lagrange_gen.derivation.derive vs sympy.physics.mechanics.LagrangesMethod.

Prints one JSON document.  Models: the linear constrained chain of
``models.linear_constrained`` (54 coordinates, 32 constraints -> 22 DOF) and the
same chain written directly in its 22 and 54 independent coordinates for
LagrangesMethod (which has no constraint elimination of this kind), plus the
freight car example.  Run: ``python benchmarks/bench_derive.py [--no-sympy]``.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))

import sympy as sp  # noqa: E402
from sympy.physics.mechanics import LagrangesMethod  # noqa: E402

import lagrange_gen as lg  # noqa: E402
from models import linear_constrained  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def chain_unconstrained(n: int) -> lg.Model:
    """A plain n-mass chain with springs and dampers (for the LagrangesMethod comparison)."""
    m = lg.Model(f"plain_chain{n}")
    t = m.t
    xs = m.coordinates(" ".join(f"x{i}" for i in range(n)))
    ms = m.parameters(**{f"m{i}": 100.0 + i for i in range(n)})
    k, c = m.parameters(k=1.0e6, c=1.0e3)
    m.kinetic_energy = sum(mi * x.diff(t) ** 2 for mi, x in zip(ms, xs)) / 2
    m.potential_energy = sum(k * (xs[i + 1] - xs[i]) ** 2 for i in range(n - 1)) / 2 + k * xs[0] ** 2 / 2
    m.dissipation = sum(c * (xs[i + 1].diff(t) - xs[i].diff(t)) ** 2 for i in range(n - 1)) / 2
    return m


def time_lg(model: lg.Model) -> dict:
    t0 = time.perf_counter()
    eom = lg.derive(model)
    t1 = time.perf_counter()
    _ = eom.M, eom.C, eom.K
    t2 = time.perf_counter()
    return {"derive_s": round(t1 - t0, 4), "linearise_s": round(t2 - t1, 4), "dof": len(eom.full_dof), "half_dof": len(eom.half_dof)}


def time_lagranges_method(model: lg.Model) -> dict:
    t = model.t
    L = model.kinetic_energy - model.potential_energy
    D = model.dissipation
    qs = list(model.q)
    t0 = time.perf_counter()
    lm = LagrangesMethod(L, qs)
    lm.form_lagranges_equations()
    # Rayleigh dissipation as generalised forces
    extra = sp.Matrix([-sp.diff(D, q.diff(t)) for q in qs])
    _ = lm.mass_matrix, lm.forcing + extra
    return {"derive_s": round(time.perf_counter() - t0, 4), "dof": len(qs)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--no-sympy", action="store_true", help="skip the (slow) LagrangesMethod runs")
    args = ap.parse_args()
    out: dict = {"lagrange_gen": {}, "sympy_LagrangesMethod": {}}
    out["lagrange_gen"]["chain54_32constraints"] = time_lg(linear_constrained(54, 32))
    for n in (22, 54):
        out["lagrange_gen"][f"plain_chain{n}"] = time_lg(chain_unconstrained(n))
        if not args.no_sympy:
            out["sympy_LagrangesMethod"][f"plain_chain{n}"] = time_lagranges_method(chain_unconstrained(n))
    freight = os.path.join(ROOT, "examples", "freight_18_9996_smooth.py")  # the smoothed law, as measured
    if os.path.exists(freight):
        t0 = time.perf_counter()
        model = lg.load_model(freight)
        load_s = time.perf_counter() - t0
        res = time_lg(model)
        res["load_s"] = round(load_s, 4)
        out["lagrange_gen"]["freight_18_9996"] = res
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
