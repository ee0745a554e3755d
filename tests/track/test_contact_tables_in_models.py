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


def test_saturated_creep_caps_kalker_and_stays_linear_in_a_rate(pc):
    """law='saturated': Kalker's forces at small creepage, the magnitude mu N (beta - beta^2/3 +
    beta^3/27) below beta = 3 and mu N beyond (Shen-Hedrick-Elkins), C2 at beta = 3; with the
    saturation at a creepage without a rate ``w`` the force is linear in ``w`` (the half-DOF rule)."""
    from lagrange_gen.codegen.printer import CPrinter
    from lagrange_gen.track.wheel_rail.model_contact import BETA_0, creep_saturation

    b = sp.Symbol("b")
    e = creep_saturation(b)
    f = sp.lambdify(b, e)
    for bv in (0.0, 0.5, 1.0, 2.9, 3.0, 3.1, 10.0):
        want = 1 - bv / 3 + bv * bv / 27 if bv < 3 else 1 / bv
        assert f(bv) == pytest.approx(want, rel=1e-14)
    for k in (1, 2):                                                     # C2 at beta = 3
        dk = sp.lambdify(b, sp.diff(e, b, k))
        assert dk(3 - 1e-9) == pytest.approx(dk(3 + 1e-9), rel=1e-6, abs=1e-9)
    code = CPrinter({b: "x[0]"}).doprint(sp.diff(e, b))
    assert "b_ < 3.0" in code and "Piecewise" not in code
    y, Q, xi, w = sp.symbols("y Q xi w")
    mu, f22, N = 0.3, 1e7, 1e5
    fw = pc.wheel_forces("right", y, Q, 0, xi + w, f11=f22, f22=f22, mu=mu, law="saturated",
                         saturation_creepage=(0, xi), saturation_load=N)
    assert sp.diff(fw["Fy"], w, 2) == 0                                  # linear in the rate w
    Fc = sp.lambdify((y, Q, xi, w), fw["Fy"] * sp.sqrt(1 + pc.tan_angle("right", y) ** 2))  # in the contact plane
    assert Fc(0.001, 1e5, 1e-9, 0) == pytest.approx(-f22 * 1e-9, rel=1e-6)   # Kalker's slope at zero creepage
    for xv in (1e-3, 5e-3, 0.02, 0.2):
        b2 = (f22 * xv / (mu * N)) ** 2
        beta = b2 / math.sqrt(b2 + BETA_0 ** 2)
        mag = mu * N * (beta - beta ** 2 / 3 + beta ** 3 / 27) if beta < 3 else mu * N
        assert -Fc(0.001, 1e5, xv, 0) * beta / (f22 * xv / (mu * N)) == pytest.approx(mag, rel=1e-9)
        assert abs(Fc(0.001, 1e5, xv, 0)) <= mu * N * (1 + 6e-8)
    with pytest.raises(TrackError, match="law='saturated' only"):
        pc.wheel_forces("right", y, Q, 0, xi, f11=1, f22=1, law="kalker", saturation_load=N)


def test_tables_are_emitted_once_as_module_data(pc):
    """The generated C defines each table's arrays once (lg_data.c) and every call site reads them
    by name: no ``static const`` copy per call (the freight car's C was 10.8 MB of such copies)."""
    import lagrange_gen as lg
    from lagrange_gen.codegen.emit import generate

    model = lg.Model("wr_table_data")
    x = model.coordinate("x")
    model.kinetic_energy = 10.0 * x.diff(model.t) ** 2 / 2
    model.load("spring", along=x, force=-2.0e4 * pc.expr("delta_r", x) - 1e3 * pc.expr("tan_right", x) * pc.expr("r_right", x))
    gen = generate(lg.derive(model))
    tables = gen.spec.tables
    assert tables and len({a.name for a in tables}) == len(tables)
    text = "\n".join(v for k, v in gen.c_sources.items() if k != "lg_data.c")
    assert "static const double X_[" not in text and "static const double C_[" not in text
    data = gen.c_sources["lg_data.c"]
    for a in tables:
        assert data.count(f"LG_HIDDEN const {a.ctype} {a.name}[{a.size}] = {{") == 1
        assert f"LG_HIDDEN extern const {a.ctype} {a.name}[{a.size}];" in gen.c_sources["lg_rhs.c"]
    assert sum(a.size for a in tables if a.ctype == "double") >= 4 * len(pc.pieces("r_right"))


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
    # a run that moves out of the table: a non-finite right-hand side, not a "step size underflow"
    # naming the first coordinate (the freight car's 80 km/h failure read so)
    with pytest.raises(lg.SimulationError, match=r"failed at t = 0\.000[0-9]* s: every step from there.*beyond its table"):
        lg.simulate(system, t, y0=[0.0149, 1.0])


