"""FMU export of models with implicit constraints (issue 27): the augmented solve
``[M -G^T; G 0] [q''; lambda] = [f; gamma]`` of the expression bodies, Baumgarte terms as in lg.simulate,
in plain C inside the FMU; FMPy's simulation in both interfaces equals lg.simulate, the multipliers are
outputs, and an initial state off the constraints is refused at fmi2ExitInitializationMode, naming the
constraint (as lg.simulate refuses it)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import lagrange_gen as lg

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from _constrained_models import EXAMPLES, pendulum  # noqa: E402

ROLL = '''"""A disc rolling without slip on a spring: x' = r th' (a velocity constraint)."""
from lagrange_gen import Model
model = Model("fmu_rolling_disc")
t = model.t
m, J, r, k = model.parameters(m=2.0, J=0.05, r=0.3, k=50.0)
x, th = model.coordinates("x th")
model.kinetic_energy = (m * x.diff(t)**2 + J * th.diff(t)**2) / 2
model.element("spring", deflection=x, stiffness=k)
model.output("f_roll", model.velocity_constraint("no_slip", x.diff(t) - r * th.diff(t)))
'''


@pytest.fixture(scope="module")
def pend(tmp_path_factory):
    eom = lg.derive(pendulum(name="fmu_rod_pendulum"))
    return eom, lg.export_fmu(eom, tmp_path_factory.mktemp("fmu_rod") / "rod.fmu")


@pytest.fixture(scope="module")
def roll(tmp_path_factory):
    d = tmp_path_factory.mktemp("fmu_roll")
    (d / "roll.py").write_text(ROLL)
    eom = lg.derive(lg.load_model(d / "roll.py"))
    return eom, lg.export_fmu(eom, d / "roll.fmu")


def _errors(eom, fmu, t, y0, names, inputs=None, fmu_inputs=None, interval=None):
    """The largest difference of each of ``names`` between FMPy's run of ``fmu`` (model exchange: CVode;
    co-simulation: the FMU's DOPRI5) and lg.simulate from ``y0``, relative to the signal's largest
    magnitude: ``{interface: {name: error}}``."""
    system = lg.build(eom)
    ref = lg.simulate(system, t, y0=list(y0), inputs=inputs, rtol=1e-10, atol=1e-12)
    start = {n: float(v) for n, v in zip(system.state_names, y0)}
    sig = None
    if fmu_inputs:
        sig = np.zeros(len(fmu_inputs["time"]), dtype=[(n, float) for n in fmu_inputs])
        for n, col in fmu_inputs.items():
            sig[n] = col
    out = {}
    for kind in ("ModelExchange", "CoSimulation"):
        res = simulate_fmu(str(fmu), fmi_type=kind, start_time=0.0, stop_time=t[-1], relative_tolerance=1e-10,
                           output_interval=interval or (t[1] - t[0]), start_values=start, output=names, input=sig)
        out[kind] = {n: float(np.max(np.abs(np.interp(t, res["time"], res[n]) - ref[n])) / np.max(np.abs(ref[n])))
                     for n in names}
    return out


def _exit_init_message(fmu, start, capfd) -> str:
    """The error FMPy's model-exchange run of ``fmu`` from ``start`` stops with, and what the FMU logged."""
    with pytest.raises(Exception, match="fmi2ExitInitializationMode") as exc:
        simulate_fmu(str(fmu), fmi_type="ModelExchange", stop_time=0.1, start_values=start)
    return str(exc.value) + capfd.readouterr().out


def test_constrained_archive_validates(pend, roll):
    for eom, fmu in (pend, roll):
        assert validate_fmu(str(fmu)) == []
        md = read_model_description(str(fmu), validate=True)
        outs = [v.name for v in md.modelVariables if v.causality == "output"]
        assert outs == list(eom.outputs)  # the multipliers, under the model file's names


@pytest.mark.slow
def test_pendulum_on_a_constraint_simulates_as_lg(pend):
    """sympy's non-minimal pendulum (q1 along gravity, rod L = 1.3), started 0.6 rad off the vertical with
    a tangential rate: the coordinates and the rod force lambda of both interfaces against lg.simulate."""
    eom, fmu = pend
    L, th, om = 1.3, 0.6, 0.4
    y0 = [L * np.cos(th), L * np.sin(th), -L * om * np.sin(th), L * om * np.cos(th)]
    err = _errors(eom, fmu, np.linspace(0.0, 3.0, 301), y0, ["q1", "q2", "lam"], interval=0.01)
    assert max(err["ModelExchange"].values()) < 1e-6, err
    assert max(err["CoSimulation"].values()) < 1e-8, err


@pytest.mark.slow
def test_velocity_constraint_simulates_as_lg(roll):
    eom, fmu = roll
    y0 = [0.1, 0.0, 0.3 * 2.0, 2.0]  # x' = r th'
    err = _errors(eom, fmu, np.linspace(0.0, 2.0, 201), y0, ["x", "th", "f_roll"], interval=0.01)
    assert max(err["ModelExchange"].values()) < 1e-6, err
    assert max(err["CoSimulation"].values()) < 1e-8, err


