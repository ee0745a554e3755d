"""Cost of the multiplier form (implicit constraints, issue 25) against the explicit form.

    PYTHONPATH=$PWD nice python benchmarks/bench_constraints.py [four_bar] [chain]

``freight``: the Malik et al. freight car (``examples/freight_18_9996.py``: 62 coordinates, 32
explicit constraints, 22 DOF + 8 half DOF) against the same model with its 32 constraints written
as implicit ones (62 coordinates, of which 8 half DOF; 32 multipliers); zero inputs, from a
lateral and yaw displacement of the car body, 1 s.  ``four_bar``: sympy's four-bar (links 0.13, 0.24, 0.21, 0.34) as ``examples/four_bar_implicit.py``
(q1..q3 and two loop constraints held by multipliers) and written explicitly (q2, q3 substituted as
functions of q1 by the closed-form assembly on the branch of sympy's initial state).  The explicit
form cannot pass the fold at q1 ~ 2.747 rad (its acos argument reaches 1 there), so the runs compare
the window [0, 2] s before it.  ``chain``: the 22-DOF rail-like chain of ``benchmarks/models.py``
(54 coordinates, 32 constraints, each dependent coordinate with its own mass) explicit against
the same constraints as 32 implicit ones (54 coordinates and 32 multipliers).

Prints one JSON line per model and form: derive and build seconds (build forced, so it includes
the C compile), rhs microseconds per call (CPU, best of 5 x 2000 calls of ``module.rhs``, Python
call overhead included), the run (dopri5, rtol 1e-8) CPU seconds, its right-hand-side evaluations,
and the run's seconds per evaluation.
"""
import json
import os
import sys
import time
from pathlib import Path

root = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(root), str(root / "benchmarks")]
import numpy as np  # noqa: E402
import sympy as sp  # noqa: E402

import lagrange_gen as lg  # noqa: E402

Q0 = [2.1, 0.6655470375077588, 2.527408138024188]
U0 = [0.2, -0.17963733938852067, 0.1309060540601612]


def four_bar_explicit() -> lg.Model:
    """The four-bar with q2, q3 as explicit functions of q1 (one assembly branch)."""
    m = lg.Model("four_bar_explicit")
    t = m.t
    l1, l2, l3, l4, rho = m.parameters(l1=0.13, l2=0.24, l3=0.21, l4=0.34, rho=997.0)
    q1, q2, q3 = m.coordinates("q1 q2 q3")
    # joint 2 and the far end of link 1; links 3 and 4 close the triangle J2 - J3 - end
    jx, jy = l1 / 2 + l2 * sp.cos(q1), l2 * sp.sin(q1)
    dx, dy = -l1 / 2 - jx, -jy
    d2 = dx ** 2 + dy ** 2
    th3 = sp.atan2(dy, dx) - sp.acos((l3 ** 2 + d2 - l4 ** 2) / (2 * l3 * sp.sqrt(d2)))
    th4 = sp.atan2(-jy - l3 * sp.sin(th3), -l1 / 2 - jx - l3 * sp.cos(th3))
    m.constrain(q2, th3 - q1 + 2 * sp.pi)
    m.constrain(q3, th4 - th3)
    angles = [q1, q1 + q2, q1 + q2 + q3]
    e = [sp.Matrix([sp.cos(a), sp.sin(a)]) for a in angles]
    pivot = sp.Matrix([l1 / 2, 0])
    centres = [pivot + l2 / 2 * e[0], pivot + l2 * e[0] + l3 / 2 * e[1], pivot + l2 * e[0] + l3 * e[1] + l4 / 2 * e[2]]
    T = 0
    for c, length, angle in zip(centres, (l2, l3, l4), angles):
        v = c.diff(t)
        T += rho * length * v.dot(v) / 2 + rho * length ** 3 / 12 * angle.diff(t) ** 2 / 2
    m.kinetic_energy = T
    return m


def rhs_us(system, x) -> float:
    mod = system.module
    p = np.array(mod.DEFAULTS, dtype=float)
    w = np.zeros(max(1, mod.NW))[:mod.NW]
    best = np.inf
    for _ in range(5):
        c0 = time.process_time()
        for _ in range(2000):
            mod.rhs(0.0, x, p, w, w, w)
        best = min(best, (time.process_time() - c0) / 2000)
    return best * 1e6


