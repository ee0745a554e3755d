"""Runtime: compiled integrators against exact solutions and the reference, errors, equilibrium."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sl

import lagrange_gen as lg
from lagrange_gen.runtime import lti as _lti
from lagrange_gen.derivation.reduce import numeric_matrix
from lagrange_gen.runtime.reference import ReferenceSystem
from lagrange_gen.runtime.simulate import simulate_many, static_equilibrium
from conftest import half_dof_model


def _pendulum_energy(s, r):
    m1, m2, l1, l2, g = (s.defaults[s.param_index[k]] for k in ("m1", "m2", "l1", "l2", "g"))
    th1, th2 = r.q
    w1, w2 = r.qd
    T = 0.5 * m1 * (l1 * w1) ** 2 + 0.5 * m2 * ((l1 * w1) ** 2 + (l2 * w2) ** 2 + 2 * l1 * l2 * w1 * w2 * np.cos(th1 - th2))
    V = -g * (m1 * l1 * np.cos(th1) + m2 * (l1 * np.cos(th1) + l2 * np.cos(th2)))
    return T + V


@pytest.mark.slow
def test_double_pendulum_keeps_energy_over_100_periods(systems):
    s = systems("double_pendulum")
    period = 2 * np.pi * np.sqrt(1.0 / 9.81)
    t = np.linspace(0.0, 100 * period, 10001)
    r = lg.simulate(s, t, y0=[0.6, -0.4, 0.0, 0.0], rtol=1e-12, atol=1e-12)
    E = _pendulum_energy(s, r)
    assert np.max(np.abs(E - E[0])) <= 1e-8 * abs(E[0])
    assert r.q.shape == (2, t.size) and r.qd.shape == (2, t.size)
    assert np.ptp(r.q[0]) > 0.5  # it really swings
    np.testing.assert_allclose(r.outputs["y_tip"], -np.cos(r.q[0]) - 0.8 * np.cos(r.q[1]), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("method,kw,tol", [
    ("dopri5", dict(rtol=1e-10, atol=1e-12), 1e-8),
    ("rk4", dict(dt=1e-3), 1e-7),
    ("rosenbrock", dict(rtol=1e-9, atol=1e-11), 1e-8),
    ("exact", {}, 1e-12),
])
def test_damped_linear_model_matches_matrix_exponential(method, kw, tol, systems, eoms):
    s, eom = systems("chain"), eoms("chain")
    M, C, K = (numeric_matrix(eom, X) for X in (eom.M, eom.C, eom.K))
    n = 3
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ C]])
    x0 = np.array([0.1, -0.05, 0.2, 0.0, 0.3, 0.0])
    t = np.linspace(0.0, 10.0, 201)
    exact = np.array([sl.expm(A * tt) @ x0 for tt in t]).T
    r = lg.simulate(s, t, y0=x0, method=method, **kw)
    assert np.max(np.abs(r.x - exact)) <= tol * np.max(np.abs(exact))
    assert r.stats["method"] == method and r.stats["nsteps"] > 0
    np.testing.assert_allclose(r.qdd, (-Mi @ K @ r.q - Mi @ C @ r.qd), rtol=1e-9, atol=1e-9)


def test_half_dof_model_against_reference(systems, eoms):
    s, eom = systems("half_dof"), eoms("half_dof")
    t = np.linspace(0.0, 2.0, 401)
    w = 0.02 * np.sin(2 * np.pi * 1.5 * t) ** 2
    r = lg.simulate(s, t, inputs={"w": w}, rtol=1e-10, atol=1e-12)
    q, qd, outs = ReferenceSystem(eom).simulate(t, inputs={"w": w}, rtol=1e-10, atol=1e-12)
    scale = np.max(np.abs(q))
    assert np.max(np.abs(r.q - q)) <= 1e-6 * scale
    assert np.max(np.abs(r.qd - qd)) <= 1e-5 * np.max(np.abs(qd))
    for k in s.outputs:
        assert np.max(np.abs(r.outputs[k] - outs[k])) <= 1e-5 * np.max(np.abs(outs[k])), k
    assert r.x.shape == (3, t.size) and r.q.shape == (2, t.size)
    assert set(r.forces) == {"main", "relax", "orifice"}
    # the half-DOF rate is the solved one, not a state
    np.testing.assert_allclose(r.qd[1, 1:-1], np.gradient(r.q[1], t)[1:-1], atol=2e-3 * np.max(np.abs(r.qd[1])))


def test_quarter_car_with_callable_input_and_rk4(systems, eoms):
    s, eom = systems("quarter_car"), eoms("quarter_car")
    t = np.linspace(0.0, 1.0, 1001)
    road = lambda tt: 0.01 * np.sin(2 * np.pi * 3.0 * tt)  # noqa: E731
    ra = lg.simulate(s, t, inputs={"w": road}, rtol=1e-10, atol=1e-12)
    rk = lg.simulate(s, t, inputs={"w": road(t)}, method="rk4", dt=1e-4)
    q, qd, outs = ReferenceSystem(eom).simulate(t, inputs={"w": road(t)}, rtol=1e-11, atol=1e-13)
    for r, tol in ((ra, 1e-7), (rk, 1e-6)):
        assert np.max(np.abs(r.q - q)) <= tol * np.max(np.abs(q))
        assert np.max(np.abs(r.outputs["acc_body"] - outs["acc_body"])) <= 1e3 * tol * np.max(np.abs(outs["acc_body"]))
    assert rk.stats["nsteps"] == 10000


def test_rosenbrock_is_fourth_order(systems, eoms):
    """RODAS4: steps grow like tol^(-1/4) (order 4 with an order-3 estimate) and the error follows rtol."""
    s, eom = systems("chain"), eoms("chain")
    M, C, K = (numeric_matrix(eom, X) for X in (eom.M, eom.C, eom.K))
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-Mi @ K, -Mi @ C]])
    x0 = np.array([0.1, -0.05, 0.2, 0.0, 0.3, 0.0])
    t = np.linspace(0.0, 10.0, 201)
    exact = np.array([sl.expm(A * tt) @ x0 for tt in t]).T
    steps, errs = [], []
    for rtol in (1e-6, 1e-10):
        r = lg.simulate(s, t, y0=x0, method="rodas4", rtol=rtol, atol=rtol * 1e-2)
        steps.append(r.stats["nsteps"])
        errs.append(np.max(np.abs(r.x - exact)) / np.max(np.abs(exact)))
    assert 7 < steps[1] / steps[0] < 14  # 10^(4/4) = 10; a 2(3) pair needs 10^(4/3) = 21.5
    assert errs[0] < 1e-5 and errs[1] < 1e-9


@pytest.mark.slow
def test_stiff_contact_rosenbrock(systems):
    s = systems("contact")
    t = np.linspace(0.0, 1.0, 1001)
    ref = lg.simulate(s, t, y0=[0.3, 0.0], method="dopri5", rtol=1e-11, atol=1e-14)
    ros = lg.simulate(s, t, y0=[0.3, 0.0], method="rosenbrock", rtol=1e-6, atol=1e-9)
    exp = lg.simulate(s, t, y0=[0.3, 0.0], method="dopri5", rtol=1e-6, atol=1e-9)
    assert ros.stats["njev"] > 0
    assert ros.stats["nsteps"] * 5 < exp.stats["nsteps"]  # the stiff path takes far fewer steps
    # falls freely until contact, then rests at the static deflection m g / k
    assert np.max(np.abs(ros.q[0] - ref.q[0])) <= 1e-3 * 0.3
    z_static = -9.81 / 1.0e9
    assert abs(ros.q[0, -1] - z_static) <= 1e-3 * abs(z_static)
    assert abs(ros.forces["ground"][-1] - 9.81) < 1e-2


def test_blow_up_is_reported_with_time_and_coordinate(systems):
    s = systems("quarter_car")
    t = np.linspace(0.0, 1.0, 101)
    bad = {"k3": -1.0e13}  # a softening cubic tyre: finite-time blow-up
    y0 = [0.0, 0.2, 0.0, 0.0]
    for method in ("rk4", "dopri5", "rosenbrock"):
        with pytest.raises(lg.SimulationError, match=r"at t = [0-9.e-]+ s: .*(z_w|z_b)") as ei:
            lg.simulate(s, t, inputs={"w": np.zeros_like(t)}, params=bad, y0=y0, method=method)
        assert "nan" not in str(ei.value).lower().split("at t =")[1][:20]


@pytest.mark.parametrize("call,match", [
    (dict(inputs={}), "inputs missing: w"),
    (dict(inputs={"w": None, "v": None}), "unknown input"),
    (dict(inputs={"w": np.zeros(5)}), "has 5 samples"),
    (dict(inputs={"w": np.full(11, np.nan)}), "NaN"),
    (dict(t=np.array([0.0, 1.0, 1.0, 2.0])), "strictly increasing"),
    (dict(t=np.array([0.0, np.nan])), "NaN"),
    (dict(y0=np.zeros(3)), "y0 must hold"),
    (dict(method="euler"), "unknown method"),
])
def test_bad_input_messages(call, match, systems):
    s = systems("quarter_car")
    kw = dict(t=np.linspace(0, 1, 11), inputs={"w": np.zeros(11)})
    kw.update(call)
    with pytest.raises(lg.SimulationError, match=match):
        lg.simulate(s, **kw)


def test_unknown_parameter_is_a_model_error(systems):
    s = systems("quarter_car")
    with pytest.raises(lg.ModelError, match="unknown parameter 'kx'.*parameters: mb"):
        lg.simulate(s, np.linspace(0, 1, 11), inputs={"w": np.zeros(11)}, params={"kx": 1.0})


def test_params_change_results_and_splines_are_reused(systems):
    s = systems("quarter_car")
    t = np.linspace(0.0, 0.5, 501)
    w = {"w": 0.01 * np.sin(10 * t)}
    runs = simulate_many(s, t, [{"ks": 1.0e4}, {"ks": 4.0e4}, {"ks": 1.0e4}], inputs=w)
    from lagrange_gen.runtime.simulate import run_cache

    cached = run_cache(s).splines
    assert cached is not None and np.array_equal(cached.t, t)
    lg.simulate(s, t, inputs=w)
    assert run_cache(s).splines is cached
    assert np.max(np.abs(runs[0].q - runs[1].q)) > 1e-5
    np.testing.assert_array_equal(runs[0].q, runs[2].q)


@pytest.mark.slow
def test_static_equilibrium(systems):
    q = static_equilibrium(systems("contact"), q0=[-1e-6])
    np.testing.assert_allclose(q, [-9.81 / 1.0e9], rtol=1e-9)
    with pytest.raises(lg.SimulationError, match="singular"):  # at the kink of the contact law
        static_equilibrium(systems("contact"))
    q = static_equilibrium(systems("half_dof"), inputs_at_t0={"w": 0.01})
    np.testing.assert_allclose(q, [0.01, 0.01], rtol=1e-9)
    s = systems("contact")
    y0 = np.concatenate([static_equilibrium(s, params={"kc": 2e9}, q0=[-1e-6]), [0.0]])
    r = lg.simulate(s, np.linspace(0, 0.1, 11), y0=y0, params={"kc": 2e9}, method="rosenbrock")
    assert np.max(np.abs(r.q[0] - y0[0])) <= 1e-6 * abs(y0[0])


# ------------------------------------------------------------------ divergence guard
@pytest.mark.parametrize("method", ["rk4", "dopri5", "rosenbrock", "exact"])
def test_exponential_divergence_stops_with_time_and_coordinate(method, systems):
    """A negative spring: x grows like e^{20 t}, finite all along; the bound stops it (default 1e8)."""
    s = systems("oscillator")
    t = np.linspace(0.0, 3.0, 3001)
    kw = dict(inputs={"w": np.zeros_like(t)}, params={"k": -800.0}, y0=[0.01, 0.0], method=method)
    with pytest.raises(lg.SimulationError, match=r"failed at t = [0-9.]+ s: the model blew up: the rate of 'z' "
                                                 r"reached [0-9.e+]+, beyond the divergence bound 1e\+08") as ei:
        lg.simulate(s, t, **kw)
    t_fail = float(str(ei.value).split("at t = ")[1].split(" s")[0])
    lam = 20.0  # sqrt(800 / 2); z' = 0.005 lam (e^{lam t} - e^{-lam t})
    t_cross = np.log(1e8 / (0.005 * lam)) / lam
    assert t_cross - 1e-3 <= t_fail <= t_cross + 0.05
    # a bound in the call: per component or scalar; False switches it off (non-finite still stops)
    with pytest.raises(lg.SimulationError, match=r"coordinate 'z' reached .* bound 1\b"):
        lg.simulate(s, t, blowup=[1.0, 1e300], **kw)
    r = lg.simulate(s, t[:1001], **{**kw, "inputs": {"w": np.zeros(1001)}}, blowup=False)
    assert np.all(np.isfinite(r.x)) and np.max(np.abs(r.q)) > 1e5


def test_default_bound_scales_with_y0_and_inputs(systems):
    s = systems("oscillator")
    t = np.linspace(0.0, 0.2, 201)
    r = lg.simulate(s, t, inputs={"w": np.full_like(t, 5.0)}, y0=[3.0e8, 0.0])  # large but bounded
    assert np.all(np.isfinite(r.x))
    with pytest.raises(lg.SimulationError, match="y0 already exceeds the blow-up bound: coordinate 'z'"):
        lg.simulate(s, t, inputs={"w": np.zeros_like(t)}, y0=[2.0, 0.0], blowup=1.0)
    with pytest.raises(lg.SimulationError, match="blowup must be"):
        lg.simulate(s, t, inputs={"w": np.zeros_like(t)}, blowup=[1.0, 2.0, 3.0])


# ------------------------------------------------------------------ exact discretisation
@pytest.fixture(scope="module")
def maxwell():
    return lg.build(lg.derive(half_dof_model(nonlinear=False)))


def test_exact_forced_oscillator_against_dopri5(systems):
    s = systems("oscillator")
    t = np.linspace(0.0, 3.0, 1501)
    w = {"w": 0.01 * np.sin(2 * np.pi * 2.0 * t) + 0.003 * np.sin(2 * np.pi * 17.0 * t)}
    ref = lg.simulate(s, t, inputs=w, y0=[0.002, -0.1], rtol=1e-13, atol=1e-15)
    ex = lg.simulate(s, t, inputs=w, y0=[0.002, -0.1], method="lti")
    assert np.max(np.abs(ex.x - ref.x)) <= 1e-9 * np.max(np.abs(ref.x))
    np.testing.assert_allclose(ex.outputs["acc"], ref.outputs["acc"], rtol=0, atol=1e-8 * np.max(np.abs(ref.outputs["acc"])))


@pytest.mark.slow
def test_exact_half_dof_with_input_rates_and_two_spacings(maxwell):
    s = maxwell
    assert s.nh == 1 and s.nx == 3
    t = np.concatenate([np.linspace(0.0, 1.0, 401), np.linspace(1.0, 2.0, 1001)[1:]])  # two spacings
    w = {"w": 0.02 * np.sin(2 * np.pi * 1.5 * t) ** 2}
    ref = lg.simulate(s, t, inputs=w, rtol=1e-13, atol=1e-15)
    ex = lg.simulate(s, t, inputs=w, method="exact")
    assert np.max(np.abs(ex.x - ref.x)) <= 1e-9 * np.max(np.abs(ref.x))
    assert np.max(np.abs(ex.qd - ref.qd)) <= 1e-9 * np.max(np.abs(ref.qd))  # half-DOF rate too
    assert np.max(np.abs(ex.outputs["acc"] - ref.outputs["acc"])) <= 1e-8 * np.max(np.abs(ref.outputs["acc"]))
    L = _lti.lti_matrices(s)
    assert np.any(L["B1"] != 0.0)  # the orifice damper to the base: w' enters
    with pytest.raises(lg.SimulationError, match="distinct steps.*method='dopri5'"):
        tr = np.cumsum(np.random.default_rng(0).uniform(1e-3, 2e-3, 300))
        lg.simulate(s, tr, inputs={"w": np.zeros_like(tr)}, method="exact")


def test_exact_refuses_models_that_are_not_lti(systems, eoms):
    s = systems("quarter_car")
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(lg.SimulationError, match=r"needs a linear time-invariant model.*not linear.*method='dopri5'"):
        lg.simulate(s, t, inputs={"w": np.zeros_like(t)}, method="exact")
    from lagrange_gen.runtime.lti import _lti_reason

    eom = eoms("chain")
    k1 = next(p for p in eom.params if p.name == "k1")
    assert _lti_reason(eom) == ""
    assert "explicitly on time" in _lti_reason(eom.substituted({k1: k1 * (1 + eom.t)}))


def test_exact_modal_recursion_agrees_with_dense_and_falls_back(systems, eoms, monkeypatch):
    from lagrange_gen.runtime import lti as rt

    s = systems("oscillator")
    t = np.linspace(0.0, 3.0, 1501)
    w = {"w": 0.01 * np.sin(2 * np.pi * 2.0 * t)}
    rt._LTI.clear(s)
    modal = lg.simulate(s, t, inputs=w, y0=[0.002, -0.1], method="exact")
    assert rt.lti_cache(s).modal is not None  # diagonalisable, well conditioned: the modal path
    assert np.shares_memory(modal.q, modal.x)  # the Result's arrays are views, not copies
    monkeypatch.setattr(rt, "MODAL_COND_MAX", 0.0)
    rt._LTI.clear(s)
    dense = lg.simulate(s, t, inputs=w, y0=[0.002, -0.1], method="exact")
    assert rt.lti_cache(s).modal is None
    assert np.max(np.abs(modal.x - dense.x)) <= 1e-12 * np.max(np.abs(dense.x))
    rt._LTI.clear(s)
    # a rigid-body mode (double zero eigenvalue, Jordan block) is not diagonalisable: dense recursion
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, -3.0]])
    monkeypatch.setattr(rt, "MODAL_COND_MAX", 1e6)
    assert rt._modal_basis(A) is None
    W, Wi, lam, pj = rt._modal_basis(np.array([[0.0, 1.0], [-400.0, -2.0]]))
    assert np.allclose(W @ Wi, np.eye(2)) and list(pj) == [1.0, 0.0] and lam[0].imag > 0


@pytest.mark.slow
def test_accelerations_on_demand_for_a_model_without_outputs():
    """No outputs, no half DOF: rates come from the state, accelerations only when asked."""
    import lagrange_gen as lg
    from lagrange_gen.runtime.reference import ReferenceSystem

    m = lg.Model("lazy_qdd")
    t = m.t
    mass, k, c = m.parameters(mass=2.0, k=50.0, c=0.3)
    x = m.coordinates("x")
    m.kinetic_energy = mass * x.diff(t) ** 2 / 2
    m.potential_energy = k * x**2 / 2
    m.dissipation = c * x.diff(t) ** 2 / 2
    eom = lg.derive(m)
    system = lg.build(eom)
    tt = np.linspace(0.0, 2.0, 401)
    r = lg.simulate(system, tt, y0=[0.1, 0.0], rtol=1e-10, atol=1e-12)
    assert r._qdd is None  # not computed yet
    ref = ReferenceSystem(eom)
    p = np.array(eom.parameter_vector())
    expect = np.array([ref.accelerations(tj, r.x[:, j], p, np.zeros(0), np.zeros(0), np.zeros(0))[1][0]
                       for j, tj in enumerate(tt)])
    np.testing.assert_allclose(r.qdd[0], expect, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(r.qd[0], r.x[1])


# ------------------------------------------------------------------ compiled spline fit, two inputs
def _two_bases_model() -> lg.Model:
    """Two masses under gravity, each on a spring-damper to its own base input, coupled by a spring (LTI, b0 != 0)."""
    m = lg.Model("lg_two_bases")
    t = m.t
    m1, m2, k1, k2, kc, c1, c2, g = m.parameters(m1=3.0, m2=5.0, k1=4000.0, k2=9000.0, kc=1500.0, c1=8.0, c2=15.0,
                                                 g=9.81)
    z1, z2 = m.coordinates("z1 z2")
    w1, w2 = m.inputs("w1 w2")
    m.kinetic_energy = (m1 * z1.diff(t) ** 2 + m2 * z2.diff(t) ** 2) / 2
    m.potential_energy = (m1 * z1 + m2 * z2) * g
    m.element("base1", z1 - w1, stiffness=k1, damping=c1)
    m.element("base2", z2 - w2, stiffness=k2, damping=c2)
    m.element("link", z1 - z2, stiffness=kc)
    m.output("acc1", z1.diff(t, 2))
    return m


@pytest.fixture(scope="module")
def two_bases():
    return lg.build(lg.derive(_two_bases_model()))


@pytest.mark.slow
@pytest.mark.parametrize("spacing", ["uniform", "irregular"])
def test_compiled_spline_fit_equals_scipy_not_a_knot(spacing, two_bases):
    from scipy.interpolate import CubicSpline

    from lagrange_gen.runtime.simulate import spline_coefficients

    rng = np.random.default_rng(4)
    if spacing == "uniform":
        t = np.linspace(0.0, 2.0, 2001)
    else:  # steps from 1e-3 to 2e-2: ratios of 20 between neighbours
        t = np.concatenate([[0.0], np.cumsum(rng.uniform(1e-3, 2e-2, 400))])
    Y = np.column_stack([np.sin(7.0 * t) + 0.01 * rng.normal(size=t.size), rng.normal(size=t.size)])
    tb, cf = spline_coefficients(t, Y, two_bases.module)  # compiled
    cs = CubicSpline(t, Y, axis=0)
    expect = np.transpose(cs.c, (1, 2, 0))
    got = cf.reshape(t.size - 1, 2, 4)
    for j in range(4):  # each coefficient order against its own scale
        scale = np.max(np.abs(expect[:, :, j]))
        assert np.max(np.abs(got[:, :, j] - expect[:, :, j])) <= 1e-10 * scale, j
    assert np.array_equal(tb, t)
    # the scipy path (no module) is the same function
    _, cf2 = spline_coefficients(t, Y)
    assert np.allclose(cf2, expect.reshape(-1), rtol=0, atol=1e-12 * np.max(np.abs(expect)))
    # fewer than four knots: scipy (natural for two)
    tb3, cf3 = spline_coefficients(t[:3], Y[:3], two_bases.module)
    assert cf3.size == 2 * 2 * 4


@pytest.mark.slow
def test_exact_two_inputs_gravity_two_spacings_against_dopri5(two_bases):
    s = two_bases
    t = np.concatenate([np.linspace(0.0, 1.0, 501), np.linspace(1.0, 2.5, 1001)[1:]])
    w = {"w1": 0.01 * np.sin(2 * np.pi * 3.0 * t), "w2": 0.004 * np.sin(2 * np.pi * 11.0 * t + 0.4)}
    ref = lg.simulate(s, t, inputs=w, y0=[0.0, 0.01, 0.0, 0.0], rtol=1e-13, atol=1e-15)
    ex = lg.simulate(s, t, inputs=w, y0=[0.0, 0.01, 0.0, 0.0], method="exact")
    assert np.any(_lti.lti_matrices(s)["b0"] != 0.0)  # gravity: a constant forcing term
    assert np.max(np.abs(ex.x - ref.x)) <= 1e-9 * np.max(np.abs(ref.x))
    assert np.max(np.abs(ex.outputs["acc1"] - ref.outputs["acc1"])) <= 1e-8 * np.max(np.abs(ref.outputs["acc1"]))
    np.testing.assert_allclose(ex.forces["link"], ref.forces["link"], rtol=0, atol=1e-8 * np.max(np.abs(ref.forces["link"])))
