"""``fit`` on a model with a holonomic constraint and a half DOF.

Loads are placed on the independent coordinates only (a removed coordinate has no equation of its
own); before the fix the search looked up the declared-but-removed coordinate and failed.  The
truth has a constant 20 N load on ``x``; the declared model lacks it.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

import lagrange_gen as lg
from _records import write_record
from lagrange_gen.identify import identify, write_report

pytestmark = pytest.mark.slow  # a fit

MODEL = '''"""Mass on a spring (through a constrained coordinate) and a Maxwell branch (half DOF y)."""
from lagrange_gen import Model
model = Model("lg_maxw_fit")
t = model.t
m = model.parameter("m", 10.0)
k1, k2 = model.parameters(k1=(1.0, "kN/m"), k2=(2.0, "kN/m"))
c2 = model.parameter("c2", 50.0, free=True)
x, y, xa = model.coordinates("x y x_a")
model.constrain(xa, 2*x)
F = model.inputs("F")
model.kinetic_energy = m*x.diff(t)**2/2
model.element("spr1", deflection=xa/2, stiffness=k1)
model.element("spr2", deflection=x - y, stiffness=k2)
model.element("d2", deflection=y, damping=c2)
model.load("push", along=x, force=F)
model.output("acc", x.diff(t, 2))
model.output("pos", x)
model.output("fd", model.force_of("d2"))
'''


def test_fit_on_constrained_model_with_half_dof(tmp_path):
    mp = tmp_path / "maxw.py"
    mp.write_text(MODEL)
    m = lg.load_model(mp)
    m.load("true_offset", along=m.q[0], force=20.0)
    t = np.arange(0, 6, 0.002)
    F = 100 * np.sin(2 * np.pi * 1.3 * t) + 50 * np.sin(2 * np.pi * 3.1 * t)
    r = lg.simulate(lg.build(lg.derive(m)), t, inputs={"F": F}, params={"c2": 80.0}, rtol=1e-10, atol=1e-12)
    rng = np.random.default_rng(4)
    cols = {"t": t, "F": F}
    for k in ("acc", "pos", "fd"):
        cols[k] = r.outputs[k] + 0.01 * np.std(r.outputs[k]) * rng.standard_normal(t.size)
    data = write_record(tmp_path / "d.csv", cols)
    o = identify(str(mp), [str(data)], log=lambda s: None)
    rep = json.loads((write_report(o, tmp_path / "out") / "report.json").read_text())
    # a constant load on x or on the half-DOF node y gives the same outputs (the Maxwell branch passes
    # no static force): the first declared site is taken and the other is named in the evidence
    assert [(e["kind"], e["site"]) for e in rep["effects"]] == [("constant_force", "x")]
    ev = rep["effects"][0]["evidence"]
    assert "cannot tell it from " in ev and "constant_force at y (BIC difference" in ev.split("cannot tell it from ")[1], ev
    assert abs(rep["effects"][0]["params"]["force"] - 20.0) < 1.0
    assert abs(rep["after"]["params"]["c2"] - 80.0) < 2.0
    assert rep["after"]["nrmse_total"] < 0.02 < rep["before"]["nrmse_total"]
    assert all(c["site"] != "x_a" for c in rep["candidates"])