def measure(name: str, form: str, model: lg.Model, y0, t_end: float) -> dict:
    t0 = time.perf_counter()
    eom = lg.derive(model)
    t_derive = time.perf_counter() - t0
    t0 = time.perf_counter()
    system = lg.build(eom, force=True)
    t_build = time.perf_counter() - t0
    y0 = list(y0)
    x = np.concatenate([np.asarray(y0[:system.n]), np.asarray(y0[system.n:])[list(system.full_index)]])
    us = rhs_us(system, x)
    t = np.linspace(0.0, t_end, 201)
    zeros = {n: np.zeros_like(t) for n in system.inputs}
    best, res = np.inf, None
    for _ in range(3):
        c0 = time.process_time()
        res = lg.simulate(system, t, y0=y0, rtol=1e-8, atol=1e-10, inputs=zeros)
        best = min(best, time.process_time() - c0)
    return dict(model=name, form=form, n_states=system.nx, constraints=len(model.implicit_constraints) or len(model.constraints),
                derive_s=round(t_derive, 3), build_s=round(t_build, 2), rhs_us=round(us, 2), run_cpu_s=round(best, 4),
                nfev=res.stats["nfev"], us_per_eval=round(1e6 * best / res.stats["nfev"], 2),
                q_end={c: round(float(v), 12) for c, v in zip(system.coordinates[:6], res.q[:6, -1])},
                loadavg=round(os.getloadavg()[0], 2))


def chain_state(n_coords: int = 54, n_constraints: int = 32):
    """A consistent initial state of the chain: independent coordinates displaced, dependent ones from
    the constraints, at rest."""
    n_ind = n_coords - n_constraints
    rng = np.random.default_rng(7)
    q = np.zeros(n_coords)
    q[:n_ind] = 0.01 * rng.standard_normal(n_ind)
    for j in range(n_constraints):
        a, b = q[j % n_ind], q[(j + 1) % n_ind]
        q[n_ind + j] = (a + b) / 2 + (0.1 * (j % 3)) * (a - b)
    return q, n_ind


def freight_models():
    """The freight car explicit, and with its constraints implicit; consistent initial states."""
    from lagrange_gen.definition.implicit import ImplicitConstraint

    path = root / "examples" / "freight_18_9996_smooth.py"  # the smoothed friction law, as measured
    explicit = lg.load_model(path)
    implicit = lg.load_model(path)
    cons = list(implicit._constraints)
    implicit._constraints = []
    for k, (dep, e) in enumerate(cons):
        implicit._implicit[f"c{k}"] = ImplicitConstraint(f"c{k}", "holonomic", dep - e, None)
    implicit.name = "freight_implicit"
    eom = lg.derive(explicit)
    q_ind = {c: 0.0 for c in eom.q}
    names = [c.func.__name__ for c in eom.q]
    for nm, v in (("q4", 0.004), ("q5", 0.002)):  # car body lateral displacement and yaw (the paper's numbering)
        if nm in names:
            q_ind[eom.q[names.index(nm)]] = v
    x_exp = [q_ind[c] for c in eom.q] + [0.0] * len(eom.q)
    sub = {c: sp.Float(v) for c, v in q_ind.items()}
    vals = {}
    for c in implicit.q:
        if c in sub:
            vals[c] = float(sub[c])
    for r in eom.removed:
        vals[r.coordinate] = float(sp.sympify(r.expression).xreplace(sub).xreplace(explicit.defaults))
    x_imp = [vals[c] for c in implicit.q] + [0.0] * len(implicit.q)
    return (explicit, x_exp), (implicit, x_imp)


def main() -> None:
    which = sys.argv[1:] or ["four_bar", "chain"]
    out = []
    if "freight" in which:
        (ex, x_exp), (im, x_imp) = freight_models()
        out.append(measure("freight_18_9996", "implicit", im, x_imp, 1.0))
        out.append(measure("freight_18_9996", "explicit", ex, x_exp, 1.0))
    if "four_bar" in which:
        out.append(measure("four_bar", "implicit", lg.load_model(root / "examples" / "four_bar_implicit.py"),
                           Q0 + U0, 2.0))
        out.append(measure("four_bar", "explicit", four_bar_explicit(), [Q0[0], U0[0]], 2.0))
    if "chain" in which:
        from models import linear_constrained

        q, n_ind = chain_state()
        out.append(measure("chain54_32", "implicit", linear_constrained(implicit=True),
                           list(q) + [0.0] * q.size, 2.0))
        out.append(measure("chain54_32", "explicit", linear_constrained(), list(q[:n_ind]) + [0.0] * n_ind, 2.0))
    for rec in out:
        print(json.dumps(rec))


if __name__ == "__main__":
    main()
