"""Hysteretic kinds at an element whose stiffness is shared: the loop acts in parallel with the spring.

The half car of the detection grid has one ``ks`` for both secondary suspensions and one ``kp`` for
the four primaries.  A Jenkins element's force ``a (s - d)`` carves its loop out of the element's
stiffness (stuck ``k``, slipping ``k - a``), which needs a stiffness the refit can raise for that
element alone; with a shared one it could only soften the element, and a friction-damped
suspension (stuck ``k + a``, slipping ``k``) was missed (``pair_asymmetric_damping_jenkins``: the
Jenkins refit removed 5.6 % of the excess, a Bouc-Wen and a clearance stood in).  At such an element
the loop kinds act in parallel (``a s``, :func:`~lagrange_gen.identify.effects.base.loop_law`).

The record: two masses in a chain, both springs of one free stiffness ``k``, a Jenkins element
(spring ``k_J`` in series with a slider, the smooth law of exponent 5 written out in the model file)
in parallel with the lower spring, a force on the upper mass, 1 % noise.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp
from scipy.signal import butter, lfilter

import lagrange_gen as lg
from lagrange_gen.identify import identify, write_report
from lagrange_gen.identify.effects import At, KINDS
from lagrange_gen.identify.effects.superset import own_stiffness

from _records import write_record

N, DT, NOISE = 3000, 0.005, 0.01
TRUE = {"k": 800.0, "c": 4.0}
KJ, DELTA = 800.0, 0.02

MODEL = '''"""Two masses in a chain on springs of one stiffness k, a force u on the upper mass."""
from lagrange_gen import Model
model = Model("lg_chain_shared_k")
t = model.t
m1, m2 = model.parameters(m1=1.0, m2=2.0)
k = model.parameter("k", 700.0, free=True)
c = model.parameter("c", 5.0, free=True)
x1, x2 = model.coordinates("x1 x2")
u = model.input("u")
model.kinetic_energy = (m1*x1.diff(t)**2 + m2*x2.diff(t)**2)/2
model.element("lower", deflection=x1, stiffness=k, damping=c)
model.element("upper", deflection=x2 - x1, stiffness=k, damping=c)
model.load("push", along=x2, force=u)
model.output("pos1", x1)
model.output("pos2", x2)
'''

TRUTH = '''
# the truth: a Jenkins element in parallel with the lower spring (stretch s, force kj s)
import sympy as sp
kj = model.parameter("kj", {kj})
dl = model.parameter("dl", {dl})
s = model.coordinate("s")
v = x1.diff(t)
model.load("jenkins_force", along=x1, force=-kj*s)
model.load("jenkins_law", along=s, force=1.0e3*(v - (sp.Abs(v)*s + v*sp.Abs(s))*s**4/(2*dl**5) - s.diff(t)))
'''


def test_own_stiffness_and_the_parallel_law(tmp_path):
    """A stiffness used by two elements is no element's own; the loop kinds then place ``a s``."""
    p = tmp_path / "chain.py"
    p.write_text(MODEL)
    m = lg.load_model(p)
    assert own_stiffness(m, ["k", "c"]) == set()
    single = MODEL.replace('stiffness=k, damping=c)\nmodel.load', 'stiffness=1000.0, damping=c)\nmodel.load')
    p.write_text(single)
    assert own_stiffness(lg.load_model(p), ["k", "c"]) == {"lower"}
    assert own_stiffness(lg.load_model(p), ["c"]) == set()  # a fixed stiffness: not the fit's to raise
    # a stiffness that also enters a damping (stiffness-proportional, as the grid wheelset's prim_yaw),
    # an output or a load is no element's own either: raising it for the loop would change those too
    for used in ('damping=c + 1e-3*k)', ):
        p.write_text(single.replace('model.element("lower", deflection=x1, stiffness=k, damping=c)',
                                    f'model.element("lower", deflection=x1, stiffness=k, {used}'))
        assert own_stiffness(lg.load_model(p), ["k", "c"]) == set()
    p.write_text(single + 'model.output("spring_force", k*x1)\n')
    assert own_stiffness(lg.load_model(p), ["k", "c"]) == set()
    a, s_, d_, v_ = sp.symbols("a s d v")
    at = At(d=d_, v=v_, s=(s_,))
    for kind, key in (("jenkins", "stiffness"), ("bouc_wen", "alpha")):
        k = KINDS[kind]
        p_ = {key: a, "slip_deflection": sp.Float(0.1), "beta_gamma": sp.Float(1.0), "beta_delta": sp.Float(0.5)}
        assert sp.simplify(k.law(p_, {}, at) - a * (s_ - d_)) == 0
        assert sp.simplify(k.law(p_, {"parallel": True}, at) - a * s_) == 0


def test_jenkins_in_parallel_with_a_shared_spring_is_found(tmp_path):
    """``fit`` names the Jenkins element at ``lower`` with its stiffness and slip force within 5 % and the
    NRMSE at the noise floor (the previous code: the carved-out loop could only soften ``lower``)."""
    t = np.arange(N) * DT
    rng = np.random.default_rng(5)
    b, a_ = butter(2, 2 * 4.0 * DT)
    u = lfilter(b, a_, rng.standard_normal(N))
    u = 12.0 * u / np.std(u)
    mp = tmp_path / "chain.py"
    mp.write_text(MODEL)
    tp = tmp_path / "truth.py"
    tp.write_text(MODEL + TRUTH.format(kj=KJ, dl=DELTA))
    r = lg.simulate(lg.build(lg.derive(lg.load_model(tp))), t, {"u": u}, params=TRUE, rtol=1e-9, atol=1e-12)
    cols = {"t": t, "u": u}
    for ch in ("pos1", "pos2"):
        y = np.asarray(r.outputs[ch])
        cols[ch] = y + NOISE * np.std(y) * rng.standard_normal(y.size)
    d = np.asarray(r.outputs["pos1"])
    assert np.max(np.abs(d)) > 2 * DELTA  # the slider slips in the record
    rec = write_record(tmp_path / "d.csv", cols)
    o = identify(str(mp), [str(rec)], log=lambda m: None, max_effects=1)
    rep = json.loads((write_report(o, tmp_path / "fit") / "report.json").read_text())
    assert [(e["kind"], e["site"]) for e in rep["effects"]] == [("jenkins", "lower")], rep["effects"]
    got = rep["effects"][0]["params"]
    assert got["stiffness"] == pytest.approx(KJ, rel=0.05)
    assert got["slip_force"] == pytest.approx(KJ * DELTA, rel=0.05)
    assert rep["after"]["params"]["k"] == pytest.approx(TRUE["k"], rel=0.02)
    assert rep["after"]["nrmse_total"] < 1.1 * NOISE
