"""Closing the loop on generated data: truth simulated WITH an effect, model declared WITHOUT it.

Each case simulates the two-mass model below with the compiled simulator (adaptive, tight
tolerances; independent of the fit's fixed-step integration), adds 2 % white sensor noise,
runs :func:`lagrange_gen.identify.identify` and checks the kind and site of what it adds, the
recovered parameter (tolerance stated per case) and that the error after is near the noise floor.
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

pytestmark = pytest.mark.slow  # every test is a fit

MODEL = '''"""Two masses on a base input: body on a suspension, wheel on a tyre."""
from lagrange_gen import Model
model = Model("osc2")
t = model.t
m1, m2 = model.parameters(m1=100.0, m2=20.0)
k1 = model.parameter("k1", 4.0e4, free=True)
c1 = model.parameter("c1", 400.0, free=True)
k2 = model.parameter("k2", 2.0e4, free=True)
c2 = model.parameter("c2", 100.0, free=True)
x1, x2 = model.coordinates("x1 x2")
w = model.input("w")
model.kinetic_energy = (m1*x1.diff(t)**2 + m2*x2.diff(t)**2)/2
model.element("susp", deflection=x1 - x2, stiffness=k1, damping=c1)
model.element("tyre", deflection=x2 - w, stiffness=k2, damping=c2)
model.output("acc1", x1.diff(t, 2))
model.output("defl", x1 - x2)
'''
TRUE = {"k1": 3.5e4, "c1": 300.0, "k2": 2.0e4, "c2": 100.0}
NOISE = 0.02


def _make(tmp: Path, add, seed: int = 1, n: int = 2000, dt: float = 0.002, amp: float = 0.02):
    """Write the declared model and a CSV simulated from the truth (model + ``add(model)``)."""
    mp = tmp / "osc2.py"
    mp.write_text(MODEL)
    m = lg.load_model(mp)
    if add is not None:
        add(m)
    eom = lg.derive(m)
    system = lg.build(eom)
    t = np.arange(n) * dt
    rng = np.random.default_rng(seed)
    b, a = butter(2, 0.04)
    w = lfilter(b, a, rng.standard_normal(n)) * amp
    r = lg.simulate(system, t, inputs={"w": w}, params=TRUE, rtol=1e-10, atol=1e-12)
    rows = {"t": t, "w": w}
    for c in ("acc1", "defl"):
        y = r.outputs[c]
        rows[c] = y + NOISE * np.std(y) * rng.standard_normal(n)
    data = write_record(tmp / "data.csv", rows)
    return mp, data


def _run(tmp, add, **kw):
    mp, data = _make(tmp, add, **kw)
    o = identify(str(mp), [str(data)], log=lambda m: None, max_effects=2)
    out = write_report(o, tmp / "fit-out")
    rep = json.loads((out / "report.json").read_text())
    return o, rep, out


def _near_floor(rep):
    floor = NOISE
    for c, v in rep["after"]["nrmse"].items():
        assert v < 1.25 * floor, (c, v)


def test_friction_in_suspension(tmp_path):
    o, rep, out = _run(tmp_path, lambda m: m.element(
        "true_fric", deflection=m.elements["susp"].deflection, force=lambda d, v: 60.0 * sp.tanh(v / 0.01)))
    eff = rep["effects"][0]
    assert (eff["kind"], eff["site"]) == ("coulomb_friction", "susp")
    assert abs(eff["params"]["force"] - 60.0) < 0.1 * 60.0          # within 10 %
    assert abs(rep["after"]["params"]["k1"] - 3.5e4) < 0.05 * 3.5e4  # bias removed
    assert rep["before"]["nrmse_total"] > 5 * rep["after"]["nrmse_total"]
    _near_floor(rep)
    # the inputs' reconstruction (design doc); "stand_ins" when a smoothed friction
    # stands in for a sticking one (this record's friction is smoothed with a small velocity)
    assert set(rep) - {"stand_ins"} == {"model", "samples", "channels", "before", "effects", "after", "candidates",
                                        "warnings", "intersample"}
    assert rep["warnings"] == []
    assert rep["candidates"][0]["kind"] == "coulomb_friction"
    for f in ("report.md", "measured_vs_simulated.png", "residual_spectrum.png", "model_augmented.py"):
        assert (out / f).is_file()
    # the augmented model is a model file the generator accepts, with the effect in it
    aug = lg.load_model(out / "model_augmented.py")
    assert any(n != "susp" and n.startswith("susp") for n in aug.elements)
    assert abs(aug.parameter_info["k1"].value - rep["after"]["params"]["k1"]) < 1e-6 * 3.5e4
    lg.derive(aug)


def test_cubic_spring(tmp_path):
    k3 = 4.0e7
    o, rep, _ = _run(tmp_path, lambda m: m.element(
        "true_cubic", deflection=m.elements["tyre"].deflection, force=lambda d, v: k3 * d ** 3))
    eff = rep["effects"][0]
    assert (eff["kind"], eff["site"]) == ("cubic_stiffness", "tyre")
    assert abs(eff["params"]["k3"] - k3) < 0.15 * k3                # within 15 %
    _near_floor(rep)


def test_clearance(tmp_path):
    gap, kc = 0.004, 1.0e5
    o, rep, _ = _run(tmp_path, lambda m: m.element(
        "true_bump", deflection=m.elements["susp"].deflection,
        force=lambda d, v: kc * (d - gap + sp.Abs(d - gap) + d + gap - sp.Abs(d + gap)) / 2), amp=0.04)
    eff = rep["effects"][0]
    assert (eff["kind"], eff["site"]) == ("clearance", "susp")
    assert abs(eff["params"]["gap"] - gap) < 0.2 * gap               # within 20 %
    assert abs(eff["params"]["stiffness"] - kc) < 0.25 * kc          # within 25 %
    _near_floor(rep)


def test_harmonic_load(tmp_path):
    F0, f0 = 40.0, 12.5
    o, rep, out = _run(tmp_path, lambda m: m.load(
        "true_shaker", along=m.q[0], force=F0 * sp.sin(2 * sp.pi * f0 * m.t + 0.3)))
    eff = rep["effects"][0]
    assert (eff["kind"], eff["site"]) == ("harmonic_force", "x1")
    assert abs(eff["params"]["frequency"] - f0) < 0.01               # within 0.01 Hz
    assert abs(eff["params"]["amplitude"] - F0) < 0.1 * F0          # within 10 %
    _near_floor(rep)
    assert "Hz" in eff["evidence"]


def test_null_case_adds_nothing(tmp_path):
    o, rep, out = _run(tmp_path, None, seed=7)
    assert rep["effects"] == []
    assert rep["after"] == rep["before"]
    assert abs(rep["before"]["params"]["k1"] - 3.5e4) < 0.03 * 3.5e4
    _near_floor(rep)
    assert "Nothing found" in (out / "report.md").read_text()


def test_sensor_offset_of_an_accelerometer(tmp_path):
    """An accelerometer's zero error (a constant added to acc1 only): found as a sensor offset on acc1."""
    mp = tmp_path / "osc2.py"
    mp.write_text(MODEL)
    n, dt = 2000, 0.002
    t = np.arange(n) * dt
    rng = np.random.default_rng(8)
    b, a = butter(2, 0.04)
    w = lfilter(b, a, rng.standard_normal(n)) * 0.02
    r = lg.simulate(lg.build(lg.derive(lg.load_model(mp))), t, inputs={"w": w}, params=TRUE, rtol=1e-10, atol=1e-12)
    offset = 0.3 * float(np.std(r.outputs["acc1"]))
    rows = {"t": t, "w": w}
    for c in ("acc1", "defl"):
        y = r.outputs[c]
        rows[c] = y + NOISE * np.std(y) * rng.standard_normal(n)
    rows["acc1"] = rows["acc1"] + offset
    data = write_record(tmp_path / "data.csv", rows)
    o = identify(str(mp), [str(data)], log=lambda m: None, max_effects=2)
    out = write_report(o, tmp_path / "fit-out")
    rep = json.loads((out / "report.json").read_text())
    assert [(e["kind"], e["site"]) for e in rep["effects"]] == [("sensor_offset", "acc1")], rep["effects"]
    assert abs(rep["effects"][0]["params"]["offset"] - offset) < 0.05 * offset
    _near_floor(rep)
    aug = lg.load_model(out / "model_augmented.py")
    assert "acc1_sensor_offset" in aug.parameter_info
    assert aug.outputs["acc1"].has(sp.Symbol("acc1_sensor_offset", real=True)) or any(
        s.name == "acc1_sensor_offset" for s in aug.outputs["acc1"].free_symbols)
    lg.derive(aug)
