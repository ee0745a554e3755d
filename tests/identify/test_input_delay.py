"""The input delay effect kind: a transport delay of 1.5 samples on a zoh record.

Closed form of the record: the delayed zero-order hold ``u(t - 1.5 h)`` is itself a zero-order
hold on the grid of half samples (``u_floor((j - 3)/2)`` on ``[j h/2, (j+1) h/2)``), so its
response is the textbook c2d of that grid (``simulate(method="exact")``), read at every other
time.  ``fit`` must find the delay at the input, within 2 % of 1.5 samples, with the declared
parameters within 1 %; the delayed trial of the simulator must equal that closed form.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

import lagrange_gen as lg
from lagrange_gen.identify import identify, write_report
from lagrange_gen.identify.sim import TrialInputs

from _holds import TRUE, model_file, system
from _records import write_record

H = 0.01
DELAY = 1.5  # samples


@pytest.fixture(scope="module")
def msd(tmp_path_factory):
    return system(tmp_path_factory.mktemp("msd_delay"))


def _delayed_record(sys_, n: int, seed: int, noise: float = 0.01):
    """``(t, u, pos)``: the response to ``u(t - DELAY h)`` held per sample, by the exact discretisation."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * H
    u = 10.0 * rng.normal(size=n)
    j = np.arange(2 * n)
    u2 = u[np.clip((j - int(2 * DELAY)) // 2, 0, None)]  # the delayed hold on the half-sample grid
    r = lg.simulate(sys_, j * H / 2, {"u": u2}, params=TRUE, method="exact", intersample="zoh")
    y = np.asarray(r.outputs["pos"])[::2]
    return t, u, y + noise * np.std(y) * rng.normal(size=n)


def test_delayed_trial_is_the_shifted_hold():
    t = np.arange(6) * H
    u = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    tr, idx = TrialInputs(t, {"u": u}, {"u": "zoh"}).delayed({"u": DELAY * H})
    assert np.allclose(tr.t[idx], t)
    # the jumps at t_k + 1.5 h are knots
    assert np.allclose(tr.t, np.array([0.0, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0]) * H)
    # on each interval u(t - 1.5 h); the first sample before the record starts
    assert tr.inputs["u"].tolist() == [1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 3.0, 3.0, 4.0, 4.0]
    tf, _ = TrialInputs(t, {"u": u}, {"u": "foh"}).delayed({"u": DELAY * H})
    assert np.allclose(tf.inputs["u"], np.interp(tf.t - DELAY * H, t, u))


@pytest.mark.slow
def test_input_delay_of_one_and_a_half_samples_on_a_zoh_record(msd, tmp_path):
    t, u, y = _delayed_record(msd, 400, 7)
    rec = write_record(tmp_path / "d.csv", {"t": t, "u": u, "pos": y})
    o = identify(str(model_file(tmp_path, "zoh", delayable=True)), [str(rec)], log=lambda m: None, max_effects=1)
    d = json.loads((write_report(o, tmp_path / "out") / "report.json").read_text())
    assert [(e["kind"], e["site"]) for e in d["effects"]] == [("input_delay", "u")], d["effects"]
    p = d["effects"][0]["params"]
    assert p["samples"] == pytest.approx(DELAY, rel=0.02)
    assert p["delay"] == pytest.approx(DELAY * H, rel=0.02)
    for n, v in TRUE.items():
        assert d["after"]["params"][n] == pytest.approx(v, rel=0.01)
    assert d["after"]["nrmse_total"] < 0.015  # the noise floor (1 %)
    assert d["before"]["nrmse_total"] > 3 * d["after"]["nrmse_total"]
    src = (tmp_path / "out" / "model_augmented.py").read_text()
    assert "input_delays" in src
