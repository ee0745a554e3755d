"""Seed 003 with the paper's printed zero suspension damping: does the motion die out? (issue 28, item 3).

The lumped 35-DOF model of ``examples/lateral_35dof.py`` at its defaults (vertical primary and
secondary dampers Cp = Cs = 0 and primary lateral Cpy = 0 as printed; the track's pads, ballast
and subgrade dampers and the secondary lateral damper Csy = 3e4 N s/m are the only damping),
linearised by ``lg.derive`` / ``linear_matrices``: the ten least-damped modes (damping ratio,
frequency, decay time constant -1/Re(lambda), dominant coordinate by kinetic energy).  Run::

    python benchmarks/seed003_zero_damping_modes.py
"""
import importlib.util, numpy as np, json
import lagrange_gen as lg
from lagrange_gen.runtime.linear import linear_matrices
spec = importlib.util.spec_from_file_location("c", __import__("pathlib").Path(__file__).resolve().parents[1] / "examples" / "lateral_35dof.py"); c = importlib.util.module_from_spec(spec); spec.loader.exec_module(c)
m = c.build_model("lumped")
eom = lg.derive(m)
M, C, K = linear_matrices(eom)
n = M.shape[0]
names = [q.func.__name__ for q in eom.q]
A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
lam, V = np.linalg.eig(A)
rows = []
for l, v in zip(lam, V.T):
    if l.imag < 0: continue
    w = abs(l); z = -l.real / w if w > 0 else 1.0
    e = np.abs(v[:n]) ** 2 * np.diag(M); dom = names[int(np.argmax(e))]
    rows.append((z, w / 2 / np.pi, l.real, dom))
rows.sort()
out = {"model": "lateral_35dof lumped, defaults (Cp = Cs = Cpy = 0)", "max_real_part": float(max(l.real for l in lam)),
       "least_damped": [{"zeta": float(r[0]), "f_hz": float(r[1]), "re_per_s": float(r[2]),
                         "tau_s": (float(-1 / r[2]) if r[2] < -1e-9 else None), "dominant": r[3]} for r in rows[:10]]}
print(json.dumps(out, indent=1))
