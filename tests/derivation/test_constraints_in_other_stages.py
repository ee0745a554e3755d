"""Models with implicit constraints in the other stages: linearize/modes, inspect,
fit with free parameters, sweep; and the explicit path untouched."""
from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen.common.errors import ModelError, SimulationError

from _constrained_models import EXAMPLES, four_bar, pendulum
from conftest import double_pendulum_model


def cartesian_double_pendulum() -> lg.Model:
    """conftest's double pendulum in Cartesian coordinates, held by two rod constraints."""
    m = lg.Model("cartesian_double_pendulum")
    t = m.t
    m1, m2, l1, l2, g = m.parameters(m1=1.0, m2=0.7, l1=1.0, l2=0.8, g=9.81)
    x1, y1, x2, y2 = m.coordinates("x1 y1 x2 y2")
    m.kinetic_energy = (m1 * (x1.diff(t) ** 2 + y1.diff(t) ** 2) + m2 * (x2.diff(t) ** 2 + y2.diff(t) ** 2)) / 2
    m.potential_energy = g * (m1 * y1 + m2 * y2)
    m.constraint("rod1", x1 ** 2 + y1 ** 2 - l1 ** 2)
    m.constraint("rod2", (x2 - x1) ** 2 + (y2 - y1) ** 2 - l2 ** 2)
    return m


def test_linearize_and_modes_on_the_constraint_manifold():
    """The Cartesian double pendulum linearised on its constraints has the angle model's two modes."""
    eom = lg.derive(cartesian_double_pendulum())
    q0 = [0.01, -0.99, 0.02, -1.79]
    lin = lg.linearize(eom, q0=q0)
    assert np.allclose(lin.q0, [0.0, -1.0, 0.0, -1.8], atol=1e-12)
    assert lin.basis.shape == (8, 4) and lin.A_reduced.shape == (4, 4)
    ref = lg.linearize(lg.derive(double_pendulum_model()))
    w = np.sort(np.abs(np.linalg.eigvals(lin.A_reduced).imag))
    w_ref = np.sort(np.abs(np.linalg.eigvals(ref.A).imag))
    assert np.allclose(w, w_ref, rtol=1e-8)
    modes = lg.modes(eom, q0=q0)
    ref_modes = lg.modes(lg.derive(double_pendulum_model()))
    assert [m.natural_frequency for m in modes] == pytest.approx([m.natural_frequency for m in ref_modes], rel=1e-8)
    assert len(modes) == 2  # the constrained directions are not modes
    with pytest.raises(SimulationError, match=r"augmented matrix .* singular"):
        lg.modes(eom)  # q = 0 is no configuration of the pendulum (G = 0 there)


def test_pendulum_linearised_on_its_circle():
    eom = lg.derive(pendulum())
    lin = lg.linearize(eom, q0=[1.2, 0.1])
    assert np.allclose(lin.q0, [1.3, 0.0], atol=1e-12)
    lam = np.linalg.eigvals(lin.A_reduced)
    assert np.sort(np.abs(lam.imag)) == pytest.approx([np.sqrt(9.8 / 1.3)] * 2, rel=1e-8)


def test_inspect_lists_the_implicit_constraints(capsys):
    from lagrange_gen.derivation.inspection import to_json, to_latex, to_text

    eom = lg.derive(four_bar())
    text = to_text(eom)
    assert "2 implicit constraints (2 holonomic, 0 velocity) held by multipliers: 1 DOF of position" in text
    assert "loop_y [holonomic]: phi = l2*sin(q1) + l3*sin(q1 + q2) + l4*sin(q1 + q2 + q3) = 0" in text
    doc = json.loads(to_json(eom))
    assert [c["name"] for c in doc["implicit_constraints"]] == ["loop_x", "loop_y"]
    assert doc["implicit_constraints"][1]["G"][2] == "l4*cos(q1 + q2 + q3)"
    assert r"\text{(loop_x, holonomic)}" in to_latex(eom)