@pytest.mark.slow
def test_compiled_index_on_its_grid_is_the_binary_search(pc):
    """The C form of the piece index (one floor on a uniform grid of cells, then a bisection of the
    cell's few pieces) gives the same piece as the binary search over the whole group (``_imp_``),
    and the band selector's (read from a grid where no band end is near) the same value as the
    count over the band ends: at every knot, at the band ends, one ulp either side of each and at
    random points (the freight car's form: a 5 um band, not located); the values of a family read
    at that piece and, in the bands, at the next group's piece (found on the same grid)."""
    import lagrange_gen as lg

    pcb = ProfileContact(pc.table, transfer=5e-6, located=False)
    model = lg.Model("wr_index_grid")
    x = model.coordinate("x")
    model.kinetic_energy = x.diff(model.t) ** 2 / 2
    quantities = ("r_right", "tan_left", "z", "roll")
    for q in quantities:
        model.output(f"i_{q}", pcb.index(q, x))
        model.output(f"v_{q}", pcb.expr(q, x))
        model.output(f"s_{q}", pcb.selector(q, x))
    mod = lg.build(lg.derive(model)).module
    p = np.array(mod.DEFAULTS)
    w = np.zeros(mod.NW)
    xs = np.concatenate([pcb._groups(q)[0] for q in quantities])
    rng = np.random.default_rng(2)
    band = np.concatenate([j + rng.uniform(-6e-6, 6e-6, 60) for j in pcb.table.jumps])   # the blends
    ends = np.concatenate([pcb.table.jumps - 5e-6, pcb.table.jumps + 5e-6])
    ends = np.concatenate([ends, np.nextafter(ends, -1.0), np.nextafter(ends, 1.0)])
    ys = np.concatenate([xs, np.nextafter(xs, -1.0), np.nextafter(xs, 1.0), pcb.table.jumps, band, ends,
                         rng.uniform(-0.0149, 0.0149, 4000)])
    ys = ys[np.abs(ys) <= 0.015]
    out = np.array([mod.outputs(0.0, np.array([y, 0.0]), p, w, w, w) for y in ys])
    col = {n: k for k, n in enumerate(mod.OUTPUTS)}
    yy = sp.Symbol("y")
    for q in quantities:
        ref_i = sp.lambdify(yy, pcb.index(q, yy))(ys)
        assert np.array_equal(out[:, col[f"i_{q}"]], ref_i), q
        assert np.array_equal(out[:, col[f"s_{q}"]], sp.lambdify(yy, pcb.selector(q, yy))(ys)), q
        ref_v = pcb.evaluate(q, ys)
        assert np.max(np.abs(out[:, col[f"v_{q}"]] - ref_v)) <= 1e-14 * max(1.0, np.max(np.abs(ref_v))), q
    # some cells hold many pieces (halved toward a flange): the bisection inside a cell is exercised
    x, _, offs = pcb._groups("r_right")
    cells = pcb._buckets(x, offs)["cell"]
    assert np.max(np.diff(cells)) > 8


