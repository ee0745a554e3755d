"""The Malik et al. freight car on track: input wiring, linear stability, a short compiled run.

Uses examples/freight_run.py (track inputs, first-order linear system, reductions) and the
compiled module of examples/freight_18_9996.py (built once per session by lg.build into the
session's build directory, see conftest.py). The car's default is true dry friction (its ten
DryFriction contacts; linearised about the stuck state); the tests about the smoothed law take
examples/freight_18_9996_smooth.py (``fr.load_eom("smooth")``).
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import lagrange_gen as lg

ROOT = Path(__file__).resolve().parents[2]
RUN_FILE = ROOT / "examples" / "freight_run.py"

#: the documented linear critical speeds (docs/studies/freight_results.md): true friction about the
#: stuck state (the default) 110.4 km/h at 0.42 Hz; the smoothed law (v_f = 0.01 m/s) 100.3 km/h at 1.17 Hz
VCRIT_RANGE = {"true": (105.0, 116.0), "smooth": (95.0, 106.0)}
FCRIT_RANGE = {"true": (0.38, 0.46), "smooth": (1.0, 1.35)}


@pytest.fixture(scope="module")
def fr():
    """The examples/freight_run.py module."""
    spec = importlib.util.spec_from_file_location("freight_run", RUN_FILE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def eom(fr):
    return fr.load_eom()


@pytest.fixture(scope="module")
def eom_smooth(fr):
    return fr.load_eom("smooth")


@pytest.fixture(scope="module")
def system(eom):
    return lg.build(eom)


def test_default_is_true_friction_and_smooth_is_the_option(fr, eom, eom_smooth):
    """The model file's default is the car on DryFriction (wedges wz/wy, centre plates wpsi); the
    smoothed variant has no contacts, its friction inside the springs' laws."""
    assert fr.true_friction(eom) and not fr.true_friction(eom_smooth)
    assert sorted(c.name for c in eom.contacts) == sorted(
        [f"w{d}_{i}{j}" for d in "zy" for i in (1, 2) for j in (1, 2)] + ["wpsi_1", "wpsi_2"])
    assert "wz_11" not in eom_smooth.model.elements and "wz_11" in eom.model.elements
    with pytest.raises(ValueError, match="friction must be one of true, smooth"):
        fr.load_eom("tanh")


@pytest.fixture(scope="module")
def run100(fr, system):
    """1.5 s at 100 km/h over 10 mm joint dips plus 1 mm random vertical and lateral irregularity."""
    return fr.run_speed(system, 100.0, duration=1.5, settle=0.0, dt=2e-3, depth=10e-3, sigma=1e-3,
                        seed=3)


def test_input_wiring_and_delays(fr, eom):
    """16 inputs with the model's names; each wheel sees its rail delayed by xi / C."""
    speed = 100.0
    C = speed / 3.6
    dt = 1e-3
    t = np.arange(0.0, 2.0, dt)
    inp = fr.track_inputs(t, speed, depth=10e-3, sigma=1e-3, seed=5, eom=eom)
    assert set(inp) == {f.func.__name__ for f in eom.inputs}
    xi = fr.wheel_positions(eom)
    pv = fr.param_values(eom)
    assert xi == pytest.approx([0.0, 2 * pv["l1"], 2 * pv["l"], 2 * (pv["l"] + pv["l1"])])
    order = ["11", "12", "21", "22"]
    for d in ("z", "y"):
        for j in (1, 2):
            lead = inp[f"eta_{d}11{j}"]
            for w, im in enumerate(order[1:], start=1):
                k = int(round(xi[w] / C / dt))
                later = inp[f"eta_{d}{im}{j}"]
                # the same rail profile, arriving k samples later (1 sample of rounding allowed)
                err = min(np.abs(later[k + s:] - lead[:lead.size - k - s]).max() for s in (-1, 0, 1))
                assert err < 0.1 * np.abs(lead).max()
    # the two rails' random parts are independent (the dips are common)
    assert not np.allclose(inp["eta_y111"], inp["eta_y112"])
    # the deterministic dips alone: depth 10 mm, non-negative (positive down)
    dips = fr.track_inputs(t, speed, depth=10e-3, spectrum="none", eom=eom)
    assert dips["eta_z111"].max() == pytest.approx(10e-3, rel=2e-3)
    assert dips["eta_z111"].min() >= -1e-12 and np.all(dips["eta_y221"] == 0)


@pytest.mark.slow
def test_first_order_system_matches_compiled_jacobian(fr, eom, system):
    """The descriptor reduction of eom.M, C, K equals the compiled Jacobian at rest."""
    params = fr.speed_params(100.0)
    A = fr.first_order_matrix(eom, params)
    z = np.zeros(len(system.inputs))
    J = system.module.jacobian(0.0, np.zeros(system.nx), system.param_vector(params), z, z, z)
    assert A.shape == J.shape == (52, 52)
    assert np.abs(A - J).max() <= 1e-9 * np.abs(J).max()


