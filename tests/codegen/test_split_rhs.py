"""The split right-hand side (``codegen.sections.split_rhs``): the temporaries of a long ``lg_rhs`` in
several functions passing the live ones through ``lg_T``.  A threshold of 0 forces the split on small
models; the compiled split body must give x' equal bit for bit to the unsplit one (the same statements
in the same order), for a model with half DOF (stages 0 and 1) and a double pendulum (mass matrix)."""
from __future__ import annotations

import re

import numpy as np
import pytest

import lagrange_gen as lg
from lagrange_gen.codegen import generate
from lagrange_gen.codegen import sections


def _split(eom, monkeypatch, piece_lines=3):
    monkeypatch.setattr(sections, "SPLIT_RHS_LINES", 0)
    monkeypatch.setattr(sections, "RHS_PIECE_LINES", piece_lines)
    return generate(eom)


@pytest.mark.parametrize("key", ["double_pendulum", "half_dof"])
def test_split_keeps_every_statement_and_its_order(eoms, monkeypatch, key):
    gen = _split(eoms(key), monkeypatch)
    spec = gen.spec
    sp = sections.split_rhs(spec)
    assert sp is not None and len(sp.pieces) >= 2
    assert [ln for p in sp.pieces for ln in p.lines] == list(spec.rhs.tmp0 + spec.rhs.tmp1)
    assert all(len(p.lines) <= 3 for p in sp.pieces)
    # every temporary a piece reads is its own or loaded from lg_T, stored there by an earlier piece
    stored: set = set()
    for p in sp.pieces:
        own = {ln.split("=")[0].strip() for ln in p.lines}
        loaded = {ln.split("=")[0].strip() for ln in p.load}
        slots = {re.search(r"lg_T\[(\d+)\]", ln).group(1) for ln in p.load}
        assert slots <= stored
        used = {w for ln in p.lines for w in re.findall(r"\bv\d+\b", ln.split("=", 1)[1])}
        assert used <= own | loaded
        stored |= {re.search(r"lg_T\[(\d+)\]", ln).group(1) for ln in p.store}
    text = gen.c_sources["lg_rhs.c"]
    assert text.count("static LG_NOINLINE void lg_rhs_piece") == len(sp.pieces)
    # not split under the threshold
    assert sections.split_rhs(spec, max_lines=10 ** 6) is None


def _xd(system, n=5):
    rng = np.random.default_rng(1)
    nw = len(system.inputs)
    out = []
    for _ in range(n):
        x = rng.normal(size=system.nx) * 0.3
        w = rng.normal(size=nw)
        buf = np.empty(system.nx)
        system.module.rhs(0.3, x, system.defaults, w, w * 0.5, w * 0.25, buf)
        out.append(buf.copy())
    return np.array(out)


@pytest.mark.slow
@pytest.mark.parametrize("key, inline", [("double_pendulum", None), ("half_dof", "0")])
def test_split_body_gives_the_same_rhs(eoms, monkeypatch, tmp_path, key, inline):
    eom = eoms(key)
    if inline is not None:
        monkeypatch.setenv("LAGRANGE_GEN_INLINE_RHS_LINES", inline)
    monkeypatch.setenv("LAGRANGE_GEN_BUILD_DIR", str(tmp_path / "whole"))
    whole = lg.build(eom, force=True)
    ref = _xd(whole)
    monkeypatch.setenv("LAGRANGE_GEN_BUILD_DIR", str(tmp_path / "split"))
    monkeypatch.setattr(sections, "SPLIT_RHS_LINES", 0)
    monkeypatch.setattr(sections, "RHS_PIECE_LINES", 2)
    split = lg.build(eom, force=True)
    bodies = list((tmp_path / "split").rglob("*_body.c"))
    assert bodies and all("lg_rhs_piece1(" in b.read_text() for b in bodies)
    assert not any("lg_rhs_piece" in b.read_text() for b in (tmp_path / "whole").rglob("*_body.c"))
    got = _xd(split)
    assert np.isfinite(ref).all()
    np.testing.assert_array_equal(got, ref)