def test_decouple_refuses_a_constrained_model():
    eom = lg.derive(cartesian_double_pendulum())
    with pytest.raises(ModelError, match="implicit constraints"):
        lg.decouple(eom, eom.q[0], eom.q[1])


def test_explicit_path_unchanged():
    """A model without implicit constraints derives and keys as before: no rows, no 'cons' in the spec."""
    from lagrange_gen.codegen import generate

    eom = lg.derive(double_pendulum_model())
    assert eom.constraints is None
    gen = generate(eom)
    assert gen.spec.cons is None and "cons" not in gen.spec.to_dict()
    assert "lg_xa" not in gen.body_source
    assert gen.info["constraints"] == 0 and gen.info["jacobian"] is True


def test_constrained_module_has_the_augmented_solve():
    from lagrange_gen.codegen import generate

    gen = generate(lg.derive(pendulum()))
    assert gen.spec.cons.m == 1 and gen.spec.mass.size == 3 and gen.spec.mass.kind == "general"
    assert "double lg_xa[3];" in gen.body_source and "lg_lu_solve(Mm, pm, 3, lg_xa)" in gen.body_source
    assert gen.info["jacobian"] is False  # finite differences of the augmented right-hand side


@pytest.mark.slow
def test_fit_a_free_parameter_of_a_constrained_model(tmp_path):
    """The wheelset's primary lateral stiffness fitted from its measured wheel load and lateral force."""
    from _records import write_record
    from lagrange_gen.identify import identify

    mp = str(EXAMPLES / "wheelset_contact.py")
    s = lg.build(lg.derive(lg.load_model(mp)))
    t = np.arange(0, 2, 0.002)
    w = 0.004 * np.sin(2 * np.pi * 1.1 * t) + 0.002 * np.sin(2 * np.pi * 3.7 * t)
    r = lg.simulate(s, t, inputs={"w_bogie": w}, params={"ky": 1.3e6}, y0=[0] * 6, rtol=1e-10, atol=1e-12)
    rng = np.random.default_rng(1)
    cols = {"t": t, "w_bogie": w}
    for k in ("Q_right", "Y_right"):
        cols[k] = r.outputs[k] + 0.01 * np.std(r.outputs[k]) * rng.standard_normal(t.size)
    data = write_record(tmp_path / "d.csv", cols)
    o = identify(mp, [str(data)], free=["ky"], max_effects=0, log=lambda s: None)
    assert o.after.values["ky"] == pytest.approx(1.3e6, rel=5e-3)
    assert o.after.nrmse_total < 0.011


def _peak_load(system, params, seed):
    t = np.linspace(0.0, 1.0, 201)
    w = 0.003 * np.sin(2 * np.pi * 2.0 * t)
    r = lg.simulate(system, t, inputs={"w_bogie": w}, params=params)
    return {"Q_max": float(r.outputs["Q_right"].max())}


@pytest.mark.slow
def test_sweep_of_a_constrained_model():
    df = lg.sweep(str(EXAMPLES / "wheelset_contact.py"), grid={"ky": [0.5e6, 2e6]}, run=_peak_load, client="serial")
    assert list(df["status"]) == ["ok", "ok"]
    assert df["Q_max"].iloc[1] != pytest.approx(df["Q_max"].iloc[0], rel=1e-6)
    assert (df["Q_max"] > 48_000).all()


@pytest.mark.slow
def test_simulate_command_line_y0_and_project(tmp_path, capsys):
    from lagrange_gen.cli.main import main

    fb = str(EXAMPLES / "four_bar_implicit.py")
    out = tmp_path / "o.csv"
    assert main(["simulate", fb, "--t-end", "0.5", "--y0", "2.1,0.6,2.5,0.2,0,0", "--project", "--out", str(out)]) == 0
    assert out.read_text().splitlines()[0].startswith("t,q1,q2,q3,q1_dot")
    assert main(["simulate", fb, "--t-end", "0.5"]) == 1
    err = capsys.readouterr().err
    assert "violates its constraints" in err and "--project" in err
    assert main(["simulate", fb, "--t-end", "0.5", "--y0", "1,x"]) == 1
