"""Rig records: the other input reconstructions as candidates, multi-rate inputs.

A record made with first-order-hold inputs (the triangle hold of the textbook c2d) and fitted with
``zoh`` declared: of the alternatives scored (``foh``, ``spline``) the ``foh`` one explains the
residual to the noise floor and is taken.  An input sampled at half the rate of the output (empty
cells between) is held from its own samples: the fit recovers the truth as on a complete record.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

import lagrange_gen as lg
from lagrange_gen.identify import identify, write_report
from lagrange_gen.identify.sim import TrialInputs

from _holds import TRUE, model_file, record, system


@pytest.fixture(scope="module")
def msd(tmp_path_factory):
    return system(tmp_path_factory.mktemp("msd_rigs"))


@pytest.mark.slow
def test_foh_record_fitted_under_zoh_takes_the_foh_candidate(msd, tmp_path):
    rec = record(msd, tmp_path / "foh.csv", 0.01, 3.0, 51, mode="foh")
    o = identify(str(model_file(tmp_path, "zoh")), [str(rec)], log=lambda m: None, max_effects=0)
    d = json.loads((write_report(o, tmp_path / "out") / "report.json").read_text())
    assert d["effects"][0] == {"kind": "intersample", "site": "u", "params": {"mode": "foh"},
                               "evidence": d["effects"][0]["evidence"]}
    assert d["intersample"] == {"u": "foh"}
    iv = {c["mode"]: c["score"] for c in d["candidates"] if c["kind"] == "intersample"}
    assert set(iv) == {"foh", "spline"} and iv["foh"] > iv["spline"]
    assert d["candidates"][0]["mode"] == "foh"
    assert d["after"]["nrmse_total"] < 0.013 < 0.5 * d["before"]["nrmse_total"]
    for n, v in TRUE.items():
        assert d["after"]["params"][n] == pytest.approx(v, rel=0.01)


def test_multi_rate_input_is_held_from_its_own_samples():
    t = np.arange(5) * 0.1
    u = np.array([1.0, np.nan, 3.0, np.nan, 5.0])
    assert TrialInputs(t, {"u": u}, {"u": "zoh"}).inputs["u"].tolist() == [1.0, 1.0, 3.0, 3.0, 5.0]
    assert np.allclose(TrialInputs(t, {"u": u}, {"u": "foh"}).inputs["u"], [1.0, 2.0, 3.0, 4.0, 5.0])
    v = np.array([np.nan, 2.0, np.nan, 4.0, np.nan])  # before the first own sample: its value
    assert TrialInputs(t, {"u": v}, {"u": "zoh"}).inputs["u"].tolist() == [2.0, 2.0, 2.0, 4.0, 4.0]
    tr = TrialInputs(t, {"u": u}, {"u": "zoh"})
    assert np.isnan(tr.raw["u"]).sum() == 2


@pytest.mark.slow
def test_multi_rate_input_record_is_fitted(msd, tmp_path):
    """pos at 200 Hz, the force u at 100 Hz (held: empty cells at every other row)."""
    rng = np.random.default_rng(61)
    n, h = 600, 0.005
    t = np.arange(n) * h
    own = 10.0 * rng.normal(size=n // 2)
    u = np.repeat(own, 2)  # the force as applied: held over two output samples
    y = np.asarray(lg.simulate(msd, t, {"u": u}, params=TRUE, method="exact", intersample="zoh").outputs["pos"])
    y = y + 0.01 * np.std(y) * rng.normal(size=n)
    rows = ["t,u,pos"] + [f"{float(t[i])!r},{repr(float(u[i])) if i % 2 == 0 else ''},{float(y[i])!r}" for i in range(n)]
    p = tmp_path / "mr.csv"
    p.write_text("\n".join(rows) + "\n")
    o = identify(str(model_file(tmp_path, "zoh")), [str(p)], log=lambda m: None, max_effects=0)
    assert o.hold["accepted"] is False
    for k, v in TRUE.items():
        assert o.before.values[k] == pytest.approx(v, rel=0.01)
    assert o.before.nrmse["pos"] == pytest.approx(0.01, rel=0.3)


@pytest.mark.slow
def test_long_record_search_window(msd, tmp_path, monkeypatch):
    """A record above SEARCH_SAMPLES is searched on a window (the first part of every record, at the
    whole records' channel scales) and refitted on the whole record: the same truth, and a note."""
    from lagrange_gen.identify import search

    a = record(msd, tmp_path / "a.csv", 0.01, 6.0, 81)
    b = record(msd, tmp_path / "b.csv", 0.005, 2.0, 82)
    monkeypatch.setattr(search, "SEARCH_SAMPLES", 300)
    monkeypatch.setattr(search, "MIN_WINDOW", 50)
    o = identify(str(model_file(tmp_path, "zoh")), [str(a), str(b)], log=lambda m: None, max_effects=1)
    assert o.notes and "first 300 of the 1000 samples" in o.notes[0]
    assert [r.t.size for r in o.before_setup.records] == [600, 400] == [tr.t.size for tr in o.after_setup.trials]
    assert o.before.residual.size == 1000 and o.steps == []
    for k, v in TRUE.items():
        assert o.before.values[k] == pytest.approx(v, rel=0.01)
    w = search.window(o.before_setup, 300)
    assert [r.t.size for r in w.records] == [180, 120] and w.scales == o.before_setup.scales
    assert np.array_equal(w.trials[1].t, o.before_setup.trials[1].t[:120])


def test_a_reconstruction_the_first_order_step_rejects_is_not_refitted(msd, tmp_path):
    """The linearised refit (one simulation and the declared fit's Jacobian) tells the alternatives apart:
    on a first-order-hold record fitted under ``zoh`` the ``foh`` one removes most of the excess, on a
    record held as declared neither alternative comes near the material share, and neither is refitted."""
    from lagrange_gen.identify import holdout, search
    from lagrange_gen.identify.fit import fit
    from lagrange_gen.identify.trace import MIN_SHARE, noise_rss

    for mode, want in (("foh", {"foh"}), ("zoh", set())):   # (spline is close to foh on the foh record)
        rec = record(msd, tmp_path / f"{mode}.csv", 0.01, 3.0, 51, mode=mode)
        _, _, _, setup = search.prepare(str(model_file(tmp_path, "zoh")), [str(rec)], None, "auto")
        base = fit(setup)
        rss_noise, _ = noise_rss(setup, base.residual)
        share = {m: holdout._linear_share(holdout._with_modes(setup, {"u": m}), base, rss_noise)
                 for m in ("foh", "spline")}
        assert want <= {m for m, s in share.items() if s >= MIN_SHARE}, share
        if not want:
            assert max(share.values()) < MIN_SHARE / 2, share
    logs = []
    o = identify(str(model_file(tmp_path, "zoh")), [str(tmp_path / "zoh.csv")], log=logs.append, max_effects=0)
    assert not o.hold["accepted"]
    assert all("not refitted" in a["evidence"] for a in o.hold["alternatives"]), o.hold["alternatives"]
