"""The Cython module's translation and its compiled object are shared by the models of one feature set,
whatever their sizes (``lagrange_gen.builder.build``: translation cache), each module keeping its own names,
sizes and numbers, and a damaged cached object is compiled again, never linked."""
from __future__ import annotations

import numpy as np
import pytest

import lagrange_gen as lg

pytestmark = pytest.mark.slow  # every test compiles modules of its own


def _oscillator(name: str, k: float, n: int = 1, pname: str = "k"):
    """n unit masses, each on its own spring of stiffness ``pname``."""
    m = lg.Model(name)
    t = m.t
    mass, stiff = m.parameters(**{"m": 2.0, pname: k})
    zs = [m.coordinates(f"z{i}") for i in range(n)]
    m.kinetic_energy = sum(mass * z.diff(t) ** 2 / 2 for z in zs)
    for i, z in enumerate(zs):
        m.element(f"spring{i}", deflection=z, stiffness=stiff)
    return lg.derive(m)


def test_models_of_one_feature_set_share_the_compiled_module(tmp_path, monkeypatch):
    from lagrange_gen.builder.toolchain import INLINE_RHS_ENV

    monkeypatch.setenv("LAGRANGE_GEN_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv(INLINE_RHS_ENV, "0")  # these right-hand sides are small: not inlined, shared
    out = tmp_path / "out"
    a = lg.build(_oscillator("lg_share_a", 800.0), out=out)
    assert a.timings["cython"] > 0 and a.timings["wrapper_cc_cpu"] > 0
    # another name, parameter name, default and size (3 masses): no Cython, no compile of the module
    b = lg.build(_oscillator("lg_share_b", 900.0, n=3, pname="k_b"), out=out)
    assert b.timings["cython"] == 0 and b.timings["wrapper_cc_cpu"] == 0
    assert b.module_path.read_bytes() != a.module_path.read_bytes()
    # both loaded in one process: each module is its own (init function, names, sizes, defaults, numbers)
    x, w = np.array([0.1, 0.0]), np.zeros(0)
    assert a.module.__name__ == a.module_name and b.module.__name__ == b.module_name
    assert (a.module.NAME, b.module.NAME) == ("lg_share_a", "lg_share_b")
    assert (a.module.NX, b.module.NX, a.module.PARAMS, b.module.PARAMS) == (2, 6, ("m", "k"), ("m", "k_b"))
    assert b.params == ("m", "k_b") and b.module.STATE_NAMES[:3] == ("z0", "z1", "z2")
    assert a.module.rhs(0.0, x, a.defaults, w, w, w)[1] == pytest.approx(-800.0 * 0.1 / 2.0, rel=1e-14)
    xb = np.array([0.1, 0.2, 0.3, 0.0, 0.0, 0.0])
    assert b.module.rhs(0.0, xb, b.defaults, w, w, w)[3:] == pytest.approx(-900.0 * xb[:3] / 2.0, rel=1e-14)
    # the integrators run with the sizes of each module (read at run time): the closed form cos(w t)
    t = np.linspace(0.0, 1.0, 11)
    r = lg.simulate(b, t, y0=xb, rtol=1e-10, atol=1e-12)
    assert r.q == pytest.approx(xb[:3, None] * np.cos(np.sqrt(450.0) * t[None, :]), abs=1e-7)
    assert "lg_share_b" in b.module.__doc__ and b.module.ModuleStatusError.__module__ == b.module_name
    # a damaged cached object (or translation) is not used: compiled again
    for f in (tmp_path / "cache" / "cython").glob("*.o"):
        f.write_bytes(b"not an object file")
    c = lg.build(_oscillator("lg_share_c", 700.0), out=out)
    assert c.timings["wrapper_cc_cpu"] > 0
    assert c.module.rhs(0.0, x, c.defaults, w, w, w)[1] == pytest.approx(-700.0 * 0.1 / 2.0, rel=1e-14)


def test_inline_rhs_option_compiles_the_models_own_module(tmp_path, monkeypatch):
    """By default (LAGRANGE_GEN_INLINE_RHS_LINES unset: 1000) a small right-hand side is compiled into
    the module's unit (to be inlined by the integrators); that object is the model's own, never
    another model's.  ``0`` shares it instead, and the setting keys the module."""
    from lagrange_gen.builder.toolchain import INLINE_RHS_ENV

    monkeypatch.setenv("LAGRANGE_GEN_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv(INLINE_RHS_ENV, raising=False)
    out = tmp_path / "out"
    a = lg.build(_oscillator("lg_inline_a", 800.0), out=out)
    b = lg.build(_oscillator("lg_inline_b", 900.0, n=2), out=out)
    assert b.timings["cython"] == 0 and b.timings["wrapper_cc_cpu"] > 0  # translation shared, object not
    x, w = np.array([0.1, 0.0]), np.zeros(0)
    assert a.module.rhs(0.0, x, a.defaults, w, w, w)[1] == pytest.approx(-800.0 * 0.1 / 2.0, rel=1e-14)
    xb = np.array([0.1, 0.2, 0.0, 0.0])
    assert b.module.rhs(0.0, xb, b.defaults, w, w, w)[2:] == pytest.approx(-900.0 * xb[:2] / 2.0, rel=1e-14)
    t = np.linspace(0.0, 1.0, 11)
    r = lg.simulate(b, t, y0=xb, rtol=1e-10, atol=1e-12)
    assert r.q == pytest.approx(xb[:2, None] * np.cos(np.sqrt(450.0) * t[None, :]), abs=1e-7)
    monkeypatch.setenv(INLINE_RHS_ENV, "0")  # the setting keys the module: shared, another module
    c = lg.build(_oscillator("lg_inline_a", 800.0), out=out)
    assert c.hash != a.hash and c.timings["wrapper_cc_cpu"] > 0
