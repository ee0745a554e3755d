"""FMU export of DryFriction contacts with true stick (issue 27): each contact's stick/slip state is a
discrete state of the FMU, switched where lg.simulate's event loop switches it (a slipping rate reaching
zero, a stuck force reaching the static limit; the contacts at rest resolved together).  Model exchange:
the switches are event indicators and fmi2NewDiscreteStates resolves them; co-simulation: the core's
DOPRI5 locates them inside fmi2DoStep.  Both against lg.simulate and the closed-form limit cycle of the
stick-slip oscillator."""
from __future__ import annotations

import re

import numpy as np
import pytest

import lagrange_gen as lg

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from components.test_dry_friction import VB, belt_model, limit_cycle, two_blocks  # noqa: E402


@pytest.fixture(scope="module")
def belt(tmp_path_factory):
    eom = lg.derive(belt_model())
    return eom, lg.export_fmu(eom, tmp_path_factory.mktemp("fmu_belt") / "belt.fmu")


def _errors(eom, fmu, t, names, rates=()):
    """The largest difference of each of ``names`` (``rates``: coordinates whose rate is compared, as
    ``<q>_dot``) between FMPy's runs of ``fmu`` and lg.simulate from rest, relative to the signal's range:
    ``({interface: {name: error}}, lg's result, {interface: FMPy's result})``."""
    ref = lg.simulate(lg.build(eom), t, rtol=1e-10, atol=1e-12)
    coords = [c.func.__name__ for c in eom.q]
    want = {n: np.asarray(ref[n]) for n in names}
    want.update({f"{q}_dot": ref.qd[coords.index(q)] for q in rates})
    err, runs = {}, {}
    for kind in ("ModelExchange", "CoSimulation"):
        res = simulate_fmu(str(fmu), fmi_type=kind, stop_time=t[-1], relative_tolerance=1e-10, output_interval=1e-3,
                           output=list(want))
        runs[kind] = res
        err[kind] = {n: float(np.max(np.abs(np.interp(t, res["time"], res[n]) - w)) / np.ptp(w)) for n, w in want.items()}
    return err, ref, runs


def test_dry_friction_archive(belt):
    eom, fmu = belt
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu), validate=True)
    assert md.numberOfEventIndicators == 2  # the contact's rate and its stick relation
    assert not any(v.name.startswith(("lg_mode", "lg_stick")) for v in md.modelVariables)  # modes stay internal


@pytest.mark.slow
def test_stick_slip_oscillator_as_lg_simulate(belt):
    """Mass on a spring, on a belt at 0.1 m/s (F_s 6 N, F_k 4 N): 6 s, 15 switches; the position, the rate
    and the friction force of both interfaces against lg.simulate, and the limit cycle's extremes."""
    eom, fmu = belt
    t = np.linspace(0.0, 6.0, 6001)
    err, ref, runs = _errors(eom, fmu, t, ["x", "f_belt"], rates=["x"])
    assert len(ref.events) == 15
    assert max(err["ModelExchange"].values()) < 1e-5, err
    assert max(err["CoSimulation"].values()) < 1e-8, err
    cyc = limit_cycle()
    for kind, res in runs.items():
        on = res["time"] > [e.t for e in ref.events if e.kind == "stick"][1]
        assert res["x"][on].max() == pytest.approx(cyc["xmax"], abs=1e-6), kind
        assert res["x"][on].min() == pytest.approx(cyc["xmin"], abs=1e-5), kind
        near = np.min(np.abs(res["time"][:, None] - np.array([e.t for e in ref.events])[None, :]), axis=1) < 1e-6
        stuck = on & ~near & (np.abs(res["x_dot"] - VB) < 1e-9)  # (FMPy records the rows of an event twice)
        assert stuck.sum() > 1000
        np.testing.assert_allclose(res["f_belt"][stuck], -100.0 * res["x"][stuck], atol=1e-6)  # holding: -k x


