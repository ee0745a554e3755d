"""Accuracy of held (zoh) inputs in the compiled integrators: steps cut at the knots vs stepping blindly.

A 1-DOF oscillator (M = 2 kg, k = 800 N/m, c = 3 N s/m; h omega = 0.2) driven by a random force held
per sample (200 samples at 0.01 s); the reference is the textbook c2d (scipy.signal.cont2discrete).
Prints JSON: per method, the relative position error and the steps, with held=0 (blind) and held=1.
"""
from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy.signal import cont2discrete

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from _holds import TRUE, system  # noqa: E402

from lagrange_gen.runtime.simulate import input_coefficients  # noqa: E402


def main() -> None:
    s = system(Path(tempfile.mkdtemp()))
    h, n = 0.01, 200
    t = np.arange(n) * h
    U = 10.0 * np.random.default_rng(0).normal(size=n)
    A = np.array([[0.0, 1.0], [-TRUE["k"] / TRUE["M"], -TRUE["c"] / TRUE["M"]]])
    B = np.array([[0.0], [1.0 / TRUE["M"]]])
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(2), np.zeros((2, 1))), h, method="zoh")
    X = np.zeros((n, 2))
    for k in range(n - 1):
        X[k + 1] = Ad @ X[k] + Bd[:, 0] * U[k]
    tb, cf = input_coefficients(t, U[:, None], ["zoh"])
    p = np.array(s.eom.parameter_vector(TRUE), dtype=float)
    out = {}
    for code, name in ((0, "rk4"), (1, "dopri5"), (2, "rosenbrock")):
        for held in (0, 1):
            Xo = np.empty((n, 2))
            st = s.module.integrate(code, t, np.zeros(2), p, tb, cf, 1e-10, 1e-13, 0.0, 0.0, h, 10**8,
                                    np.full(2, 1e10), Xo, held)
            err = float(np.max(np.abs(Xo[:, 0] - X[:, 0])) / np.max(np.abs(X[:, 0])))
            out[f"{name}_{'held' if held else 'blind'}"] = {"status": int(st[0]), "rel_error": err, "steps": int(st[4])}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
