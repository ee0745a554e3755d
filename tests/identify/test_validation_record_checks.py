"""Validation records (``fit --validate``) get the training records' checks: a time column in
milliseconds is warned about, an extra column is named (log, report.json ``warnings`` and the
validation's ``ignored_columns``).  One short fit (no effect search), shared by the checks.
"""
from __future__ import annotations

import numpy as np
import pytest

from _records import write_record
from test_fit_refuses_unjudgeable_records import TRUE_ONE, _one_record, _run


@pytest.mark.slow
def test_validation_records_are_checked_like_the_training_records(tmp_path):
    mp, train = _one_record(tmp_path, n=400, name="train.csv")
    _, good = _one_record(tmp_path, n=300, name="good.csv", noise=0.02)
    _, ms = _one_record(tmp_path, n=200, name="ms.csv", t_scale=1000.0)
    data = np.genfromtxt(good, delimiter=",", names=True)
    extra = write_record(tmp_path / "extra.csv", {"t": data["t"], "f": data["f"], "pos": data["pos"],
                                                  "temperature": 20.0 + 0 * data["t"]})
    o, rep, md, msgs = _run(tmp_path, mp, train, free=["k", "c"], max_effects=0,
                            validate=[str(good), str(ms), str(extra)])
    val = rep.get("validation") or o.validation
    warns = val["warnings"]
    assert any(w.startswith(f"validation record {str(ms)!r} is sampled every") and "time unit" in w for w in warns), warns
    assert any(f"validation record {str(extra)!r}: column(s) 'temperature' are neither t" in w for w in warns), warns
    assert not any(str(good) in w for w in warns), warns                 # the good record: no warning
    assert val["ignored_columns"] == {str(extra): ["temperature"]}
    assert set(warns) <= set(rep["warnings"])                           # in the report too
    assert any("warning: validation record" in m for m in msgs)
    assert TRUE_ONE["k"] * 0.9 < rep["before"]["params"]["k"] < TRUE_ONE["k"] * 1.1