@pytest.mark.slow
def test_two_contacts_as_lg_simulate(tmp_path):
    """Two blocks joined by a spring, each on its own DryFriction contact, one pulled by P sin(3t): the
    contacts switch alone and together (13 switches in 4 s), resolved at each switch as lg.simulate does."""
    eom = lg.derive(two_blocks(("f1", "f2")))
    fmu = lg.export_fmu(eom, tmp_path / "two.fmu")
    err, ref, _ = _errors(eom, fmu, np.linspace(0.0, 4.0, 4001), ["x1", "x2"], rates=["x1", "x2"])
    assert len(ref.events) == 13 and {e.name for e in ref.events} == {"f1", "f2"}
    assert max(err["ModelExchange"].values()) < 1e-5, err
    assert max(err["CoSimulation"].values()) < 1e-8, err


def _chatter_model():
    """A mass on a spring against a belt at 0.1 m/s under a sign law (4 N sign(v)): it sticks to the belt
    at about 0.025 s, where the law can only switch back and forth (lg.simulate stops it as an event storm,
    tests/runtime/test_events.py)."""
    import sympy as sp

    m = lg.Model("fmu_chatter")
    mass, k, vb = m.parameters(mass=1.0, k=100.0, vb=0.1)
    x = m.coordinates("x")
    m.kinetic_energy = mass * x.diff(m.t) ** 2 / 2
    m.element("spring", deflection=x, stiffness=k)
    m.element("belt", deflection=x - vb * m.t, force=lambda d, v: 4.0 * sp.sign(v))
    return lg.derive(m)


def test_model_exchange_event_storm_is_an_error_naming_the_element(tmp_path):
    """A chattering law in model exchange: the FMU counts each relation's switches (fmi2NewDiscreteStates) and
    returns fmi2Error after 50 within 1e-6 of the run, the log naming the element and the time; never a hang."""
    import time

    fmu = lg.export_fmu(_chatter_model(), tmp_path / "chatter.fmu")
    logs = []

    def logger(env, name, status, category, message):
        logs.append(message.decode())

    t0 = time.perf_counter()
    with pytest.raises(Exception):
        simulate_fmu(str(fmu), fmi_type="ModelExchange", stop_time=1.0, relative_tolerance=1e-8, output_interval=1e-3,
                     logger=logger, timeout=20.0)
    assert time.perf_counter() - t0 < 15.0
    storm = [m for m in logs if "event storm" in m]
    assert storm, logs[-5:]
    msg = storm[0]
    assert "fmi2NewDiscreteStates: event storm in 'fmu_chatter': 'belt'" in msg, msg
    t_storm = float(msg.split("up to t = ")[1].split()[0])
    assert 0.02 < t_storm < 0.03, msg  # where the mass catches up with the belt


def test_co_simulation_continues_its_step_control_across_switches(belt):
    """The stick-slip oscillator for 60 s (149 switches) in co-simulation on 1 s communication steps, rtol 1e-6:
    at each switch the FMU's DOPRI5 continues its step-size control (the step its control proposed after the
    step that crossed the switch, and the controller's memory), as lg.simulate does, so it costs lg.simulate's
    steps plus one shortened step per communication point and at most a quarter of a step per switch.  Before
    (a fresh first-step search after each switch): 1 769 steps against lg.simulate's 1 635 + 60 + 37.  (On this
    one-contact model the carried step is often too long for the new mode: 266 rejected steps against 67, so 5 %
    more right-hand sides, as in lg.simulate; on the freight car's 378 switches in 2 s, 9-10 % fewer; see
    docs/fmu.md.)  The counts come from the statistics the FMU logs when it is terminated with logging on."""
    eom, fmu = belt
    ref = lg.simulate(lg.build(eom), np.linspace(0.0, 60.0, 61), rtol=1e-6, atol=1e-8)
    logs = []
    simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=60.0, relative_tolerance=1e-6, output_interval=1.0,
                 debug_logging=True, logger=lambda env, name, status, category, message: logs.append(message.decode()),
                 output=["x"])
    stats = [m for m in logs if m.startswith("co-simulation statistics: ")]
    assert len(stats) == 1, logs[-3:]
    steps, rhs, rejected, switches = (int(w) for w in re.findall(r"(\d+) [a-z]", stats[0]))
    assert switches == len(ref.events) == ref.stats["nevents"] == 149
    assert rhs >= 6 * steps
    assert steps <= ref.stats["nsteps"] + 60 + 0.25 * switches, (stats[0], ref.stats)