@pytest.mark.slow
@pytest.mark.parametrize("friction", ["true", "smooth"])
def test_linear_critical_speed(fr, eom, eom_smooth, friction):
    """Stable at 80 km/h, unstable at 120 km/h; the crossing lies where the docs say (true friction:
    about the stuck state)."""
    eom = eom if friction == "true" else eom_smooth
    assert fr.leading(eom, 80.0)[0] < 0
    assert fr.leading(eom, 120.0)[0] > 0
    vc, fc = fr.critical_speed(eom, lo=80.0, hi=120.0)
    assert VCRIT_RANGE[friction][0] <= vc <= VCRIT_RANGE[friction][1]
    assert FCRIT_RANGE[friction][0] <= fc <= FCRIT_RANGE[friction][1]
    # the unstable mode is body sway/yaw on the kinematic motion of the bogies
    shares = fr.grouped_shares(fr.energy_shares(eom, vc + 1.0))
    assert shares["body lateral/roll/yaw (q3-q5)"] > 0.8


@pytest.mark.slow
def test_short_run_bounded_and_consistent(fr, eom, system, run100):
    """Finite, bounded responses; outputs agree with the coordinates they are defined from."""
    res = run100["result"]
    assert np.all(np.isfinite(res.x))
    o = res.outputs
    assert np.abs(o["Delta_cz11"]).max() < 0.03          # m: well inside the spring travel
    assert np.abs(o["Delta_psi1"]).max() < 0.02          # rad
    assert np.abs(o["theta_K"]).max() < 0.02             # rad
    assert 1e3 < np.abs(o["S_cz11"]).max() < 2e5        # N: dips do load the suspension
    assert 0.05 < run100["rms"]["acc_z_box111"] < 50     # m/s^2
    # the axle box is shaken harder than the body (the suspension filters)
    assert run100["rms"]["acc_z_box111"] > run100["rms"]["acc_z_body"]
    q = {c: res.q[k] for k, c in enumerate(system.coordinates)}
    qd = {c: res.qd[k] for k, c in enumerate(system.coordinates)}
    qdd = {c: res.qdd[k] for k, c in enumerate(system.coordinates)}
    pv = fr.param_values(eom)
    np.testing.assert_allclose(o["theta_K"], q["q3"], atol=1e-12)
    np.testing.assert_allclose(o["Delta_theta1"], q["q3"] - q["q6"], atol=1e-12)
    np.testing.assert_allclose(o["Delta_psi1"], q["q5"] - q["q10"], atol=1e-12)
    # Delta_cz11 from the eliminated side-frame coordinate z_b11 = (z_111 + z_121) / 2
    b2, l, b = pv["b_2"], pv["l"], pv["b"]
    z_b11 = 0.5 * ((q["q14"] - b2 * q["q18"]) + (q["q15"] - b2 * q["q19"]))
    dcz = q["q1"] - l * q["q2"] - b * q["q6"] - z_b11
    np.testing.assert_allclose(o["Delta_cz11"], dcz, atol=1e-12)
    # S_cz11 = K_cz Delta + the wedges' dry friction, F_cz = phi_0 m g / 4: F_cz sign(Delta') while
    # slipping, at most F_cz while stuck (Delta' = 0); the wedges do stick and slip (located events)
    zd_b11 = 0.5 * ((qd["q14"] - b2 * qd["q18"]) + (qd["q15"] - b2 * qd["q19"]))
    dczd = qd["q1"] - l * qd["q2"] - b * qd["q6"] - zd_b11
    F = pv["phi_0"] * pv["m"] * pv["g"] / 4
    friction = o["S_cz11"] - pv["K_cz"] * dcz
    assert np.abs(friction).max() <= F * (1 + 1e-9)
    slip = np.abs(dczd) > 1e-6
    stuck = np.abs(friction) < F * (1 - 1e-6)                   # inside the limit: stuck
    assert 0.1 < slip.mean() < 0.9 and stuck.mean() > 0.1     # both states in 1.5 s (measured 0.54, 0.46)
    np.testing.assert_allclose(friction[slip], F * np.sign(dczd[slip]), rtol=1e-9)
    assert np.abs(dczd[stuck]).max() < 1e-9                    # held at rest (its drift: 2.4e-11 m/s)
    assert {e.kind for e in res.events if e.name == "wz_11"} == {"stick", "slip"}
    assert "wpsi_1" in {e.name for e in res.events}
    # accelerations outputs are second derivatives of the coordinates
    np.testing.assert_allclose(o["acc_y_bogie1"], qdd["q12"], rtol=1e-9, atol=1e-9)
    # the massless rails stay small: their deflection is a creep force over D_1y
    rails = np.array([q[f"q{n}"] for n in range(22, 30)])
    assert np.abs(rails).max() < 5e-3


