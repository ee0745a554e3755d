"""Effects attach to a ``Model`` object: one load and one derivation per model per fit.

``fit`` loads the model file once (the command line's default folder name comes from that same
object), derives it once as declared (its sites), attaches every candidate effect to that object
(:meth:`Superset.attach`, nothing written or executed) and derives the result once: the superset
model it compiles.  The written ``model_augmented.py`` is checked against the objects in
``tests/identify/test_effect_contract.py`` (every kind) and ``tests/identify/test_hysteresis_kinds.py`` (a fit).
"""
from __future__ import annotations

import argparse
import json

import pytest

import lagrange_gen.identify.fit as fit_mod
import lagrange_gen.identify.search as search_mod
import lagrange_gen.definition.loader as loader_mod
from lagrange_gen.cli import fit as cli
from lagrange_gen.identify.effects import Candidate, Superset, attach, source_lines

from _holds import model_file, record, system


def _counting(monkeypatch):
    calls = {"load": [], "derive": []}

    def wrap(fn, key):
        def inner(arg, *a, **k):
            calls[key].append(arg)
            return fn(arg, *a, **k)
        return inner

    load = wrap(loader_mod.load_model, "load")
    monkeypatch.setattr(loader_mod, "load_model", load)
    monkeypatch.setattr(search_mod, "load_model", load)
    derive = wrap(fit_mod.derive, "derive")
    monkeypatch.setattr(fit_mod, "derive", derive)
    monkeypatch.setattr(search_mod, "derive", derive)
    return calls


@pytest.mark.slow
def test_one_load_and_one_derivation_per_model(tmp_path, monkeypatch):
    sys_ = system(tmp_path)
    rec = record(sys_, tmp_path / "d.csv", 0.01, 3.0, 1)
    mp = model_file(tmp_path, "zoh")  # the record's hold, declared: nothing to find
    calls = _counting(monkeypatch)
    args = argparse.Namespace(model=str(mp), data=[str(rec)], out=None, free=None, max_effects=0, quiet=True)
    monkeypatch.chdir(tmp_path)
    assert cli.main(args) == 0
    assert len(calls["load"]) == 1, calls["load"]
    # the declared model, then the same object with every candidate effect attached (the superset)
    assert len(calls["derive"]) == 2
    assert calls["derive"][0] is calls["derive"][1] is not None
    rep = json.loads((tmp_path / "fit-c1_msd" / "report.json").read_text())
    assert rep["model"] == "c1_msd" and rep["effects"] == []


def test_superset_attaches_objects_and_writes_the_same_placement(tmp_path):
    """The superset's objects (what fit compiles) and its source lines name the same parameters,
    coordinates, elements and loads."""
    from lagrange_gen.definition.loader import load_model

    m = load_model(model_file(tmp_path))
    before = set(m.names)
    sup = Superset({"spring": True}, ["x"], before, outputs=list(m.outputs), inputs=["u"])
    sup.attach(m)
    added = set(m.names) - before
    src = "\n".join(sup.lines())
    assert added and all(repr(n) in src for n in added)
    # element kinds with an internal state: a coordinate, its unit damper and its drive per element
    for short in ("boucwen", "jenkins"):
        assert {f"{sup.prefix}_{short}_spring_s0", f"{sup.prefix}_{short}_spring_s0_c",
                f"{sup.prefix}_{short}_spring_s0_drive"} <= added


def test_attach_refuses_a_name_in_use(tmp_path):
    from lagrange_gen.common.errors import ModelError
    from lagrange_gen.definition.loader import load_model

    m = load_model(model_file(tmp_path))
    c = Candidate("coulomb_friction", ("spring",), {"v0": 0.1}, label="spring_friction")
    attach(m, c, {"force": 1.0, "v0": 0.1})
    with pytest.raises(ModelError, match="already used"):
        attach(m, c, {"force": 1.0, "v0": 0.1})
    assert any("spring_friction_force" in ln for ln in source_lines(c, {"force": 1.0}, True))
