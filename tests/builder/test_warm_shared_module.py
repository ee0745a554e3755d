"""``lagrange_gen.builder.warm``: the shared Cython module of a feature set compiled ahead of first use, so that
a first build of a model compiles only its own expression bodies."""
from __future__ import annotations

import numpy as np
import pytest

import lagrange_gen as lg
from lagrange_gen.common.errors import BuildError


def _two_masses(name: str):
    """Two masses joined by a spring, the first on a spring to the ground (no input)."""
    m = lg.Model(name)
    t = m.t
    m1, m2, k1, k2 = m.parameters(m1=1.0, m2=2.0, k1=100.0, k2=50.0)
    a, b = m.coordinates(["a", "b"])
    m.kinetic_energy = m1 * a.diff(t) ** 2 / 2 + m2 * b.diff(t) ** 2 / 2
    m.element("ground", deflection=a, stiffness=k1)
    m.element("link", deflection=b - a, stiffness=k2)
    return lg.derive(m)


@pytest.mark.slow
def test_warm_then_first_build_compiles_only_the_bodies(tmp_path, monkeypatch):
    from lagrange_gen.builder.warm import warm

    from lagrange_gen.builder.toolchain import INLINE_RHS_ENV

    monkeypatch.setenv("LAGRANGE_GEN_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv(INLINE_RHS_ENV, "0")  # a small model shares the warmed module only without inlining
    rows = warm([(False, True)])
    assert len(rows) == 1 and not rows[0]["cached"] and rows[0]["cython_s"] > 0 and rows[0]["cc_cpu_s"] > 0
    again = warm([(False, True)])  # kept: nothing is translated or compiled a second time
    assert again[0]["cached"] and again[0]["cython_s"] == 0
    s = lg.build(_two_masses("lg_warm_two"), out=tmp_path / "out")
    assert s.timings["cython"] == 0 and s.timings["wrapper_cc_cpu"] == 0 and s.timings["cc_cpu"] > 0
    x = np.array([0.01, 0.02, 0.0, 0.0])
    xd = s.module.rhs(0.0, x, s.defaults, np.zeros(0), np.zeros(0), np.zeros(0))
    assert xd[2:] == pytest.approx([(-100.0 * 0.01 + 50.0 * 0.01) / 1.0, -50.0 * 0.01 / 2.0], rel=1e-14)
    assert s.module.STATE_NAMES == ("a", "b", "a_dot", "b_dot") and s.module.NX == 4
    assert s.params == s.module.PARAMS == ("m1", "m2", "k1", "k2")


def test_warm_without_a_writable_cache_is_a_build_error(tmp_path, monkeypatch):
    from lagrange_gen.builder.warm import warm

    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("LAGRANGE_GEN_CACHE_DIR", str(blocker))
    with pytest.raises(BuildError, match="translation cache"):
        warm([(False, True)])


def test_warm_feature_sets_are_checked_and_each_warmed_once(tmp_path, monkeypatch):
    """A feature set that is not an ``(inputs, jacobian)`` pair of bools is a BuildError before anything
    is compiled; one listed twice is warmed once (its row once), not a FileExistsError."""
    from lagrange_gen.builder import toolchain
    from lagrange_gen.builder.warm import warm

    monkeypatch.setenv("LAGRANGE_GEN_CACHE_DIR", str(tmp_path / "cache"))
    for bad in ([(True,)], [(False, True, 1)], [("yes", True)], [None]):
        with pytest.raises(BuildError, match="feature set"):
            warm(bad)
    calls = []

    def cached(source, header, *args, **kw):  # as if the object were in the cache: nothing compiled
        calls.append(source)
        return tmp_path / "none.o", None

    monkeypatch.setattr(toolchain, "wrapper_object", cached)
    rows = warm([(False, False), (False, False)])
    assert len(calls) == 1 and [(r["inputs"], r["jacobian"], r["cached"]) for r in rows] == [(False, False, True)]
