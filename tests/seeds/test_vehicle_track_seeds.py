"""Seeds 002 and 003 rebuilt on the flexible track (examples/vehicle_track_talebitooti.py, examples/lateral_35dof.py).

- seed 003, lumped 3-layer track (the paper's 35 DOF): the static equilibrium under gravity
  carries each wheel's share of the vehicle weight, and the rail column sags by the closed form
  of three springs in series; the modal variant has 23 + 4 (N + 2 n_sleepers) coordinates;
- seed 002 on a short modal rail (12 sleepers, 8 modes; one compiled module): the static wheel
  load is the share of the half vehicle's weight; over a wheel flat the one-sided Hertz force is
  exactly zero for a while (separation), then peaks above twice the static load on impact;
- the PID's integral state is a half DOF and equals the time integral of the error.
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import lagrange_gen as lg
from lagrange_gen.runtime.evaluators.numpy_eval import NumpyEvaluator
from lagrange_gen.runtime.linear import static_equilibrium as eq_numpy
from lagrange_gen.runtime.simulate import static_equilibrium
from lagrange_gen.track import wheel_flat

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _example(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def coach():
    return _example("lateral_35dof")


@pytest.fixture(scope="module")
def vt():
    return _example("vehicle_track_talebitooti")


def test_seed003_lumped_static_equilibrium(coach):
    """35 DOF; every wheel carries g M_total / 8; the rail column sags by the series-spring closed form."""
    model = coach.build_model("lumped")
    eom = lg.derive(model)
    assert eom.n == 35 and not eom.half_dof
    ev = NumpyEvaluator(eom)
    q = eq_numpy(ev, ev.defaults)
    d = {s.name: v for s, v in model.defaults.items()}
    names = list(ev.coordinates)
    # contact force k_H * penetration of every wheel = the share of the weight
    P0 = d["g"] * (d["Mc"] + 2 * d["Mb"] + 4 * d["Mw"]) / 8
    assert P0 == pytest.approx(coach.P0, rel=1e-12)
    for k in (1, 2, 3, 4):
        zr, zw, phw = (q[names.index(n)] for n in (f"z_rail{k}", f"z_w{k}", f"phi_w{k}"))
        for sg in (1, -1):
            F = d["kH"] * (zr - (zw + sg * d["e"] * phw))
            assert F == pytest.approx(P0, rel=1e-6), (k, sg)
    # rail column: 2 P0 + rail weight through the pads, + sleeper weight through the ballast, ...
    n, g = d["n_eff"], d["g"]
    m_r, m_s, m_b = 2 * d["mr"] * n * d["a_sl"], n * d["ms"], n * d["mbal"]
    W1 = 2 * P0 + m_r * g
    sag = W1 / (2 * n * d["Kpv"]) + (W1 + m_s * g) / (2 * n * d["Kbv"]) + (W1 + m_s * g + m_b * g) / (2 * n * d["Kfj"])
    assert -q[names.index("z_rail1")] == pytest.approx(sag, rel=1e-6)
    # paper: rail deflection up to ~1.5 mm at 15 m/s; the static sag alone is of that size
    assert 1.0e-3 < sag < 2.0e-3


def test_seed003_modal_track_size(coach):
    """The rebuilt coach: 23 vehicle coordinates plus four rail segments of N modes on 3-layer sleepers."""
    m = coach.build_model("modal", n_modes=3, name="coach_size_check")
    n_sl = 10
    assert len(m.q) == 23 + 4 * (3 + 2 * n_sl)
    rails = m.track["rails"]
    assert sorted(rails) == [(1, "L"), (1, "R"), (2, "L"), (2, "R")]
    inputs = coach.bump_inputs(np.linspace(0, 2, 2001), 15.0, reading="left")
    assert not np.any(inputs["rR1"]) and inputs["rL1"].min() == pytest.approx(-0.005, rel=1e-3)
    opp = coach.bump_inputs(np.linspace(0, 2, 2001), 15.0, reading="opposite")
    np.testing.assert_array_equal(opp["rR3"], -opp["rL3"])


@pytest.fixture(scope="module")
def small_002(vt):
    """12 sleepers, 8 modes, Hertz contact, PID actuators (gains 0 by default): one build."""
    n = 12
    model = vt.build_model(n_sleepers=n, n_modes=8, contact="hertz", active=True,
                           x_centre=vt.rail_length(n) / 2, name="vt002_test_small")
    eom = lg.derive(model)
    system = lg.build(eom)
    q0 = np.array([1e-3 if s.startswith(("Z_", "zs_")) else 0.0 for s in system.coordinates])
    qe = static_equilibrium(system, q0=q0, params={"pid_on": 0.0})     # integrators frozen
    return model, eom, system, qe


@pytest.mark.slow
def test_seed002_static_wheel_load(vt, small_002):
    model, eom, system, qe = small_002
    assert {q.func.__name__ for q in eom.half_dof} == {"s_1", "s_2"}
    assert eom.n == 10 + 8 + 12 + 2
    t = np.linspace(0.0, 1e-3, 3)
    zero = np.zeros_like(t)
    res = lg.simulate(system, t, inputs={f"r{i}": zero for i in range(1, 5)}, y0=np.concatenate([qe, 0 * qe]))
    total = sum(res.outputs[f"F_c{i}"][0] for i in range(1, 5))
    P0 = vt.static_wheel_load()
    # total contact force = half-vehicle weight exactly; each wheel its share (geometry is symmetric)
    assert total == pytest.approx(4 * P0, rel=1e-8)
    for i in range(1, 5):
        assert res.outputs[f"F_c{i}"][0] == pytest.approx(P0, rel=0.02)


@pytest.mark.slow
def test_seed002_flat_separation_then_impact(vt, small_002):
    model, eom, system, qe = small_002
    V, fs, t_first = 20.0, 50_000.0, 0.005
    t = np.arange(0.0, 0.03 + 0.5 / fs, 1 / fs)
    for c in model.contacts:
        c.check_run(t[-1], {"V": V})
    r1 = wheel_flat(t, V, vt.R_WHEEL, 0.05, t_first=t_first, repeat=False)
    zero = np.zeros_like(t)
    res = lg.simulate(system, t, inputs={"r1": r1, "r2": zero, "r3": zero, "r4": zero}, params={"V": V},
                      y0=np.concatenate([qe, 0 * qe]), max_step=2e-5, intersample="foh")
    F = res.outputs["F_c1"]
    P0 = F[0]
    zero_idx = np.flatnonzero(F == 0.0)
    assert zero_idx.size and t[zero_idx[0]] > t_first     # contact lost after the flat arrives
    i0 = zero_idx[0]
    i1 = i0 + int(np.argmax(F[i0:] > 0.0))                 # contact regained
    assert i1 - i0 >= 20                                   # >= 0.4 ms of exactly zero force
    assert F[i1:i1 + int(0.004 * fs)].max() > 2.0 * P0     # then the impact
    # before the flat: the static load, modulated by the moving load on the short rail (< 10 %)
    assert np.all(np.abs(F[t < t_first] / vt.static_wheel_load() - 1) < 0.1)


@pytest.mark.slow
def test_pid_integral_state_is_integral_of_error(small_002):
    """s_1' = e_1: the half DOF integrates the error output; the actuator force is Kp e + Ki s + Kd e'."""
    model, eom, system, qe = small_002
    names = list(system.coordinates)
    ic, it = names.index("Z_c"), names.index("theta_c")
    l1 = model.defaults[[p for p in model.params if p.name == "l1"][0]]
    zref = {"zref1": qe[ic] - l1 * qe[it], "zref2": qe[ic] + l1 * qe[it]}
    t = np.linspace(0.0, 0.4, 2001)
    step = np.where(t > 0.05, 2e-3, 0.0) * np.minimum(1.0, (t - 0.05).clip(0) / 0.02)     # a 2 mm ramp-step
    inputs = {f"r{i}": step for i in range(1, 5)}
    gains = {"Kp": 3e4, "Ki": 5e4, "Kd": 2e4}
    res = lg.simulate(system, t, inputs=inputs, params={**zref, **gains, "V": 0.0},
                      y0=np.concatenate([qe, 0 * qe]), max_step=2e-5)
    e, s = res.outputs["e1"], res["s_1"]
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (e[1:] + e[:-1]) * np.diff(t))])
    assert np.abs(e).max() > 1e-4                          # the body moved
    np.testing.assert_allclose(s, integral, atol=1e-3 * np.abs(integral).max())
    u = res.outputs["u1"]
    edot = np.gradient(e, t)
    np.testing.assert_allclose(u, gains["Kp"] * e + gains["Ki"] * s + gains["Kd"] * edot,
                               atol=2e-2 * np.abs(u).max())


@pytest.fixture(scope="module")
def vtrun():
    return _example("vehicle_track_run")


def test_seed002_p2_closed_form_static_limit(vtrun):
    """At w -> 0 the track's point stiffness is the beam on elastic foundation's 2 k / beta."""
    EI, a, kp, kb = 6.625e6, 0.6, 7.8e7, 4.78e7
    k = kp * kb / (kp + kb) / a
    beta = (k / (4 * EI)) ** 0.25
    assert vtrun.track_point_stiffness(1e-6, EI, 60.64, a, kp, 125.5, kb) == pytest.approx(2 * k / beta, rel=1e-9)
    # above the sleeper-on-ballast resonance sqrt(kb/ms) the track is mass-like: no stiffness
    w_sb = np.sqrt(kb / 125.5)
    assert np.isnan(vtrun.track_point_stiffness(1.01 * w_sb, EI, 60.64, a, kp, 125.5, kb))
    # a wheel on a rigid track (k_H only, huge foundation) rings at sqrt(k_H / Mw)
    f = vtrun.p2_closed_form(400.0, 8.6e8, EI, 60.64, a, 1e13, 1e-6, 1e13)
    assert f == pytest.approx(np.sqrt(8.6e8 / 400.0) / (2 * np.pi), rel=0.02)


def _flat_period(vt, vtrun, model, system, params: dict) -> float:
    """Spectral period (s) of the contact force over the 40 ms after the flat impact (V = 10 m/s)."""
    V, fs = 10.0, 50_000.0
    t = np.arange(0.0, 0.05 + 0.5 / fs, 1 / fs)
    for c in model.contacts:
        c.check_run(t[-1], {"V": V})
    r1 = wheel_flat(t, V, vt.R_WHEEL, 0.05, t_first=0.003, repeat=False)
    zero = np.zeros_like(t)
    res = lg.simulate(system, t, inputs={"r1": r1, "r2": zero, "r3": zero, "r4": zero}, params=dict(params, V=V),
                      y0=vtrun.at_rest(system, dict(params, V=V)), max_step=2e-5, intersample="foh")
    F = res.outputs["F_c1"]
    i = int(np.argmax(F))
    assert F[i] > 2 * F[0]                                  # an impact
    win = (t >= t[i]) & (t <= t[i] + 0.04)
    return vtrun.dominant_period(t[win], F[win])


@pytest.mark.slow
def test_seed002_flat_period_is_the_p2_resonance(vt, vtrun, small_002):
    """The ringing after the flat impact is the wheel-on-track (P2-type) resonance of the linearised

    model (peak of the wheel's response to its own input), for the assumed track and for one 3x
    stiffer, whose resonance moves to about 10 ms (the paper's period)."""
    model, eom, system, qe = small_002
    stiff = {"s_kp": 3 * vt.TRACK["kp"], "s_kb": 3 * vt.TRACK["kb"]}
    periods = {}
    for name, prm in (("assumed", {}), ("stiff", stiff)):
        fr = vtrun.contact_frf_peak(system, prm)
        assert 40.0 < fr["frf_peak_hz"] < 150.0
        assert fr["k_H_linear"] == pytest.approx(vt.linear_hertz_stiffness(fr["static_load_N"]), rel=1e-3)
        periods[name] = (_flat_period(vt, vtrun, model, system, prm), 1.0 / fr["frf_peak_hz"])
        assert periods[name][0] == pytest.approx(periods[name][1], rel=0.25), name
    assert periods["stiff"][0] < 0.9 * periods["assumed"][0]
    assert 1e3 * periods["stiff"][1] == pytest.approx(10.0, abs=1.5)


@pytest.mark.slow
def test_seed002_active_reduction_shrinks_with_excitation_frequency(vtrun, small_002):
    """The body-referenced PID cuts the body acceleration near the body modes (> 60 % at 1 Hz) but

    little above the bogie band; a fixed-wavelength profile moves up that axis with speed (V / wavelength),
    so the reduction tuned at low speed shrinks as the speed rises (the paper's trend)."""
    model, eom, system, qe = small_002
    st = vtrun.ActiveStudy(t_end=3.0, dt=4e-3, t_settle=1.0, irregularity="harmonic", wavelength=12.0,
                           built=(model, system))
    gains = (7.85e4, 1.13e4, 1.46e5)          # tuned on the harmonic 12 m input at 10 m/s (docs)
    freqs = np.array([1.0, 2.0, 3.0, 4.0, 6.0])
    red = st.reduction_spectrum(gains, None, freqs)
    assert red[0] > 0.6 and red[-1] < 0.3
    assert np.all(np.diff(red) < 0)
    by_v = {}
    for v in (10.0, 40.0):
        rp, ra = st.run(v), st.run(v, gains)
        by_v[v] = 1 - st.rms(ra) / st.rms(rp)
    assert by_v[10.0] > 0.6
    assert by_v[40.0] < by_v[10.0] - 0.3
    # the steady harmonic response is the transfer-function ratio at V / wavelength
    assert by_v[40.0] == pytest.approx(st.reduction_spectrum(gains, 40.0, np.array([40.0 / 12.0]))[0], abs=0.1)


@pytest.mark.slow
def test_seed003_unloaded_start_drops_onto_the_track(coach):
    """The paper's start: unloaded, gravity acting: body acceleration -g at t = 0, and the drop

    overshoots the static rail deflection (the drop, not the bump, sets the maximum)."""
    out = coach.run_speeds((15.0,), track="lumped", start="unloaded")
    row = out["by_speed"]["15"]
    assert row["acc_body_vert_t0"] == pytest.approx(-9.81, rel=1e-6)
    assert out["bump_start_s"] == 0.0
    assert 1.5 * row["rail_defl_static_mm"] < row["rail_defl_max_mm"] < 2.2 * row["rail_defl_static_mm"]
    static = coach.run_speeds((15.0,), track="lumped", start="static")["by_speed"]["15"]
    assert static["rail_defl_static_mm"] == pytest.approx(row["rail_defl_static_mm"], rel=1e-9)
    assert static["rail_defl_max_mm"] < row["rail_defl_max_mm"]


@pytest.mark.parametrize("argv, what", [
    (["flat", "--dt", "-1"], "--dt"), (["flat", "--speeds", "10", "0"], "--speeds"),
    (["sleepers", "--counts", "1"], "--counts"), (["active", "--t-end", "nan"], "--t-end"),
])
def test_vehicle_track_run_refuses_bad_ranges(vtrun, capsys, argv, what):
    """A non-positive or non-finite option is argparse's usage error naming it, before any build."""
    with pytest.raises(SystemExit) as e:
        vtrun.main(argv)
    assert e.value.code == 2 and what in capsys.readouterr().err


@pytest.mark.parametrize("argv, what", [
    (["--speeds", "-15"], "--speeds"), (["--height", "0"], "--height"), (["--bump-start", "-0.1"], "--bump-start"),
    (["--t-end", "0"], "--t-end"), (["--lateral-acc", "inf"], "--lateral-acc"), (["--save-json", "x.json"], "--json-key"),
])
def test_lateral_35dof_refuses_bad_ranges(coach, capsys, argv, what):
    with pytest.raises(SystemExit) as e:
        coach._main(argv)
    assert e.value.code == 2 and what in capsys.readouterr().err


# --------------------------------------------------------------- seed 003: issue 28 item 3
@pytest.mark.parametrize("reading", ["body", "vehicle"])
def test_seed003_lateral_forces_give_the_papers_initial_lateral_acceleration(coach, reading):
    """The paper: floor lateral acceleration "initially nearly -0.0036 m/s^2", from input lateral forces.

    From the static equilibrium the constant forces of ``lateral_forces`` (closed form
    ``F_c = M_c a0``, ``F_b = M_b a0`` for the "vehicle" reading) give the floor, at t = 0,
    -0.0036 m/s^2 to 1e-6 relative (lumped track, numpy evaluator: no compile); without them, 0."""
    forces = coach.lateral_forces(reading)
    assert forces["Fy_c"] == pytest.approx(-0.0036 * 48200.0, rel=1e-12)              # -173.52 N
    assert forces["Fy_b1"] == pytest.approx(-0.0036 * 3086.0 if reading == "vehicle" else 0.0, abs=1e-12)
    model = coach.build_model("lumped", lateral_loads=True)
    eom = lg.derive(model)
    ev = NumpyEvaluator(eom)
    w0 = np.zeros(len(ev.inputs))
    q = eq_numpy(ev, ev.defaults, w0)
    x = np.concatenate([q, np.zeros(ev.nf)])
    i_lat = list(ev.outputs).index("acc_body_lat")
    assert ev.output_values(0.0, x, ev.defaults, w0, w0, w0)[i_lat] == pytest.approx(0.0, abs=1e-12)
    w = np.array([forces.get(n, 0.0) for n in ev.inputs])
    acc = ev.output_values(0.0, x, ev.defaults, w, w0, w0)
    assert acc[i_lat] == pytest.approx(coach.A_LAT_PAPER, rel=1e-6)
    assert acc[list(ev.outputs).index("acc_body_roll")] == pytest.approx(0.0, abs=1e-12)   # force at the CG


def test_seed003_bump_readings_both_and_refusals(coach):
    """``both``: the same bump on the two rails; an unknown reading is a one-line ValueError naming it."""
    t = np.linspace(0.0, 2.0, 2001)
    both = coach.bump_inputs(t, 30.0, reading="both")
    np.testing.assert_array_equal(both["rR4"], both["rL4"])
    assert both["rL4"].min() == pytest.approx(-0.005, rel=1e-3)
    with pytest.raises(ValueError, match="bump reading.*'right'"):
        coach.bump_inputs(t, 30.0, reading="right")
    with pytest.raises(ValueError, match="lateral reading.*'wind'"):
        coach.lateral_forces("wind")
    with pytest.raises(ValueError, match="a0 must be finite"):
        coach.lateral_forces("body", float("nan"))


def test_seed003_right_rail_deflection_reads_the_right_segment(coach):
    """``_right_deflection``: the leading right wheel's rail deflection from the modal coordinates,
    the contact's own expression; mirrored left/right coordinates give the left wheel's value."""
    from types import SimpleNamespace

    m = coach.build_model("modal", n_modes=3, name="coach_size_check")
    names = [q.func.__name__ for q in m.q]
    right = coach._right_deflection(m, SimpleNamespace(coordinates=names))
    rng = np.random.default_rng(3)
    q = rng.normal(size=(len(names), 5)) * 1e-3
    qs = [dict(zip(m.q, q[:, j])) for j in range(5)]
    c_r, c_l = m.track["contacts"][(1, "R")].deflection, m.track["contacts"][(1, "L")].deflection
    np.testing.assert_allclose(right(q), [float(c_r.subs(s)) for s in qs], rtol=1e-12)
    mirrored = q.copy()
    for i, n in enumerate(names):
        if "R1" in n:
            mirrored[i] = q[names.index(n.replace("R1", "L1"))]
    np.testing.assert_allclose(right(mirrored), [float(c_l.subs(s)) for s in qs], rtol=1e-12)


@pytest.mark.slow
def test_seed003_bump_readings_symmetry(coach):
    """Both rails in phase: no lateral or roll response; opposite phases: no car-body bounce to speak
    of (antisymmetric input); the dynamic part is the maximum less the static sag (lumped track)."""
    both = coach.run_speeds((30.0,), reading="both", track="lumped")["by_speed"]["30"]
    opp = coach.run_speeds((30.0,), reading="opposite", track="lumped")["by_speed"]["30"]
    left = coach.run_speeds((30.0,), reading="left", track="lumped")["by_speed"]["30"]
    assert both["acc_body_lat_max"] < 1e-9 and both["acc_body_roll_max"] < 1e-9
    assert opp["acc_body_vert_max"] < 0.05 * left["acc_body_vert_max"]
    assert opp["acc_body_roll_max"] > left["acc_body_roll_max"]
    for row in (both, opp, left):
        assert row["rail_defl_dynamic_mm"] == pytest.approx(row["rail_defl_max_mm"] - row["rail_defl_static_mm"], abs=1e-12)
        assert row["rail_defl_max_mm"] > row["rail_defl_static_mm"]
