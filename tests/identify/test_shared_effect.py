"""A shared effect: the same friction in both secondary suspensions of a model whose two suspensions
share their stiffness and damping parameters.

The truth is simulated (adaptive, tight tolerances) with equal Coulomb friction in ``sec1`` and
``sec2``; the declared model has none.  ``fit`` must add ONE ``coulomb_friction`` acting in both,
reported at site ``"sec1,sec2"`` (the elements' names as the model file spells them, joined by a
comma in model order), with one force parameter, rather than two separate frictions.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.signal import butter, lfilter

import lagrange_gen as lg
from _records import write_record
from lagrange_gen.identify import identify, write_report

pytestmark = pytest.mark.slow  # a fit

MODEL = '''"""A car body (bounce, pitch) on two secondary suspensions that share their parameters."""
from lagrange_gen import Model
model = Model("body2")
t = model.t
m, J, l = model.parameters(m=1000.0, J=800.0, l=1.5)
ks = model.parameter("ks", 5.0e4, free=True)
cs = model.parameter("cs", 1200.0, free=True)
z, th = model.coordinates("z th")
w1, w2 = model.inputs("w1 w2")
model.kinetic_energy = (m*z.diff(t)**2 + J*th.diff(t)**2)/2
model.element("sec1", deflection=z + l*th - w1, stiffness=ks, damping=cs)
model.element("sec2", deflection=z - l*th - w2, stiffness=ks, damping=cs)
model.output("acc_front", (z + l*th).diff(t, 2))
model.output("acc_rear", (z - l*th).diff(t, 2))
model.output("defl1", z + l*th - w1)
'''
TRUE = {"ks": 4.0e4, "cs": 1500.0}
FC, V0 = 150.0, 0.01
NOISE = 0.02


def _data(tmp: Path, n: int = 3000, dt: float = 0.002, seed: int = 3) -> tuple[Path, Path]:
    mp = tmp / "body2.py"
    mp.write_text(MODEL)
    m = lg.load_model(mp)
    for el in ("sec1", "sec2"):
        m.element(f"true_fric_{el}", deflection=m.elements[el].deflection, force=lambda d, v: FC * sp.tanh(v / V0))
    t = np.arange(n) * dt
    rng = np.random.default_rng(seed)
    b, a = butter(2, 0.03)
    w = {k: lfilter(b, a, rng.standard_normal(n)) * 0.03 for k in ("w1", "w2")}
    r = lg.simulate(lg.build(lg.derive(m)), t, inputs=w, params=TRUE, rtol=1e-10, atol=1e-12)
    cols = {"t": t, **w}
    for c in ("acc_front", "acc_rear", "defl1"):
        y = r.outputs[c]
        cols[c] = y + NOISE * np.std(y) * rng.standard_normal(n)
    data = write_record(tmp / "data.csv", cols)
    return mp, data


def test_shared_friction_in_both_secondary_suspensions(tmp_path):
    mp, data = _data(tmp_path)
    o = identify(str(mp), [str(data)], log=lambda m: None, max_effects=2)
    out = write_report(o, tmp_path / "fit-out")
    rep = json.loads((out / "report.json").read_text())
    assert len(rep["effects"]) == 1, rep["effects"]
    eff = rep["effects"][0]
    assert (eff["kind"], eff["site"]) == ("coulomb_friction", "sec1,sec2")
    assert abs(eff["params"]["force"] - FC) < 0.1 * FC                 # within 10 %
    assert abs(rep["after"]["params"]["ks"] - TRUE["ks"]) < 0.03 * TRUE["ks"]
    assert rep["before"]["nrmse_total"] > 3 * rep["after"]["nrmse_total"]
    for c, v in rep["after"]["nrmse"].items():
        assert v < 1.25 * NOISE, (c, v)
    # the shared candidate outranks each single-site friction (it explains both suspensions)
    sites = [(c["site"], c["score"]) for c in rep["candidates"] if c["kind"] == "coulomb_friction"]
    best = dict(sites)
    assert best["sec1,sec2"] > max(best["sec1"], best["sec2"])
    # the augmented model holds one friction parameter acting in two elements
    aug = lg.load_model(out / "model_augmented.py")
    new_params = [n for n in aug.parameter_info if "friction" in n and n.endswith("_force")]
    new_elements = [n for n in aug.elements if n not in ("sec1", "sec2")]
    assert len(new_params) == 1 and len(new_elements) == 2, (new_params, new_elements)
    assert abs(aug.parameter_info[new_params[0]].value - eff["params"]["force"]) < 1e-9 * FC
    lg.derive(aug)