def test_approach_is_the_rigid_contact(pc):
    """The normal contact's approach vanishes on the rigid contact and its gradient is the normal
    force: lateral ``-s tan(delta)`` (the table's own identity ``tan d_s = s h_c' + A_s phi_c'``),
    roll ``-s A_s``, vertical -1; the rolling radius' slope is not it (issue 29's DMU divergence)."""
    y, h, ph = sp.symbols("y h phi")
    for side, s in (("right", 1), ("left", -1)):
        a = pc.approach(side, y, h, ph)
        grad = [sp.lambdify((y, h, ph), sp.diff(a, v)) for v in (y, h, ph)]
        fa = sp.lambdify((y, h, ph), a)
        arm = sp.lambdify(y, pc.arm(side, y))
        for y0 in (-0.009, -0.003, -1e-3, 0.0, 1e-4, 1e-3, 3e-3, 5.5e-3, 8e-3, 0.012):
            h0, p0 = float(pc.evaluate("z", 0.0) - pc.evaluate("z", y0)), float(pc.evaluate("roll", y0))
            tan = float(pc.evaluate(f"tan_{side}", y0))
            assert fa(y0, h0, p0) == pytest.approx(0.0, abs=1e-15)
            assert grad[0](y0, h0, p0) == pytest.approx(s * tan, rel=2e-3, abs=2e-4)
            assert grad[1](y0, h0, p0) == -1.0
            assert grad[2](y0, h0, p0) == pytest.approx(-s * arm(y0), rel=1e-12)
        # the lever: the contact 0.75 m out on the tread; near the centre on the flange (70 deg)
        assert arm(0.0) == pytest.approx(0.743, abs=2e-3)
        assert abs(arm(s * 0.008)) < 0.1
        dr = float(pc.function(f"r_{side}", 1)._imp_(0.0))
        assert abs(dr) > 3 * float(pc.evaluate(f"tan_{side}", 0.0))   # why delta_r cannot stand for the rise


def _wheelset_on_tables(pc, Q0: float, k: float):
    """A wheelset (lateral, bounce, roll; no creep, no suspension) on two track-bed springs of
    stiffness ``k`` preloaded with ``Q0``, its weight ``2 Q0``: the contact's own stiffness."""
    import lagrange_gen as lg

    model = lg.Model("wr_wheelset_normal_contact")
    t = model.t
    y, z, phi = model.coordinates("y z phi")                   # table axes: y right, z up, roll right up
    model.kinetic_energy = (1500.0 * (y.diff(t) ** 2 + z.diff(t) ** 2) + 700.0 * phi.diff(t) ** 2) / 2
    model.potential_energy = 2 * Q0 * z
    for side in ("right", "left"):
        model.element(f"tz_{side}", deflection=pc.approach(side, y, z, phi), stiffness=k,
                      force=lambda dd, v: Q0)
    return lg.derive(model)


