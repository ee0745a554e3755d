"""Validation on records the fit did not see, and multi-rate records.

The validation NRMSE is the model fitted on the training records, simulated on the validation
record with its parameters held and only that record's initial state estimated: on a record of the
truth's model with 1 % noise it is the noise floor (0.01); an accepted change (here the input
reconstruction) must lower it, and the report says whether it did.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from lagrange_gen.common.errors import DataError
from lagrange_gen.identify import identify, write_report
from lagrange_gen.cli import fit as cli
from lagrange_gen.identify.data import check_against

from _holds import TRUE, model_file, record, system


@pytest.fixture(scope="module")
def msd(tmp_path_factory):
    return system(tmp_path_factory.mktemp("msd_v"))


@pytest.mark.slow
def test_validation_keys_and_numbers(msd, tmp_path):
    """Two training records (different rates and lengths), one validation record, all zoh; fitted
    with splines declared: the intersample effect is taken and generalises."""
    a = record(msd, tmp_path / "a.csv", 0.01, 3.0, 21)
    b = record(msd, tmp_path / "b.csv", 0.005, 2.0, 22)
    v = record(msd, tmp_path / "v.csv", 0.01, 2.5, 23)
    o = identify(str(model_file(tmp_path)), [str(a), str(b)], validate=[str(v)], log=lambda m: None)
    d = json.loads((write_report(o, tmp_path / "out") / "report.json").read_text())
    val = d["validation"]
    assert val["files"] == [str(v)]
    for key in ("before", "after"):
        assert set(val[key]) == {"nrmse", "nrmse_total"}
        assert set(val[key]["nrmse"]) == {"pos"}
        assert val[key]["nrmse_total"] == pytest.approx(val[key]["nrmse"]["pos"])
    assert val["after"]["nrmse_total"] < 0.013  # the noise floor of the validation record (1 %)
    assert val["before"]["nrmse_total"] > 3 * val["after"]["nrmse_total"]
    assert [(e["kind"], e["site"], e["generalises"]) for e in val["effects"]] == [("intersample", "u", True)]
    assert val["effects"][0]["nrmse_total_with"] == pytest.approx(val["after"]["nrmse_total"])
    assert val["notes"] == []
    assert d["samples"] == 300 + 400


@pytest.mark.slow
def test_validation_cli_and_mismatched_channels(msd, tmp_path, capsys):
    a = record(msd, tmp_path / "a.csv", 0.01, 2.0, 31)
    v = record(msd, tmp_path / "v.csv", 0.01, 2.0, 32, every_vel=1)  # measures vel too
    import argparse

    p = argparse.ArgumentParser()
    cli.add_arguments(p)
    args = p.parse_args([str(model_file(tmp_path, "zoh")), str(a), "--validate", str(v), "--out",
                         str(tmp_path / "o"), "--max-effects", "0", "--quiet"])
    assert cli.main(args) == 1
    assert "validation record" in capsys.readouterr().err


@pytest.mark.slow
def test_multi_rate_record(msd, tmp_path):
    """pos at every sample, vel at every 4th only (empty cells between): the fit uses each channel
    at its own sample times and recovers the truth; NRMSE per channel over its own samples."""
    rec = record(msd, tmp_path / "mr.csv", 0.01, 3.0, 41, every_vel=4)
    r = check_against(rec, ["u"], ["pos", "vel"])
    assert np.isnan(r.measured["vel"]).sum() == 300 - 75
    assert np.isfinite(r.measured["pos"]).all()
    o = identify(str(model_file(tmp_path, "zoh")), [str(rec)], max_effects=0, log=lambda m: None)
    for n, v in TRUE.items():
        assert o.before.values[n] == pytest.approx(v, rel=0.01)
    assert o.before.nrmse["vel"] == pytest.approx(0.01, rel=0.3)
    assert o.before.nrmse["pos"] == pytest.approx(0.01, rel=0.3)


def test_multi_rate_refusals(tmp_path):
    rows = ["t,u,pos,vel"] + [f"{k * 0.01},1.0,{0.001 * k},{'' if k % 2 else 0.5 * k}" for k in range(20)]
    ok = tmp_path / "ok.csv"
    ok.write_text("\n".join(rows) + "\n")
    assert np.isnan(check_against(ok, ["u"], ["pos", "vel"]).measured["vel"]).sum() == 10
    nan = tmp_path / "nan.csv"
    nan.write_text(ok.read_text().replace(",0.0\n", ",nan\n", 1))
    with pytest.raises(DataError, match="NaN or infinite"):
        check_against(nan, ["u"], ["pos", "vel"])
    allempty = tmp_path / "e.csv"
    allempty.write_text("\n".join(["t,u,pos,vel"] + [f"{k * 0.01},1.0,{0.001 * k}," for k in range(20)]) + "\n")
    with pytest.raises(DataError, match="'vel' have no sample at all"):
        check_against(allempty, ["u"], ["pos", "vel"])


def _friction_records(d, n_records: int, seeds, n: int = 400, h: float = 0.01):
    """Records of the truth with a Coulomb friction of 30 % of the spring force's std in the spring
    (smoothing 10 % of the RMS rate), simulated by the fit's own simulator, 1 % noise on pos."""
    from lagrange_gen.identify.effects import Candidate
    from lagrange_gen.identify.search import prepare
    from lagrange_gen.identify.sim import TrialInputs

    from _records import write_record

    mf = model_file(d, "zoh")
    rng = np.random.default_rng(seeds[0])
    tiny = write_record(d / "tiny.csv", {"t": np.arange(20) * h, "u": rng.normal(size=20), "pos": rng.normal(size=20)})
    _, _, _, setup = prepare(str(mf), [str(tiny)], None, "auto")
    sim, pidx = setup.sim, {nm: k for k, nm in enumerate(setup.sim.param_names)}
    out, truth = [], None
    for k, seed in enumerate(seeds):
        rng = np.random.default_rng(seed)
        t = np.arange(n) * h
        u = 10.0 * rng.normal(size=n)
        trial = TrialInputs(t, {"u": u}, {"u": "zoh"})
        p = setup.vector(TRUE)
        if truth is None:  # the friction sized once, from the first record's frictionless response
            o = sim.simulate_batch(trial, p[:, None], np.zeros((sim.nx, 1)))
            i = sim.element_names.index("spring")
            truth = {"force": 0.3 * float(np.std(o["force"][i, 0])),
                     "v0": 0.1 * float(np.sqrt(np.mean(o["v"][i, 0] ** 2)))}
        for nm, val in setup.superset.expand(Candidate("coulomb_friction", ("spring",), {}), truth).items():
            p[pidx[nm]] = val
        y = sim.simulate_batch(trial, p[:, None], np.zeros((sim.nx, 1)))["outputs"][sim.output_names.index("pos"), 0]
        y = y + 0.01 * np.std(y) * rng.normal(size=n)
        out.append(write_record(d / f"fr{k}.csv", {"t": t, "u": u, "pos": y}))
    return mf, out, truth


@pytest.mark.slow
def test_friction_found_on_training_generalises_to_validation(tmp_path):
    """Training record with a friction effect; the validation record (another input) shows that the
    friction found generalises: it lowers the validation NRMSE to the noise floor."""
    mf, (train, valid), truth = _friction_records(tmp_path, 2, (71, 72))
    o = identify(str(mf), [str(train)], validate=[str(valid)], log=lambda m: None, max_effects=1)
    d = json.loads((write_report(o, tmp_path / "out") / "report.json").read_text())
    assert [(e["kind"], e["site"]) for e in d["effects"]] == [("coulomb_friction", "spring")], d["effects"]
    assert d["effects"][0]["params"]["force"] == pytest.approx(truth["force"], rel=0.15)
    val = d["validation"]
    assert [(e["kind"], e["site"], e["generalises"]) for e in val["effects"]] == [("coulomb_friction", "spring", True)]
    assert val["after"]["nrmse_total"] < 0.015 < 0.5 * val["before"]["nrmse_total"]
    assert val["notes"] == []
