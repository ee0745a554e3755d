"""Freight car fidelity: flange contact and the bevelled-wedge yaw characteristic.

The laws are checked against their closed forms on the model's own elements
(examples/freight_18_9996.py), the flange once more through the compiled module (the session's
build of the car, shared with tests/seeds/test_freight_on_track.py), and the gamma = 0.05 car at 150 km/h,
which diverges without flange contact (docs/studies/freight_results.md, section 8.2), is run briefly with it.
The car's default is true dry friction (the wedges' and centre plates' friction on DryFriction
elements ``wz``, ``wy``, ``wpsi``); where a check is about the smoothed law it takes
examples/freight_18_9996_smooth.py (``fr.load_eom("smooth")``).
"""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "examples" / "freight_18_9996.py"


def _load(name: str):
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod                    # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def fr():
    return _load("freight_run")


@pytest.fixture(scope="module")
def model(fr):
    return fr.load_eom().model


@pytest.fixture(scope="module")
def model_smooth(fr):
    return fr.load_eom("smooth").model


@pytest.fixture(scope="module")
def system(fr):
    return lg.build(fr.load_eom())


def _law(model, name: str, values: dict[str, float]):
    """The element's force law f(d, v) as a numpy function, parameters substituted."""
    el = model.elements[name]
    sub = {s: values.get(s.name, v) for s, v in model.defaults.items()}
    return sp.lambdify(el.law_args, el.law.subs(sub), "numpy")


def test_flange_law_zero_inside_clearance_stiff_outside(model):
    """F = K_fl max(0, d - delta_fl): nothing within the clearance, K_fl per metre beyond it."""
    K, g = 50e6, 9e-3
    f = _law(model, "fl_112", {"K_fl": K, "delta_fl": g})
    d = np.linspace(-0.02, 0.02, 81)
    F = f(d, 0.0 * d)
    np.testing.assert_allclose(F, K * np.maximum(0.0, d - g), rtol=1e-12, atol=1e-9)
    assert np.all(F[np.abs(d) <= g] == 0.0)
    # the default model has no flange (K_fl = 0): the earlier results are unchanged
    assert np.all(_law(model, "fl_112", {})(d, 0.0 * d) == 0.0)


def test_flange_acts_on_the_wheel_moving_towards_its_rail(model):
    """Wheel j = 2 (right) closes on its rail when the wheelset moves right (+y), wheel j = 1 left."""
    y11 = next(c for c in model.q if c.func.__name__ == "y_K11")  # wheelset 11 lateral (before reduction)
    for j, sign in ((1, -1), (2, 1)):
        d = model.elements[f"fl_11{j}"].deflection
        assert sp.simplify(sp.diff(d, y11) - sign) == 0


@pytest.mark.slow
def test_flange_force_in_the_compiled_car(system):
    """Wheelset 11 displaced 10 mm right: the right flange carries K_fl (10 - 7) mm, the left none;
    at 5 mm (inside the 7 mm clearance) neither."""
    K, g = 50e6, 7e-3
    k12 = system.coordinates.index("q12")
    t = np.array([0.0, 1e-5])
    zero = {name: np.zeros_like(t) for name in system.inputs}
    for y, want in ((0.010, K * (0.010 - g)), (0.005, 0.0)):
        y0 = np.zeros(2 * len(system.coordinates))
        y0[k12] = y
        res = lg.simulate(system, t, inputs=zero, params={"K_fl": K, "delta_fl": g}, y0=y0)
        assert res.outputs["S_fl112"][0] == pytest.approx(want, rel=1e-9, abs=1e-6)
        assert res.outputs["S_fl111"][0] == 0.0
        assert res.outputs["d_fl111"][0] == pytest.approx(-y, rel=1e-12)