@pytest.mark.slow
def test_library_modes_name_the_hunting_mode(fr, eom):
    """freight_run uses lg.critical_speed: the mode it returns is named by its dominant coordinates."""
    cs = fr.critical(eom, lo=80.0, hi=120.0)
    assert cs is not None and cs.speed * 3.6 == pytest.approx(fr.critical_speed(eom, lo=80.0, hi=120.0)[0])
    assert cs.mode.name.startswith("body lateral")
    assert sum(cs.mode.energy.values()) == pytest.approx(1.0, abs=1e-9)
    assert abs(cs.mode.damping_ratio) < 1e-4


@pytest.mark.slow
def test_ramp_down_nonlinear_critical_speed(fr, eom_smooth):
    """Ramp-down on smooth track, the smoothed friction law: the hunting cycle started at 120 km/h
    dies below the linear critical speed (the stuck friction breaks loose at large amplitude) but
    above the speed at which the car is unstable with sliding friction (55.9 km/h,
    docs/studies/freight_results.md)."""
    system = lg.build(eom_smooth)
    ramp = fr.ramp_down(system, start_kmh=120.0, stop_kmh=50.0, step_kmh=4.0, segment=2.0, settle=8.0)
    assert ramp.start_amplitude > 1e-3                    # a cycle of millimetres at the start
    assert ramp.speed is not None
    assert 56.0 < ramp.speed * 3.6 < VCRIT_RANGE["smooth"][0]
    assert ramp.amplitudes[-1] < 0.1 * ramp.amplitudes.max()


@pytest.mark.slow
def test_demo_runs_the_true_friction_car(fr, eom, system, capsys):
    """README command 1 (``freight_run.py demo``, here 2 s): the critical speed about the stuck state,
    an event-driven run, and its key outputs within 0.02 of a tight-tolerance run of the same model."""
    assert fr.demo(eom, duration=2.0) == 0
    out = capsys.readouterr().out
    crit = next(line for line in out.splitlines() if line.startswith("linear critical speed"))
    assert "about the stuck state" in crit
    assert VCRIT_RANGE["true"][0] <= float(crit.split(": ")[1].split()[0]) <= VCRIT_RANGE["true"][1]
    run = next(line for line in out.splitlines() if line.startswith("DOPRI5 at rtol 1e-5"))
    assert "event-driven" in run and int(run.split("event-driven, ")[1].split()[0]) > 10
    err = next(line for line in out.splitlines() if line.startswith("key-output error against a tight-tolerance run: "))
    assert 0.0 < float(err.split(": ")[1].split()[0]) <= 0.02


@pytest.mark.slow
@pytest.mark.parametrize("coordinate, kick, stop_kmh", [("q12", 5e-3, 126.0), ("q4", 20e-3, 118.0)])
def test_true_friction_ramp_down_runs_without_event_storms(fr, system, coordinate, kick, stop_kmh):
    """The ramp-down on true friction (130 km/h, 15 s settle, 2 km/h per 3 s; docs/results/
    freight_ramp_true_friction.json): on the main of 2026-12-24 both runs stopped with an event storm
    in a vertical wedge (q12 kick: wz_22 in the settling run; q4 kick: wz_12 at 122 km/h), a stuck wedge
    slipping at its limit and sticking again every 1e-13 s (the stick relation's zero was F_s, not the
    stuck band's edge) or slipping from stuck with its drifted rate beyond vtol on the far side.  Now
    the hunting cycle of several millimetres runs on."""
    ramp = fr.ramp_down(system, coordinate=coordinate, kick=kick, stop_kmh=stop_kmh)
    assert ramp.speeds[-1] * 3.6 == pytest.approx(stop_kmh)
    assert ramp.start_amplitude > 5e-3 and ramp.amplitudes.min() > 5e-3


def test_zero_centre_plate_friction_runs(fr, system):
    """``F_cpsi = 0`` (with the bearers' F_sb = 0 the centre plates' DryFriction has zero limits): on main of
    2026-12-24 the initial resolution of the 10 contacts at rest failed (the box QP could not probe a contact
    with zero kinetic force: 'did not settle on a consistent state').  A contact without friction carries no
    force and slips the way it accelerates; the run is the limit of a vanishing friction moment."""
    rows = {v: fr.run_speed(system, 100.0, duration=1.5, settle=0.5, params={"F_cpsi": v}) for v in (0.0, 1.0)}
    assert len(rows[0.0]["result"].events) > 10
    for k in ("S_cz11", "S_cy11", "Delta_psi1", "psi_K"):
        assert rows[0.0]["rms"][k] == pytest.approx(rows[1.0]["rms"][k], rel=2e-3), k
