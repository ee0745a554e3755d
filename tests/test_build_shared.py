"""The Cython module's translation and its compiled object are shared by the models of one structure
(``lagrange_gen.build``: translation cache), each module keeping its own names and numbers, and a
damaged cached object is compiled again, never linked."""
from __future__ import annotations

import numpy as np
import pytest

import lagrange_gen as lg


def _oscillator(name: str, k: float):
    m = lg.Model(name)
    t = m.t
    mass, stiff = m.parameters(m=2.0, k=k)
    z = m.coordinates("z")
    m.kinetic_energy = mass * z.diff(t) ** 2 / 2
    m.element("spring", deflection=z, stiffness=stiff)
    return lg.derive(m)


def test_models_of_one_structure_share_the_compiled_module(tmp_path, monkeypatch):
    from lagrange_gen import toolchain

    monkeypatch.setenv("LAGRANGE_GEN_CACHE_DIR", str(tmp_path / "cache"))
    out = tmp_path / "out"
    a = lg.build(_oscillator("lg_share_a", 800.0), out=out)
    assert a.timings["cython"] > 0 and a.timings["wrapper_cc_cpu"] > 0
    # a small right-hand side is compiled into the module's unit: the translation is shared, not the object
    b0 = lg.build(_oscillator("lg_share_b0", 900.0), out=out)
    assert b0.timings["cython"] == 0 and b0.timings["wrapper_cc_cpu"] > 0
    monkeypatch.setattr(toolchain, "INLINE_BODY_LINES", 0)  # as for a large model: bodies apart, object shared
    lg.build(_oscillator("lg_share_a2", 800.0), out=out)
    b = lg.build(_oscillator("lg_share_b", 900.0), out=out)  # other name and default, same structure
    assert b.timings["cython"] == 0 and b.timings["wrapper_cc_cpu"] == 0
    # both loaded in one process: each module is its own (init function, names, defaults, numbers)
    x, w = np.array([0.1, 0.0]), np.zeros(0)
    assert a.module.__name__ == a.module_name and b.module.__name__ == b.module_name
    assert (a.module.NAME, b.module.NAME) == ("lg_share_a", "lg_share_b")
    assert a.module.rhs(0.0, x, a.defaults, w, w, w)[1] == pytest.approx(-800.0 * 0.1 / 2.0, rel=1e-14)
    assert b.module.rhs(0.0, x, b.defaults, w, w, w)[1] == pytest.approx(-900.0 * 0.1 / 2.0, rel=1e-14)
    assert "lg_share_b" in b.module.__doc__ and b.module.ModuleStatusError.__module__ == b.module_name
    # a damaged cached object (or translation) is not used: compiled again
    for f in (tmp_path / "cache" / "cython").glob("*.o"):
        f.write_bytes(b"not an object file")
    c = lg.build(_oscillator("lg_share_c", 700.0), out=out)
    assert c.timings["wrapper_cc_cpu"] > 0
    assert c.module.rhs(0.0, x, c.defaults, w, w, w)[1] == pytest.approx(-700.0 * 0.1 / 2.0, rel=1e-14)
