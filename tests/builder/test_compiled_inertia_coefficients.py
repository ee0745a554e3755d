"""A compiled module carries its symbolic inertial coefficients (users inspect a_ij without sympy)."""
from __future__ import annotations

from pathlib import Path

import pytest
import sympy as sp

import lagrange_gen as lg

pytestmark = pytest.mark.slow  # compiles the freight car's module

ROOT = Path(__file__).resolve().parents[2]


def test_freight_car_module_reports_a_2_30():
    eom = lg.derive(lg.load_model(ROOT / "examples" / "freight_18_9996.py"))
    q = {c.func.__name__: c for c in eom.q}
    system = lg.build(eom)
    mod = system.module
    expected = eom.inertia(q["q2"], q["q30"])
    assert expected != 0
    assert sp.simplify(sp.sympify(mod.inertia("q2", "q30")) - expected) == 0
    assert mod.inertia("q30", "q2") == mod.inertia("q2", "q30")
    # every non-zero a_ij is listed, and only those
    n_nonzero = sum(1 for i in range(eom.n) for j in range(i, eom.n) if eom.mass[i, j] != 0)
    assert len(mod.INERTIA) == n_nonzero
    assert mod.inertia("q22", "q22") == "0"  # a half DOF carries no inertia