@pytest.mark.parametrize("friction", ["true", "smooth"])
def test_bevelled_wedge_yaw_characteristic(model, model_smooth, friction):
    """Moment of cpsi_1: K_cpsi d + K_cpsi1 max(d, 0) + K_cpsi2 min(d, 0), the smoothed corner within
    K s_psi / 2 of it (s_psi = 0.1 mrad), exact at d = 0, the slopes exact far out; the friction moment
    F_cpsi + F_sb beside it on DryFriction (``wpsi_1``, the default) or inside it as
    F_cpsi tanh(d'/w_f) (the smoothed law)."""
    model = model if friction == "true" else model_smooth
    K1, K2 = 500e3, 200e3
    vals = {"K_cpsi1": K1, "K_cpsi2": K2}
    f = _law(model, "cpsi_1", vals)
    pv = {s.name: float(v) for s, v in model.defaults.items()}
    s, F, w = pv["s_psi"], pv["F_cpsi"], pv["w_f"]
    d = np.array([-10e-3, -2e-3, -0.5e-3, 0.0, 0.5e-3, 2e-3, 10e-3])
    exact = K1 * np.maximum(d, 0.0) + K2 * np.minimum(d, 0.0)
    got = f(d, 0.0 * d)                     # the element's law adds to its linear K_cpsi d
    assert np.abs(got - exact).max() <= max(K1, K2) * s / 2
    assert got[3] == pytest.approx(0.0, abs=1e-9)
    far = np.abs(d) >= 2e-3
    # away from the corner the smoothing leaves a constant offset below (K1 + K2) s / 2
    np.testing.assert_allclose(got[far], exact[far], rtol=0, atol=(K1 + K2) * s / 2)
    # the stiffness steps: slope K1 on the positive side, K2 on the negative side
    assert (f(10e-3, 0.0) - f(5e-3, 0.0)) / 5e-3 == pytest.approx(K1, rel=1e-3)
    assert (f(-5e-3, 0.0) - f(-10e-3, 0.0)) / 5e-3 == pytest.approx(K2, rel=1e-3)
    if friction == "true":
        # no friction in the wedge's law: the moment F_cpsi + F_sb is the DryFriction element beside it
        assert f(0.0, 5 * w) == 0.0 and "wpsi_1" in model.elements
        assert model.elements["wpsi_1"].deflection == model.elements["cpsi_1"].deflection
        law = model.elements["wpsi_1"].law                 # StickSlip(rate, static, kinetic)
        assert type(law).__name__ == "StickSlip"
        F_sb = 2 * pv["mu_C"] * pv["K_0"] * pv["dz_0"] * pv["b_s"]
        for limit in law.args[1:3]:
            assert float(limit.subs(model.defaults)) == pytest.approx(F + F_sb, rel=1e-12)
    else:
        # the friction moment: F_cpsi tanh(v / w_f), an odd function of the rate
        assert f(0.0, 5 * w) == pytest.approx(F * np.tanh(5.0), rel=1e-9)
        assert f(0.0, -w) == pytest.approx(-F * np.tanh(1.0), rel=1e-9)
    # defaults K_cpsi1 = K_cpsi2 = 0: only the friction moment, as without the bevelled wedge
    assert _law(model, "cpsi_1", {})(5e-3, 0.0) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.slow
def test_gamma005_at_150_kmh_bounded_with_flange(fr, system):
    """gamma = 0.05, 150 km/h over 10 mm dips + 1 mm random track, the issue-14 set, 6 s.  Smoothed
    friction: the flanges take up the hunting (forces of tens of kN; measured 61 kN) and the wheel
    stays within the clearance plus the rail's deflection (K_fl in series with D_1y).  True friction
    (the default): the stuck wedges hold the bogies, the wheel stays inside the 7 mm clearance
    (measured 4.0 mm) and no flange touches in these 6 s."""
    studies = _load("freight_studies")
    run = studies.TrackRun(duration=6.0, settle=1.0, depth=10e-3, sigma=1e-3,
                           base={**studies.PAPER, "V": 150.0 / 3.6})
    m = run(lg.build(fr.load_eom("smooth")), {}, 1)
    assert m["diverged"] == 0.0
    assert m["fl_max"] > 1e3                     # the flange is in contact
    assert m["y_max"] < studies.PAPER["delta_fl"] + 0.2e6 / 20e6  # clearance + (200 kN / D_1y)
    assert m["peak_S_cy11"] < 1e5
    m = run(system, {}, 1)
    assert m["diverged"] == 0.0 and m["fl_max"] == 0.0
    assert 1e-3 < m["y_max"] < studies.PAPER["delta_fl"]
    assert m["peak_S_cy11"] < 1e5
