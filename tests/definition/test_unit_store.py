"""The unit store in the cache (``units/*.json``) is checked like the build and translation caches.

An edited record (one digit of a factor) or a NaN written into it is detected, not used, and the
unit is parsed again, with a warning that names the store (never blamed on the model file).
"""
from __future__ import annotations

import json

import pytest

from lagrange_gen import Model


@pytest.fixture
def store(tmp_path, monkeypatch):
    from lagrange_gen.definition import units

    monkeypatch.setenv("LAGRANGE_GEN_CACHE_DIR", str(tmp_path))
    units._forget()
    assert units.si_factor("kN/m") == pytest.approx(1e3)   # parsed once: the store holds its record
    path = units._store_path()
    yield units, path
    monkeypatch.undo()
    units._forget()


def _edit(path, unit, factor):
    data = json.loads(path.read_text())
    data[unit]["factor"] = factor
    path.write_text(json.dumps(data))


@pytest.mark.parametrize("factor", [1001.0, float("nan"), float("inf"), 0.0])
def test_an_edited_unit_record_is_detected_and_parsed_again(store, factor):
    units, path = store
    _edit(path, "kN/m", factor)
    units._forget()                                          # a new process reads the edited store
    with pytest.warns(UserWarning, match=r"unit store .*units-.*\.json held a bad record for 'kN/m'"):
        m = Model("edited")
        ks = m.parameter("ks", 16.0, unit="kN/m")
    assert m.defaults[ks] == 16000.0                         # not 16016, not NaN
    # the store is repaired: the next process reads it without a warning
    units._forget()
    rec = json.loads(path.read_text())["kN/m"]
    assert rec["factor"] == 1000.0 and "check" in rec
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert units.si_factor("kN/m") == 1000.0


def test_an_intact_store_is_read_without_warning_or_parsing(store, monkeypatch):
    units, path = store
    units._forget()
    monkeypatch.setattr(units, "_parse", lambda unit: pytest.fail(f"{unit} parsed again"))
    assert units.si_factor("kN/m") == 1000.0
