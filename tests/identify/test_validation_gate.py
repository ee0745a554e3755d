"""Candidates judged on validation records: the ``generalises`` gate and partial generalisation.

A load that acted during the training record only (a disturbance that does not repeat: a constant
load of 2 N on the force-driven mass, 20 % of the drive's standard deviation) is found without
validation records; with a validation record that lacks it the refit does not lower the validation
error and is rejected.
An effect that lowers the validation error by less than half of its training gain is kept and
reported as generalising only partly.
"""
from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.signal import butter, lfilter

import lagrange_gen as lg
from lagrange_gen.identify import identify, write_report
from lagrange_gen.identify.effects import Candidate, attach
from lagrange_gen.identify.generalise import PARTLY, ValidationSet, judge, partly_sentence

from _holds import TRUE, model_file
from _records import write_record


class _Fixed(ValidationSet):
    """Validation NRMSE by fit (no simulation)."""

    def __init__(self, values: dict):
        super().__init__([object()])
        self.values = values

    def nrmse(self, setup, res):
        return self.values[res.tag]


def _ctx(rss0, rss1, v0, v1):
    setup = SimpleNamespace(with_effect=lambda c: setup)
    return SimpleNamespace(setup=setup, cand=None, current=SimpleNamespace(rss=rss0, tag="0"),
                           refit=SimpleNamespace(rss=rss1, tag="1"), stats={}, validation=_Fixed({"0": v0, "1": v1}))


def test_judge_on_validation_records():
    ok, why = judge(_ctx(1.0, 0.1, 0.2, 0.25))  # worse on the validation records
    assert not ok and "does not lower the error on the validation records" in why
    ctx = _ctx(1.0, 0.1, 0.2, 0.1)  # 90 % on training, 75 % on validation: generalises
    assert judge(ctx) == (True, "") and not ctx.stats["validation"]["partly"]
    ctx = _ctx(1.0, 0.1, 0.2, 0.19)  # 90 % against 10 %: only partly
    assert judge(ctx) == (True, "") and ctx.stats["validation"]["partly"]
    v = ctx.stats["validation"]
    assert v["share_validation"] < PARTLY * v["share_training"]
    assert "generalises only partly" in partly_sentence(v)
    nothing = SimpleNamespace(validation=None, stats={})
    assert judge(nothing) == (True, "")


def _record(mp, path, seed, load: float):
    t = np.arange(2000) * 0.005
    rng = np.random.default_rng(seed)
    b, a = butter(2, 2 * 6.0 * 0.005)
    u = lfilter(b, a, rng.standard_normal(t.size))
    u *= 10.0 / np.std(u)
    m = lg.load_model(mp)
    if load:
        attach(m, Candidate("constant_force", ("x",), {}, label="x_dist"), {"force": load})
    r = lg.simulate(lg.build(lg.derive(m)), t, {"u": u}, params=TRUE, rtol=1e-9, atol=1e-12)
    cols = {"t": t, "u": u}
    for c in ("pos", "vel"):
        y = np.asarray(r.outputs[c])
        cols[c] = y + 0.01 * np.std(y) * rng.standard_normal(y.size)
    return write_record(path, cols)


@pytest.mark.slow
def test_a_load_of_the_training_record_only_is_rejected_on_validation(tmp_path):
    mp = model_file(tmp_path)
    train = _record(mp, tmp_path / "train.csv", 1, 2.0)
    test = _record(mp, tmp_path / "test.csv", 2, 0.0)
    o = identify(str(mp), [str(train)], log=lambda m: None, max_effects=1)
    assert [(s.scored.cand.kind, s.scored.cand.site) for s in o.steps] == [("constant_force", "x")]
    o = identify(str(mp), [str(train)], validate=[str(test)], log=lambda m: None, max_effects=1)
    assert not o.steps
    rep = json.loads((write_report(o, tmp_path / "fit") / "report.json").read_text())
    assert rep["effects"] == [] or all(e["kind"] == "intersample" for e in rep["effects"])
    load = [s for s in o.ranking if s.cand.kind == "constant_force"]
    gates = load[0].refit["gates"]
    assert gates[-1][0] == "generalises" and not gates[-1][1], gates