@pytest.mark.filterwarnings("ignore:q = q' = 0 is not an equilibrium")
def test_wheelset_normal_contact_stiffness_is_symmetric_and_the_rigid_gravitational_one(pc):
    from lagrange_gen.runtime.linear import linear_matrices

    Q0 = 5.0e4
    eom = _wheelset_on_tables(pc, Q0, 1.0e9)
    _, _, K = linear_matrices(eom)
    assert np.allclose(K, K.T, rtol=0, atol=1e-9 * np.abs(K).max())
    # condensed to the lateral motion, the potential W h_c(y) of lifting the weight W = 2 Q0
    Kc = K[0, 0] - K[0, 1:] @ np.linalg.solve(K[1:, 1:], K[1:, 0])
    h2 = -float(pc.function("z", 2)._imp_(0.0))
    assert h2 > 0 and Kc == pytest.approx(2 * Q0 * h2, rel=0.02)


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:q = q' = 0 is not an equilibrium")
def test_dmu_on_tables_is_stable_at_36_kmh_and_its_normal_contact_conservative(tmp_path):
    """Issue 29: the DMU car on the S1002/UIC60 tables had a +25 1/s lateral divergence at 36 km/h
    (+152 1/s without creep): the rolling-radius change used as the wheel's rise gave each
    wheelset -3.6e7 N/m of lateral stiffness and a non-symmetric lateral-roll coupling.

    The car is taken with its contact jumps chosen inside the expressions (``LOCATED = False``) rather
    than as switching relations: about q = 0 both are the same central segment (the same eigenvalues to
    1e-14), and the test takes about 50 s instead of about 240 s."""
    from pathlib import Path

    import lagrange_gen as lg
    from lagrange_gen.runtime.evaluators import NumpyEvaluator
    from lagrange_gen.runtime.linear import first_order_matrix, linear_matrices

    car = Path(__file__).parents[2] / "examples" / "dmu_trailer.py"
    f = tmp_path / "dmu_trailer_profiles_unlocated.py"
    f.write_text("import runpy\n"
                 f"model = runpy.run_path({str(car)!r}, init_globals={{'WHEEL_RAIL': 'profiles', 'LOCATED': False}})"
                 "['model']\n")
    eom = lg.derive(lg.load_model(str(f)))
    half = NumpyEvaluator(eom).half_index
    names = [str(q).replace("(t)", "") for q in eom.q]
    M, C, K = linear_matrices(eom, {"V": 10.0})
    lam = np.linalg.eigvals(first_order_matrix(M, C, K, half))
    assert lam.real.max() < 1e-3                               # rigid modes at 0, nothing growing
    _, _, K0 = linear_matrices(eom, {"V": 10.0, "f11": 0.0, "f22": 0.0})   # creep off: conservative
    assert np.allclose(K0, K0.T, rtol=0, atol=1e-6 * np.abs(K0).max())
    for j in range(1, 5):
        i = names.index(f"y_w{j}")
        assert K0[i, i] > 0                                    # each wheelset laterally restored


def _wheelset_on_wheel_load(pc, Q0: float, k: float, mode: str):
    """The wheelset of :func:`_wheelset_on_tables` with its track-bed elements from
    ``wheel_load(mode)``, as the freight car has them: the weight ``2 Q0`` where the load has ``Q0``."""
    import lagrange_gen as lg
    from lagrange_gen.track.wheel_rail.wheel_load import wheel_load

    model = lg.Model(f"wr_wheelset_wheel_load_{mode}")
    t = model.t
    y, z, phi = model.coordinates("y z phi")                   # table axes: y right, z up, roll right up
    model.kinetic_energy = (1500.0 * (y.diff(t) ** 2 + z.diff(t) ** 2) + 700.0 * phi.diff(t) ** 2) / 2
    model.potential_energy = 2 * Q0 * z if mode != "incremental" else 0
    for side in ("right", "left"):
        a = pc.approach(side, y, z, phi)
        F, _ = wheel_load(a, a.diff(t), Q0=Q0, k=k, c=0.0, mode=mode, width=Q0 / 100)
        model.element(f"tz_{side}", deflection=a, force=lambda dd, v, F=F: F)
    return lg.derive(model)


@pytest.mark.filterwarnings("ignore:q = q' = 0 is not an equilibrium")
def test_wheel_load_with_the_static_load_gives_the_gravitational_stiffness(pc):
    """Issue 29 (session 8): the freight car's track-bed elements carried only the load's change
    ``k d + c d'``, not the static wheel load, so the lateral normal force lacked ``-s Q0 tan(delta)``:
    no gravitational stiffness at the centre, and at the flange (70 degrees) only the load's change
    pushed the wheel back.  With ``wheel_load`` ("static", "unilateral") the condensed lateral
    stiffness is the rigid contact's ``2 Q0 h_c''``; "incremental" (the old element) has none."""
    from lagrange_gen.runtime.linear import linear_matrices

    Q0, k = 5.0e4, 1.0e9
    h2 = -float(pc.function("z", 2)._imp_(0.0))
    for mode in ("static", "unilateral", "incremental"):
        _, _, K = linear_matrices(_wheelset_on_wheel_load(pc, Q0, k, mode))
        assert np.allclose(K, K.T, rtol=0, atol=1e-9 * np.abs(K).max())
        Kc = K[0, 0] - K[0, 1:] @ np.linalg.solve(K[1:, 1:], K[1:, 0])
        if mode == "incremental":
            assert abs(Kc) < 1e-3 * 2 * Q0 * h2
        else:
            assert Kc == pytest.approx(2 * Q0 * h2, rel=0.02)


