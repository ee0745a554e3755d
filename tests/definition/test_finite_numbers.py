"""Numbers in a model: every NaN or infinity refused where it is written (one check,
:mod:`lagrange_gen.common.numbers`), shapes that are not numbers named, and the degenerate models
(no kinetic energy, an element between a point and itself, a negative damper slope) refused or
warned.  Quick: nothing here compiles.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen import Model
from lagrange_gen.definition.bodies import Body
from lagrange_gen.common.errors import ModelError

NAN, INF = float("nan"), float("inf")


def _pair():
    m = Model("vals")
    t = m.t
    k, c = m.parameters(k=1.0, c=2.0)
    x, y = m.coordinates("x y")
    m.kinetic_energy = (x.diff(t) ** 2 + y.diff(t) ** 2) / 2
    return m, k, c, x, y


def _body(**kw):
    m = Model("bod")
    z, th = m.coordinates("z th")
    mb = m.parameter("mb", 1.0)
    args = dict(mass=mb, inertia=(1, 1, 1), coords={"z": z, "pitch": th})
    args.update(kw)
    return m, Body(m, "bar", **args)


def _direction_nan():
    m, b = _body()
    m.element("e", between=(b.point(1, 0, 0), (0, 0, 0)), direction=(0, 0, NAN), stiffness=1)


NONFINITE = [
    ("element stiffness", lambda m, k, c, x, y: m.element("e", deflection=x, stiffness=NAN), r"element 'e' stiffness holds the non-finite number nan"),
    ("element damping", lambda m, k, c, x, y: m.element("e", deflection=x, damping=NAN), r"element 'e' damping holds"),
    ("force law", lambda m, k, c, x, y: m.element("e", deflection=x, force=lambda d, v: NAN * d), r"element 'e' force law holds"),
    ("inf in a law", lambda m, k, c, x, y: m.element("e", deflection=x, force=lambda d, v: k * d + INF * d ** 3), r"force law holds the non-finite number oo"),
    ("load", lambda m, k, c, x, y: m.load("l", along=x, force=NAN), r"load 'l' force holds"),
    ("kinetic energy", lambda m, k, c, x, y: setattr(m, "kinetic_energy", m.kinetic_energy + NAN * x.diff(m.t) ** 2), r"the kinetic energy holds the non-finite number nan"),
    ("potential energy", lambda m, k, c, x, y: setattr(m, "potential_energy", k * x ** 2 / 2 + INF * y ** 2), r"the potential energy holds the non-finite number oo"),
    ("dissipation", lambda m, k, c, x, y: setattr(m, "dissipation", c * x.diff(m.t) ** 2 / sp.S.Zero), r"the dissipation function holds the non-finite number zoo"),
    ("quadratic factor", lambda m, k, c, x, y: m.quadratic_potential([[1, 0], [0, 1]], [x, y], factor=NAN), r"quadratic_potential\(\.\.\.\) #1: factor holds"),
    ("quadratic entry", lambda m, k, c, x, y: m.quadratic_potential([[1, NAN], [NAN, 1]], [x, y]), r"entry \(0, 1\) is nan"),
    ("quadratic None", lambda m, k, c, x, y: m.quadratic_potential([[1, None], [None, 1]], [x, y]), r"entry \(0, 1\): None is not a number or parameter expression"),
    ("output", lambda m, k, c, x, y: m.output("o", NAN * x), r"output 'o' holds"),
    ("constraint", lambda m, k, c, x, y: m.constrain(y, INF * x), r"the constraint on 'y' holds the non-finite number oo"),
    ("parameter default", lambda m, k, c, x, y: m.parameter("p", NAN), r"parameter 'p': default value must be finite"),
    ("default overflowing its unit", lambda m, k, c, x, y: m.parameter("p", 1e308, unit="kN/m"), r"parameter 'p': default value 1e\+308 kN/m must be finite, got inf"),
    ("body mass", lambda *a: _body(mass=NAN), r"body 'bar' mass holds"),
    ("body inertia", lambda *a: _body(inertia=(0, NAN, 0)), r"body 'bar' inertia holds"),
    ("body rest position", lambda *a: _body(at=(0, 0, INF)), r"body 'bar' rest position 'at': the z component holds the non-finite number oo"),
    ("point", lambda *a: _body()[1].point(NAN, 0, 0), r"body 'bar' point: the x component holds"),
    ("direction", lambda *a: _direction_nan(), r"element direction: the z component holds"),
    ("component parameter", lambda *a: lg.components.FlangeContact(k=NAN, clearance=0.0), r"FlangeContact k must be finite"),
]


@pytest.mark.parametrize("what, make, message", NONFINITE, ids=[c[0] for c in NONFINITE])
def test_every_nonfinite_number_in_a_model_is_refused_where_it_is(what, make, message):
    with pytest.raises(ModelError, match=message):
        make(*_pair())


def test_parameter_bounds_keep_infinity_for_a_missing_side():
    m, *_ = _pair()
    m.parameter("p", 1.0, bounds=(-math.inf, math.inf))
    m.parameter("q", 1.0, bounds=(0.5, INF))
    assert m.parameter_info["q"].bounds == (0.5, INF)


def test_a_body_point_given_as_one_tuple_is_named():
    with pytest.raises(ModelError, match=r"body 'bar' point: the x component is \(1, 2\), not a number or a scalar "
                                         r"expression; give the three components one each"):
        _body()[1].point((1, 2))


def test_a_model_without_nonfinite_numbers_derives_as_before():
    m, k, c, x, y = _pair()
    m.element("s", deflection=x - y, stiffness=k, damping=c)
    m.element("g", deflection=y, stiffness=3 * k)
    eom = lg.derive(m)
    assert np.allclose(np.array(eom.K.subs({k: 1.0}), dtype=float), [[1, -1], [-1, 4]])


# ------------------------------------------------------------------ degenerate models
def test_a_model_with_elements_and_no_kinetic_energy_is_refused():
    m = Model("nokin")
    k = m.parameter("k", 1.0)
    x = m.coordinates("x")
    m.element("s", deflection=x, stiffness=k)
    with pytest.raises(ModelError, match=r"model 'nokin' has no equation of motion left: it has no kinetic energy "
                                         r"\(model.kinetic_energy is 0\) and no damping, so every coordinate \('x'\)"):
        lg.derive(m)


def test_a_model_of_dampers_only_still_derives_as_half_dof():
    m = Model("halfonly")
    k, c = m.parameters(k=1.0, c=2.0)
    x = m.coordinates("x")
    m.element("s", deflection=x, stiffness=k, damping=c)
    eom = lg.derive(m)
    assert len(eom.half_dof) == 1 and len(eom.full_dof) == 0


def test_an_element_between_a_point_and_itself_is_refused():
    m, b = _body()
    p = b.point(1, 0, 0)
    with pytest.raises(ModelError, match=r"element 'e': between= names the same point twice"):
        m.element("e", between=(p, p), direction="z", stiffness=1)
    with pytest.raises(ModelError, match=r"element 'f': its deflection is identically 0"):
        m.element("f", between=(p, b.point(1, 0, 0)), direction="z", stiffness=1)
    assert "e" not in m.names and "f" not in m.names


def test_negative_damper_slopes_are_refused_unless_asked():
    table = dict(knees=(-0.1, 0.1), slopes=(19025.0, -1000.0, 19163.0), offsets=(2002.5, 0.0, -2016.3))
    with pytest.raises(ModelError, match=r"slopes\[1\] = -1000 N/\(m/s\) is negative \(between knees 1 and 2\): "
                                         r"there the damper would feed energy"):
        lg.components.PiecewiseLinearDamper(**table)
    law = lg.components.PiecewiseLinearDamper(**table, negative_slopes=True)
    assert law.slopes[1] == -1000.0


def test_a_negative_element_damping_is_warned_about():
    m, k, c, x, y = _pair()
    with pytest.warns(UserWarning, match=r"element 'd': the damping -c is negative \(-2 at the parameter defaults\): "
                                         r"it feeds energy into the motion"):
        m.element("d", deflection=x, damping=-c)
