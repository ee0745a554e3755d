"""Contact tables in models: sympy table functions, their C form, wheel forces."""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from lagrange_gen import track
from lagrange_gen.track import TrackError
from lagrange_gen.track.wheel_rail import data_file
from lagrange_gen.track.wheel_rail.model_contact import ProfileContact, nadal_limit


@pytest.fixture(scope="module")
def pc():
    w = track.WheelProfile.read(data_file("MBench_S1002_v3.prw"))
    r = track.RailProfile.read(data_file("MBench_UIC60_v3.prr"))
    return ProfileContact(track.ContactGeometry(w, r, wheel_radius=0.475).table(0.015, 5e-5))


def test_pieces_follow_the_table(pc):
    T = pc.table
    ys = np.random.default_rng(5).uniform(-0.015, 0.015, 3000)
    for q, tol in (("r_right", 3e-6), ("delta_r", 3e-6), ("tan_left", 3e-3), ("roll", 3e-6)):
        assert np.max(np.abs(pc.evaluate(q, ys) - T(q, ys))) < tol
        # the jumps are kept: values on either side of each jump as the table has them
        for j in T.jumps:
            for d in (-1e-9, 1e-9):
                assert pc.evaluate(q, j + d) == pytest.approx(T(q, j + d), abs=2 * tol)
    assert np.isnan(pc.evaluate("r_right", 0.0151))


def test_function_derivatives_and_numeric_form(pc):
    y = sp.Symbol("y")
    e = pc.expr("r_right", y)
    d = sp.diff(e, y)
    assert d.func is pc.function("r_right", 1, True) and d.args == e.args   # same segment selector
    assert sp.diff(pc.function("r_right")(y), y).func is pc.function("r_right", 1)
    assert sp.diff(pc.expr("r_right", y), y, 4) == 0           # cubic pieces
    f, fd = sp.lambdify(y, e), sp.lambdify(y, d)
    for y0 in (-0.0071, 0.0012, 0.0093):
        h = 1e-7
        assert fd(y0) == pytest.approx((f(y0 + h) - f(y0 - h)) / (2 * h), rel=1e-5, abs=1e-9)
    assert math.isnan(f(0.02))


def test_c_form_is_a_binary_search_table(pc):
    from lagrange_gen.codegen.printer import CPrinter
    y = sp.Symbol("y")
    code = CPrinter({y: "x[0]"}).doprint(pc.function("tan_right")(y))
    n = len(pc.pieces("tan_right"))
    assert code.startswith("({ static const double X_[%d]" % (n + 1)) and "(x[0])" in code
    assert "while (hi_ - lo_ > 1)" in code and "NAN" in code
    # the located form: one table (the groups between the side's jumps, each with a linear piece out
    # to each table end it does not reach), the segment chosen by the selector's value
    code = CPrinter({y: "x[0]"}).doprint(pc.expr("tan_right", y))
    ng = len(pc.breaks("tan_right")) + 1
    assert code.count("static const double X_[") == 2                  # the index's search, the value's pieces
    m = len(pc._groups("tan_right")[1])
    assert m >= n + 2 * (ng - 1) and code.count("static const double X_[%d]" % (m + 1)) == 2
    assert "x[0] < 0.000209110814332961" in code


def test_wheel_forces(pc):
    y, Q, xi = sp.symbols("y Q xi")
    fw = pc.wheel_forces("right", y, Q, 0, xi, f11=8e6, f22=8e6, mu=0.3, law="kalker")
    at = {y: 0.0065, Q: 1e5, xi: 0.0}
    tan = float(pc.evaluate("tan_right", 0.0065))
    assert math.degrees(math.atan(tan)) > 60                    # on the flange
    assert float(fw["Yn"].subs(at)) == pytest.approx(-1e5 * tan, rel=1e-12)  # pushes the wheel inward
    assert float(fw["YQ"].subs(at)) == pytest.approx(tan, rel=1e-12)
    assert nadal_limit(math.radians(70), 0.3) == pytest.approx((math.tan(math.radians(70)) - 0.3)
                                                                / (1 + 0.3 * math.tan(math.radians(70))))
    fl = pc.wheel_forces("left", y, Q, 0, xi, f11=8e6, f22=8e6)
    assert float(fl["Yn"].subs({y: -0.0065, Q: 1e5, xi: 0.0})) == pytest.approx(1e5 * tan, rel=1e-6)
    with pytest.raises(TrackError, match="side must be"):
        pc.delta_radius("middle", y)
    with pytest.raises(TrackError, match="law must be"):
        pc.wheel_forces("right", y, Q, 0, xi, f11=1, f22=1, law="fastsim")


@pytest.mark.slow
def test_compiled_model_with_a_table_matches_numpy(pc):
    """A mass on the table's delta_r as a spring law, compiled, against scipy on the same pieces."""
    import lagrange_gen as lg
    from scipy.integrate import solve_ivp

    model = lg.Model("wr_table_spring")
    x = model.coordinate("x")
    model.kinetic_energy = 10.0 * x.diff(model.t) ** 2 / 2
    model.load("spring", along=x, force=-2.0e4 * pc.expr("delta_r", x))
    system = lg.build(lg.derive(model))
    t = np.linspace(0.0, 0.5, 501)
    res = lg.simulate(system, t, y0=[0.004, 0.0], rtol=1e-10, atol=1e-13)
    ref = solve_ivp(lambda _t, s: [s[1], -2.0e4 * pc.evaluate("delta_r", s[0]) / 10.0], (0, 0.5), [0.004, 0.0],
                    t_eval=t, rtol=1e-11, atol=1e-14, max_step=1e-3)
    assert np.max(np.abs(res.q[0] - ref.y[0])) < 2e-7
    with pytest.raises(lg.SimulationError):
        lg.simulate(system, t, y0=[0.02, 0.0])                   # beyond the table: NaN, not extrapolated