def test_wheel_load_unilateral_lifts_off_and_stays_linear_in_the_rate():
    """The unilateral load: ``Q0 + k d + c d'`` in contact, zero (with its damping) once the wheel
    has lifted (``Q0 + k d < 0``), smooth over the width, linear in the rate; bad modes refused."""
    from lagrange_gen.track.wheel_rail.wheel_load import elastic_load, wheel_load

    d, v = sp.symbols("d v")
    Q0, k, c, w = 1.0e5, 8.0e7, 8.0e4, 1.0e3
    F, Q = wheel_load(d, v, Q0=Q0, k=k, c=c, mode="unilateral", width=w)
    assert F == Q and sp.diff(Q, v, 2) == 0
    f = sp.lambdify((d, v), Q)
    assert f(0.0, 0.0) == pytest.approx(Q0 + w ** 2 / (4 * Q0), rel=1e-9)
    assert f(1e-3, 0.01) == pytest.approx(Q0 + k * 1e-3 + c * 0.01, rel=1e-4)  # bias w^2 / (4 Q)
    assert 0 < f(-3e-3, -0.1) < 1e-3 * Q0 and 0 < f(-3e-3, 0.1) < 1e-3 * Q0   # lifted: no load, no damping
    assert float(elastic_load(-3e-3, Q0=Q0, k=k, mode="unilateral", width=w)) >= 0
    Fs, Qs = wheel_load(d, v, Q0=Q0, k=k, c=c, mode="static")
    assert sp.lambdify((d, v), Qs)(-3e-3, 0.0) == pytest.approx(Q0 - 3e-3 * k)       # bilateral: negative
    Fi, Qi = wheel_load(d, v, Q0=Q0, k=k, c=c, mode="incremental")
    assert sp.simplify(Qi - Fi - Q0) == 0
    with pytest.raises(TrackError, match="width"):
        wheel_load(d, v, Q0=Q0, k=k, c=c, mode="unilateral")
    with pytest.raises(TrackError, match="mode must be one of"):
        wheel_load(d, v, Q0=Q0, k=k, c=c, mode="lifted")
    with pytest.raises(TrackError, match="must be > 0"):
        wheel_load(d, v, Q0=Q0, k=k, c=c, mode="unilateral", width=0.0)
    assert f(0.0, -1.5) < 0        # documented: only the elastic part is kept >= 0 (fast unloading in contact)


@pytest.mark.parametrize("bad, match", [({"Q0": 0.0}, "Q0 = 0.0 must be > 0"), ({"Q0": -1e5}, "Q0 = -100000.0 must be > 0"),
                                        ({"k": -8e7}, "k = -80000000.0 must be >= 0"), ({"c": -1.0}, "c = -1.0 must be >= 0")])
def test_wheel_load_refuses_a_bad_load_stiffness_or_damping(bad, match):
    """A static wheel load that is not positive, a negative track-bed stiffness or damping: named."""
    from lagrange_gen.track.wheel_rail.wheel_load import wheel_load

    d, v = sp.symbols("d v")
    args = {"Q0": 1.0e5, "k": 8.0e7, "c": 8.0e4, **bad}
    for mode in ("static", "incremental"):
        with pytest.raises(TrackError, match=match):
            wheel_load(d, v, mode=mode, **args)
