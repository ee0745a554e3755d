"""A quarter car with a smooth suspension friction: the refit must recover it, and nothing else.

The truth's friction is ``250*tanh(v/v0)`` in the suspension, with suspension deflection rates of
~0.014 m/s RMS; the smoothing ``v0`` ranges from sharp (0.001 m/s, 0.07 of the RMS rate) to smooth
(0.01 m/s, 0.7 of the RMS rate).  Before the fix the refit bounded ``v0`` around a sharp start
(0.02 of the declared fit's RMS rate, itself biased low by the missing friction) and started from the
declared fit's collapsed suspension stiffness: it stalled at NRMSE ~0.16 (force 212-225 N, ks and
cs biased) and then accepted a 4.5 N harmonic load at 0.58 Hz and a negative cubic stiffness on the
leftover model error.  Now the friction is recovered within 5 % and nothing else is added.

A second check: the truth's friction has another smooth law of the same kind (``2/pi*atan``), and
the declared parameters are wrong: ``fit`` must add the friction and not invent a second effect for
the shape misfit that remains.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.signal import butter, lfilter

import lagrange_gen as lg
from lagrange_gen.identify import identify, write_report
from lagrange_gen.cli import fit as cli

from _records import QUARTER_CAR_SOURCE

MODEL = QUARTER_CAR_SOURCE
TRUE = {"ks": 1.6e4, "cs": 1000.0}
FC = 250.0
NOISE = 0.02


def _make(tmp: Path, law, seed: int = 2, n: int = 3000, dt: float = 0.002, amp: float = 0.0035):
    mp = tmp / "quarter_car.py"
    mp.write_text(MODEL)
    m = lg.load_model(mp)
    m.element("true_fric", deflection=m.elements["susp"].deflection, force=law)
    r_t = np.arange(n) * dt
    rng = np.random.default_rng(seed)
    b, a = butter(2, 0.06)
    w = lfilter(b, a, rng.standard_normal(n)) * amp
    r = lg.simulate(lg.build(lg.derive(m)), r_t, inputs={"w": w}, params=TRUE, rtol=1e-10, atol=1e-12)
    cols = {"t": r_t, "w": w}
    for c in ("acc_body", "acc_wheel", "defl"):
        y = r.outputs[c]
        cols[c] = y + NOISE * np.std(y) * rng.standard_normal(n)
    data = tmp / "data.csv"
    np.savetxt(data, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments="")
    return mp, data


def _run(tmp: Path, law, **kw):
    mp, data = _make(tmp, law, **kw)
    o = identify(str(mp), [str(data)], log=lambda m: None, max_effects=2)
    out = write_report(o, tmp / "fit-out")
    return json.loads((out / "report.json").read_text()), out


@pytest.mark.slow
@pytest.mark.parametrize("v0", [0.001, 0.01])
def test_smooth_friction_in_a_quarter_car(tmp_path, v0):
    rep, out = _run(tmp_path, lambda d, v: FC * sp.tanh(v / v0))
    assert [(e["kind"], e["site"]) for e in rep["effects"]] == [("coulomb_friction", "susp")], rep["effects"]
    eff = rep["effects"][0]["params"]
    assert abs(eff["force"] - FC) < 0.05 * FC                          # within 5 %
    assert abs(eff["v0"] - v0) < 0.2 * v0                              # the smoothing too
    assert abs(rep["after"]["params"]["ks"] - TRUE["ks"]) < 0.05 * TRUE["ks"]
    assert abs(rep["after"]["params"]["cs"] - TRUE["cs"]) < 0.1 * TRUE["cs"]
    for c, e in rep["after"]["nrmse"].items():
        assert e < 1.1 * NOISE, (c, e)                                 # at the noise floor
    assert rep["before"]["nrmse_total"] > 10 * rep["after"]["nrmse_total"]
    # candidates: one entry per (kind, site), and per mode for the input reconstructions (zoh, foh)
    keys = [(c["kind"], c["site"], c.get("mode")) for c in rep["candidates"]]
    assert sorted(k[2] for k in keys if k[0] == "intersample") == ["foh", "zoh"]
    assert len(keys) == len(set(keys))
    # the augmented model has a name of its own
    aug = lg.load_model(out / "model_augmented.py")
    assert aug.name == "quarter_car_augmented"
    lg.derive(aug)


@pytest.mark.slow
def test_other_smooth_friction_law_and_wrong_parameters_add_only_the_friction(tmp_path):
    """Friction as 2/pi*atan (not the library's tanh): the shape misfit must not buy a second effect."""
    rep, _ = _run(tmp_path, lambda d, v: FC * 2 / sp.pi * sp.atan(v / 0.005), seed=5)
    assert [(e["kind"], e["site"]) for e in rep["effects"]] == [("coulomb_friction", "susp")], rep["effects"]
    assert abs(rep["effects"][0]["params"]["force"] - FC) < 0.25 * FC  # a tanh law stands in for atan
    assert rep["after"]["nrmse_total"] < 0.1 * rep["before"]["nrmse_total"]
    assert rep["after"]["nrmse_total"] < 2.5 * NOISE


def test_empty_free_list_is_refused(tmp_path, capsys):
    mp = tmp_path / "quarter_car.py"
    mp.write_text(MODEL)
    data = tmp_path / "d.csv"
    t = np.arange(200) * 0.01
    np.savetxt(data, np.column_stack([t, 0 * t, 0 * t, 0 * t, 0 * t]), delimiter=",",
               header="t,w,acc_body,acc_wheel,defl", comments="")
    p = argparse.ArgumentParser()
    cli.add_arguments(p)
    out = tmp_path / "out"
    for free in ("", " , "):
        rc = cli.main(p.parse_args([str(mp), str(data), "--out", str(out), "--quiet", "--free", free]))
        err = capsys.readouterr().err
        assert rc == 1 and "--free" in err and "names no parameter" in err, err
        assert not out.exists()
    with pytest.raises(lg.ModelError, match="names no parameter"):
        identify(str(mp), [str(data)], free=[], log=lambda m: None)