def test_inconsistent_start_refused_naming_the_constraint(pend, roll, capfd):
    """An initial state off the constraints stops the FMU at fmi2ExitInitializationMode with the
    constraint, the level and the residual logged (lg.simulate refuses the same state)."""
    _, fmu = pend
    msg = _exit_init_message(fmu, {"q1": 1.0, "q2": 0.5}, capfd)  # phi = 1.25 - 1.69
    assert "implicit constraint 'rod'" in msg and "phi = -0.44" in msg, msg
    msg = _exit_init_message(fmu, {"q1": 1.3, "q2": 0.0, "q1_dot": 0.2}, capfd)  # on the circle, moving off it
    assert "implicit constraint 'rod'" in msg and "phi' = 0.52" in msg, msg
    _, fmu = roll
    msg = _exit_init_message(fmu, {"x_dot": 1.0}, capfd)
    assert "implicit constraint 'no_slip'" in msg and "psi = 1" in msg, msg
    with pytest.raises(lg.SimulationError, match="violates its constraints"):
        lg.simulate(lg.build(pend[0]), np.linspace(0.0, 0.1, 3), y0=[1.0, 0.5, 0.0, 0.0])


@pytest.mark.slow
def test_four_bar_example_simulates_as_lg(tmp_path):
    """examples/four_bar_implicit.py (refused before): from sympy's state on the loop, through 1 s."""
    from _constrained_models import FOUR_BAR_Q0, FOUR_BAR_U0

    eom = lg.derive(lg.load_model(EXAMPLES / "four_bar_implicit.py"))
    fmu = lg.export_fmu(eom, tmp_path / "four_bar.fmu")
    err = _errors(eom, fmu, np.linspace(0.0, 1.0, 101), FOUR_BAR_Q0 + FOUR_BAR_U0, ["q1", "q2", "q3", "lam_x", "lam_y"],
                  interval=0.01)
    assert max(err["ModelExchange"].values()) < 1e-5, err
    assert max(err["CoSimulation"].values()) < 1e-7, err


@pytest.mark.slow
def test_wheelset_contact_example_simulates_as_lg(tmp_path):
    """examples/wheelset_contact.py (refused before): the bogie swaying 5 mm at 2 Hz; the wheel loads Q
    and lateral forces Y (from the multipliers) in both interfaces against lg.simulate.  FMPy holds the
    inputs between its output points: a 0.1 ms grid for the 5 ms samples of lg.simulate."""
    eom = lg.derive(lg.load_model(EXAMPLES / "wheelset_contact.py"))
    fmu = lg.export_fmu(eom, tmp_path / "wheelset.fmu")
    t = np.linspace(0.0, 1.0, 201)
    om = 2 * np.pi * 2.0
    tf = np.linspace(0.0, 1.0, 10001)
    fine = {"time": tf, "w_bogie": 0.005 * np.sin(om * tf), "w_bogie_dot": 0.005 * om * np.cos(om * tf)}
    names = ["y", "phi", "Q_right", "Q_left", "Y_right", "Y_left"]
    err = _errors(eom, fmu, t, [0.0] * 6, names, inputs={"w_bogie": 0.005 * np.sin(om * t)}, fmu_inputs=fine,
                  interval=1e-4)
    for kind in err:
        assert max(err[kind].values()) < 2e-3, err


def test_drift_along_the_run_is_a_warning_naming_the_constraint(pend):
    """Along the run the FMU checks phi (psi) as lg.simulate does, against 100 (atol + rtol s) of the
    experiment's tolerance: FMPy's CVode at rtol 1e-2 lets the rod drift to 5e-2 (the FMU's tolerance 3.4e-4
    at its default 1e-6), logged once as a warning naming the constraint; at rtol 1e-10 nothing is logged."""
    eom, fmu = pend
    start = {"q1": 0.0, "q2": 1.3, "q1_dot": 0.0, "q2_dot": 0.0}
    logs = {}
    for rt in (1e-2, 1e-10):
        got = logs[rt] = []
        res = simulate_fmu(str(fmu), fmi_type="ModelExchange", stop_time=3.0, relative_tolerance=rt, output_interval=1e-3,
                           start_values=start, output=["q1"], logger=lambda e, n, st, cat, m, got=got: got.append((st, m.decode())))
        assert res["time"][-1] == pytest.approx(3.0)  # a warning, not a stop
    drift = [m for st, m in logs[1e-2] if "drift" in m]
    assert len(drift) == 1 and "the residual of constraint 'rod' reached" in drift[0], logs[1e-2]
    assert [st for st, m in logs[1e-2] if "drift" in m] == [1]  # fmi2Warning
    assert not [m for _, m in logs[1e-10] if "drift" in m], logs[1e-10]
