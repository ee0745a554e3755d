"""Closed-form checks of the effect kinds of real rigs (input reconstructions, delays, rig effects).

The recovery of every kind at its site is in ``tests/identify/test_effect_contract.py``; here the laws
themselves are checked against closed forms, through the model source ``model_augmented.py``
would hold (no compiled module: derivation and linearisation only).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen.identify.effects import KINDS, PREAMBLE, At, Candidate, source_lines

BASE = '''"""One mass on a spring and damper to the ground."""
from lagrange_gen import Model
model = Model("lg_rig_one_mass")
t = model.t
M, K, C = model.parameters(M=1000.0, K=4.0e5, C=0.0)
x = model.coordinate("x")
w = model.input("w")
model.kinetic_energy = M*x.diff(t)**2/2
model.element("susp", deflection=x - w, stiffness=K, damping=C)
model.output("acc", x.diff(t, 2))
model.output("pos", x)
'''


def _augmented(tmp_path, cand: Candidate, values: dict):
    src = BASE + "\n" + "\n".join(PREAMBLE + source_lines(cand, values, False)) + "\n"
    p = tmp_path / "model_augmented.py"
    p.write_text(src)
    return lg.load_model(p)


def _sorted(ev: np.ndarray) -> np.ndarray:
    return np.array(sorted(ev, key=lambda z: (round(z.imag, 6), round(z.real, 6))))


@pytest.mark.parametrize("m,f,zeta", [(100.0, 10.0, 0.0), (250.0, 8.0, 0.05)])
def test_flexible_mode_is_a_mass_on_a_spring_and_damper(tmp_path, m, f, zeta):
    """The normalised mode coordinate gives the eigenvalues of the physical two-mass system."""
    cand = Candidate("flexible_mode", ("x",), {"frequency": f, "damping_ratio": zeta}, label="x_flex")
    model = _augmented(tmp_path, cand, {"mass": m, "frequency": f, "damping_ratio": zeta})
    lin = lg.linearize(lg.derive(model))
    got = _sorted(np.linalg.eigvals(lin.A))
    # the physical system: masses M (on K to the ground) and m (on k = m w^2, c = 2 zeta m w to M)
    Mb, Kb = 1000.0, 4.0e5
    w = 2 * math.pi * f
    k, c = m * w ** 2, 2 * zeta * m * w
    Mm = np.diag([Mb, m])
    Km = np.array([[Kb + k, -k], [-k, k]])
    Cm = np.array([[c, -c], [-c, c]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(Mm, Km), -np.linalg.solve(Mm, Cm)]])
    want = _sorted(np.linalg.eigvals(A))
    assert np.allclose(got, want, rtol=1e-9, atol=1e-8), (got, want)


def test_flexible_mode_switched_off_leaves_the_model_unchanged(tmp_path):
    cand = Candidate("flexible_mode", ("x",), {"frequency": 10.0, "damping_ratio": 0.02}, label="x_flex")
    model = _augmented(tmp_path, cand, {"mass": 0.0, "frequency": 10.0, "damping_ratio": 0.02})
    ev = np.linalg.eigvals(lg.linearize(lg.derive(model)).A)
    w0 = math.sqrt(4.0e5 / 1000.0)
    # the declared mass keeps its undamped frequency; the mode's coordinate only follows it
    assert np.min(np.abs(np.abs(ev) - w0)) < 1e-9 * w0


def test_backlash_spring_is_slack_inside_the_gap(tmp_path):
    gap = 2.0e-3
    cand = Candidate("backlash", ("susp",), {}, label="susp_backlash")
    model = _augmented(tmp_path, cand, {"gap": gap})
    k = 4.0e5
    el = model.elements["susp"]
    for dd in (-5e-3, -2.5e-3, -1e-3, 0.0, 1.5e-3, 2e-3, 4e-3):
        law = KINDS["backlash"].law({"gap": sp.Float(gap)}, {}, At(d=sp.Float(dd), stiffness=el.stiffness))
        extra = float(sp.sympify(law).subs(
            {s: model.parameter_info[s.name].value for s in sp.sympify(el.stiffness).free_symbols}))
        total = k * dd + extra
        want = 0.0 if abs(dd) <= gap else k * (dd - math.copysign(gap, dd))
        assert total == pytest.approx(want, abs=1e-9), dd


def test_asymmetric_damping_slopes(tmp_path):
    """``c v + asym |v|``: slope c + asym in rebound (v > 0), c - asym in compression."""
    cand = Candidate("asymmetric_damping", ("susp",), {"c_base": 3000.0}, label="susp_asym")
    for v in (-0.3, 0.2):
        f = 3000.0 * v + float(KINDS["asymmetric_damping"].law({"asym": sp.Float(1200.0)}, {}, At(v=sp.Float(v))))
        assert f / v == pytest.approx(1800.0 if v < 0 else 4200.0)
    rep = cand.report_params({"asym": 1200.0})
    assert rep["c_compression"] == pytest.approx(1800.0) and rep["c_rebound"] == pytest.approx(4200.0)
    _augmented(tmp_path, cand, {"asym": 1200.0})  # the source loads


def test_asymmetric_damping_slopes_follow_the_final_fit(tmp_path):
    """The slopes are reported about the element's damping of the final fit: a later effect that
    refits ``C`` (Coulomb friction after the asymmetry, EMPS) must not leave them at the value of
    the round the asymmetry was accepted in."""
    from types import SimpleNamespace

    base = lg.load_model(_write(tmp_path, BASE))
    cand = Candidate("asymmetric_damping", ("susp",), {"c_base": 3000.0}, label="susp_asym")
    final = SimpleNamespace(params={"M": 1000.0, "K": 4.0e5, "C": 1500.0})
    KINDS["asymmetric_damping"].finalise(cand, SimpleNamespace(model=base), final)
    rep = cand.report_params({"asym": 200.0})
    assert rep["c_compression"] == pytest.approx(1300.0) and rep["c_rebound"] == pytest.approx(1700.0)


def _write(tmp_path, src: str):
    p = tmp_path / "model_base.py"
    p.write_text(src)
    return p


def test_stribeck_curve_limits():
    """Break-away force at rest (just above the smoothing), kinetic force at high rate."""
    p = {"force": 100.0, "dstatic": 60.0, "stribeck_velocity": 0.01, "v0": 1e-5}
    f = lambda v: float(KINDS["stribeck_friction"].law({k: sp.Float(x) for k, x in p.items()}, {},  # noqa: E731
                                                        At(v=sp.Float(v))))
    assert f(1e-3) == pytest.approx(100.0 + 60.0 * math.exp(-0.01), rel=1e-6)  # (v/vs)^2 = 0.01
    assert f(0.1) == pytest.approx(100.0, rel=1e-9)
    assert f(-0.1) == pytest.approx(-100.0, rel=1e-9)
    rep = Candidate("stribeck_friction", ("susp",), {}).report_params(
        {"force": 100.0, "dstatic": 60.0, "stribeck_velocity": 0.01, "v0": 1e-5})
    assert rep["static_force"] == pytest.approx(160.0) and rep["force"] == pytest.approx(100.0)


def test_sensor_gain_scales_its_channel(tmp_path):
    cand = Candidate("sensor_gain", ("pos",), {}, label="pos_sgain")
    model = _augmented(tmp_path, cand, {"dgain": 0.25})
    x = model.q[0]
    g = sp.simplify(model.outputs["pos"] / x)
    assert float(g.subs({s: model.parameter_info[s.name].value for s in g.free_symbols})) == pytest.approx(1.25)
    assert cand.report_params({"dgain": 0.25}) == {"gain": 1.25}


def test_flexible_modes_at_two_coordinates_are_independent():
    """A kind with its own coordinates has every parameter per site: two modes do not share a frequency."""
    from lagrange_gen.identify.effects import Superset
    sup = Superset({"susp": True}, ["x1", "x2"], {"x1", "x2", "susp"}, outputs=["acc"])
    a = sup.expand(Candidate("flexible_mode", ("x1",), {"frequency": 9.0, "damping_ratio": 0.02}), {"mass": 5.0})
    b = sup.expand(Candidate("flexible_mode", ("x2",), {"frequency": 11.0, "damping_ratio": 0.04}), {"mass": 2.0})
    assert not set(a) & set(b)
    assert sorted(a.values()) == [0.02, 5.0, 9.0] and sorted(b.values()) == [0.04, 2.0, 11.0]
    src = "\n".join(sup.lines())
    modes = [ln for ln in sup.lines() if ln.startswith("_lg_z_") and "model.coordinate(" in ln]
    assert len(modes) == 2 and all(n in src for n in list(a) + list(b))  # one mode coordinate per coordinate
