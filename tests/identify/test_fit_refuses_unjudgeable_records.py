"""``fit`` does not give a silent wrong answer on records it cannot judge
(rows of docs/bad_inputs.md).

Noise-free data from the exact model adds no effect (materiality against the signal, not only
against a noise estimate that is ~0 there); a parameter the outputs do not determine is called
unidentifiable; too few samples, and a time column in milliseconds, are warned about, in
``report.json`` (``warnings``), ``report.md`` and the log.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import butter, lfilter

import lagrange_gen as lg
from _records import QUARTER_CAR_SOURCE, write_record
from lagrange_gen.identify import identify, write_report
from lagrange_gen.identify.effects import Candidate
from lagrange_gen.identify.gates import GATES, RefitContext, evaluate, rules_text

QUARTER_CAR = QUARTER_CAR_SOURCE

ONE = '''"""One mass on a spring and damper, driven by a force; a gain that only an unmeasured output uses."""
from lagrange_gen import Model
model = Model("lg_one_hard")
t = model.t
m = model.parameter("m", 2.0)
k = model.parameter("k", 800.0, free=True)
c = model.parameter("c", 8.0, free=True)
g_out = model.parameter("g_out", 3.0, free=True)
x = model.coordinate("x")
f = model.input("f")
model.kinetic_energy = m*x.diff(t)**2/2
model.element("spring", deflection=x, stiffness=k, damping=c)
model.load("drive", along=x, force=f)
model.output("pos", x)
model.output("pos_scaled", g_out*x)
'''
TRUE_ONE = {"k": 1000.0, "c": 10.0}


def _one_record(tmp: Path, n: int = 1500, dt: float = 0.002, t_scale: float = 1.0, name: str = "d.csv",
                noise: float = 0.01) -> tuple[Path, Path]:
    mp = tmp / "one.py"
    mp.write_text(ONE)
    t = np.arange(n) * dt
    f = 10 * np.sin(2 * np.pi * 2.0 * t) + 6 * np.sin(2 * np.pi * 7.3 * t)
    r = lg.simulate(lg.build(lg.derive(lg.load_model(mp))), t, inputs={"f": f}, params=TRUE_ONE,
                    rtol=1e-10, atol=1e-12)
    rng = np.random.default_rng(3)
    pos = r.outputs["pos"] + noise * np.std(r.outputs["pos"]) * rng.standard_normal(n)
    return mp, write_record(tmp / name, {"t": t * t_scale, "f": f, "pos": pos})


def _run(tmp: Path, mp: Path, data: Path, free=None, **kw):
    msgs: list[str] = []
    o = identify(str(mp), [str(data)], free=free, log=msgs.append, **kw)
    out = write_report(o, tmp / "fit-out", replace=True)
    return o, json.loads((out / "report.json").read_text()), (out / "report.md").read_text(), msgs


@pytest.mark.slow
def test_noise_free_exact_model_adds_nothing(tmp_path):
    # before, a cubic stiffness (k3 ~ 1e5, forces of ~1e-4 N) and a 6 mN friction were added
    mp = tmp_path / "quarter_car.py"
    mp.write_text(QUARTER_CAR)
    n, dt = 3000, 0.002
    t = np.arange(n) * dt
    rng = np.random.default_rng(2)
    b, a = butter(2, 0.06)
    w = lfilter(b, a, rng.standard_normal(n)) * 0.0035
    r = lg.simulate(lg.build(lg.derive(lg.load_model(mp))), t, inputs={"w": w}, params={"ks": 1.6e4, "cs": 1000.0},
                    rtol=1e-10, atol=1e-12)
    data = write_record(tmp_path / "d.csv", {"t": t, "w": w, **{c: r.outputs[c] for c in ("acc_body", "acc_wheel", "defl")}})
    o, rep, md, _ = _run(tmp_path, mp, data, max_effects=2)
    assert rep["effects"] == [], rep["effects"]
    assert rep["after"] == rep["before"]
    assert abs(rep["before"]["params"]["ks"] - 1.6e4) < 1e-3 * 1.6e4
    assert "material against the signal" in md
    assert rules_text() in md  # the report's rules are the gates' own descriptions


def test_gates_return_their_reasons():
    """Each gate answers passed, its name and why; the run stops at the first failure."""
    cand = Candidate("coulomb_friction", ("susp",), {"v0": 0.01}, init={"force": 5.0, "v0": 0.01})
    ctx = RefitContext(None, None, cand, None, {"force": 5.0, "v0": 0.01}, 10.0)
    ctx.stats = {"p": 1e-9, "F": 50.0, "share": 0.9, "contribution": 40.0, "signal": 1e-6}
    got = evaluate(ctx)
    assert [(g.gate, g.passed) for g in got] == [("fitted", True), ("physical", True), ("significant", True),
                                                 ("material", True), ("material against the signal", False)]
    assert "negligible against the signal" in got[-1].reason and got[-1].gate == GATES[4].name
    ctx.values = {"force": -5.0, "v0": 0.01}
    got = evaluate(ctx)
    assert len(got) == 2 and not got[-1].passed and "force = -5" in got[-1].reason


@pytest.mark.slow
def test_parameter_that_does_not_change_the_outputs_is_unidentifiable(tmp_path):
    # before, g_out got a standard error of 0
    mp, data = _one_record(tmp_path)
    o, rep, md, msgs = _run(tmp_path, mp, data, max_effects=1)
    assert o.before.unidentifiable == ["g_out"]
    assert math.isinf(o.before.se["g_out"])
    assert o.before.se["k"] > 0 and math.isfinite(o.before.se["k"])
    assert abs(rep["before"]["params"]["k"] - 1000.0) < 0.01 * 1000.0
    assert any("'g_out' is unidentifiable" in w for w in rep["warnings"]), rep["warnings"]
    assert any(m.startswith("warning: ") and "g_out" in m for m in msgs)
    assert "| g_out | 3 | 3 | unidentifiable |" in md
    assert rep["before"]["unidentifiable"] == ["g_out"] and rep["before"]["std_errors"]["g_out"] is None
    assert rep["before"]["std_errors"]["k"] > 0
    assert not any("'k'" in w for w in rep["warnings"])


@pytest.mark.slow
def test_too_few_samples_are_warned_about(tmp_path):
    # a 12-row record fitted without a word
    mp, data = _one_record(tmp_path, n=12)
    o, rep, md, msgs = _run(tmp_path, mp, data, free=["k", "c"], max_effects=1)
    assert any(w.startswith("too few samples for the free parameters: 12 sample(s)") for w in rep["warnings"]), rep["warnings"]
    assert "too few samples" in md
    assert any("too few samples" in m for m in msgs)


@pytest.mark.slow
def test_time_in_milliseconds_is_warned_about(tmp_path):
    # t in ms gave NRMSE 1.0 without a word
    # no search on the mis-scaled record: the warning comes from the record and the declared fit alone
    # (an effect search over a 3000 s record of 7 Hz dynamics was most of the suite's slowest test)
    # (200 samples: a 400 s record of 7 Hz dynamics in the fit's simulations)
    mp, data = _one_record(tmp_path, n=200, t_scale=1000.0)
    o, rep, md, msgs = _run(tmp_path, mp, data, free=["k", "c"], max_effects=0)
    hits = [w for w in rep["warnings"] if "slower than the model's fastest mode" in w]
    assert hits and "time unit" in hits[0], rep["warnings"]
    # the same record in seconds: no such warning
    mp, data = _one_record(tmp_path, name="s.csv")
    o, rep, md, msgs = _run(tmp_path, mp, data, free=["k", "c"], max_effects=1)
    assert rep["warnings"] == [], rep["warnings"]


@pytest.mark.slow
def test_record_shorter_than_the_slowest_time_constant_is_warned_about(tmp_path):
    # t in kiloseconds (a record 1000x too short) is the other direction
    mp, data = _one_record(tmp_path, t_scale=1e-3, name="k.csv")
    o, rep, md, msgs = _run(tmp_path, mp, data, free=["k", "c"], max_effects=1)
    assert any("shorter than the model's slowest time constant" in w for w in rep["warnings"]), rep["warnings"]


@pytest.mark.slow
def test_parameter_ending_at_a_bound_is_warned_about(tmp_path):
    # a parameter pinned at its bound was reported as an estimate without a word
    mp, data = _one_record(tmp_path)
    mp.write_text(ONE.replace('model.parameter("k", 800.0, free=True)',
                              'model.parameter("k", 400.0, free=True, bounds=(100.0, 500.0))'))
    o, rep, md, msgs = _run(tmp_path, mp, data, free=["k", "c"], max_effects=1)
    assert o.before.at_bound["k"][0] == "upper" and o.before.at_bound["k"][1] == pytest.approx(500.0)
    assert any("'k' ended at its upper bound (500)" in w for w in rep["warnings"]), rep["warnings"]
    assert not any("'c'" in w for w in rep["warnings"])
