"""Run-time parameters are held to the rules of the defaults (:mod:`lagrange_gen.definition.params`):
finite, inside the declared bounds, > 0 for a mass or inertia and for a component quantity
declared > 0 (also when given as a model parameter, e.g. a symbolic Polach ``Q``).
"""
from __future__ import annotations

import numpy as np
import pytest

import lagrange_gen as lg
from lagrange_gen import Model
from lagrange_gen.common.errors import ModelError

MASS = r"parameter 'mass' = -2 must be > 0: it is a mass or inertia \(of coordinate z in the mass matrix\)"


def test_simulate_refuses_a_negative_mass(systems):
    sys_ = systems("oscillator")
    t = np.linspace(0.0, 0.1, 11)
    with pytest.raises(ModelError, match=MASS):
        lg.simulate(sys_, t, inputs={"w": np.zeros_like(t)}, params={"mass": -2.0})
    with pytest.raises(ModelError, match=MASS):   # a full vector is held to the same rules
        lg.simulate(sys_, t, inputs={"w": np.zeros_like(t)}, params=np.array([-2.0, 800.0, 3.0]))
    ok = lg.simulate(sys_, t, inputs={"w": np.zeros_like(t)}, params={"mass": 4.0, "k": -10.0})  # k may be anything
    assert ok.q.shape == (1, 11)


def test_modes_and_linearize_refuse_a_negative_mass(eoms):
    eom = eoms("quarter_car")
    with pytest.raises(ModelError, match=r"parameter 'mb' = -5 must be > 0: it is a mass or inertia"):
        lg.modes(eom, params={"mb": -5.0})
    with pytest.raises(ModelError, match=r"parameter 'mw' = 0 must be > 0"):
        lg.linearize(eom, params={"mw": 0.0})
    f = [m.frequency for m in lg.modes(eom, params={"mb": 150.0})]
    assert len(f) == 2


def test_a_length_squared_in_the_mass_matrix_is_not_taken_for_a_mass():
    m = Model("pend")
    t = m.t
    mp, ln, g = m.parameters(mp=1.0, l=2.0, g=9.81)
    th = m.coordinates("th")
    m.kinetic_energy = mp * ln ** 2 * th.diff(t) ** 2 / 2
    m.potential_energy = mp * g * ln * th ** 2 / 2
    eom = lg.derive(m)
    assert eom.parameter_vector({"l": -2.0}) == [1.0, -2.0, 9.81]
    with pytest.raises(ModelError, match=r"parameter 'mp' = -1 must be > 0"):
        eom.parameter_vector({"mp": -1.0})


def test_run_time_values_outside_the_declared_bounds_are_refused():
    m = Model("bnd")
    t = m.t
    ks = m.parameter("ks", 16.0, unit="kN/m", bounds=(1, 100))
    z = m.coordinates("z")
    m.kinetic_energy = z.diff(t) ** 2 / 2
    m.element("s", deflection=z, stiffness=ks)
    eom = lg.derive(m)
    with pytest.raises(ModelError, match=r"parameter 'ks' = 500000 lies outside its declared bounds \(1000, 100000\)"):
        eom.parameter_vector({"ks": 5e5})
    assert eom.parameter_vector({"ks": 1e5}) == [1e5]


def _polach(q_default):
    m = Model("pc")
    t = m.t
    qw = m.parameter("Qw", q_default)
    y = m.coordinates("y")
    m.kinetic_energy = y.diff(t) ** 2 / 2
    m.element("c", deflection=y, force=lg.components.PolachCreep(f=8e6, Q=qw, mu=0.3, V=20.0))
    return m


@pytest.mark.parametrize("q", [0.0, -8e4])
def test_a_symbolic_polach_load_is_checked_at_its_default_like_a_numeric_one(q):
    with pytest.raises(ModelError, match=r"PolachCreep Q: the value must be > 0|PolachCreep Q must be > 0"):
        lg.components.PolachCreep(f=8e6, Q=q, mu=0.3, V=20.0)
    with pytest.raises(ModelError, match=rf"the PolachCreep Q of element 'c' \(Qw\) must be > 0, got {q:g} at the "
                                         rf"parameter defaults"):
        _polach(q)


def test_a_symbolic_polach_load_is_checked_at_run_time():
    eom = lg.derive(_polach(8e4))
    with pytest.raises(ModelError, match=r"parameter 'Qw' = -80000 must be > 0: it is the PolachCreep Q of element 'c'"):
        eom.parameter_vector({"Qw": -8e4})
