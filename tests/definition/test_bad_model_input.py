"""Every bad model input named in the core issue gets a message that names the culprit."""
from __future__ import annotations

import textwrap

import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen import ModelError


def base():
    m = lg.Model("bad")
    x, y = m.coordinates("x y")
    mass, k = m.parameters(mass=1.0, k=10.0)
    return m, x, y, mass, k


def test_undefined_symbol_is_named_with_where_it_is_used():
    m, x, y, mass, k = base()
    stray = sp.Symbol("m_missing")
    with pytest.raises(ModelError, match=r"kinetic energy uses 'm_missing'.*not a declared parameter"):
        m.kinetic_energy = stray * x.diff(m.t) ** 2 / 2
    with pytest.raises(ModelError, match=r"element 'e1' deflection uses 'L'"):
        m.element("e1", x - sp.Symbol("L") * y, stiffness=k)
    assert "e1" not in m.elements
    m.element("e1", x, stiffness=k)  # the name is still free after the failed attempt


def test_undeclared_function_is_named():
    m, x, y, mass, k = base()
    z = sp.Function("z")(m.t)
    with pytest.raises(ModelError, match=r"uses 'z'.*not a declared coordinate or input"):
        m.potential_energy = k * z**2


def test_duplicate_and_invalid_names():
    m, x, y, mass, k = base()
    with pytest.raises(ModelError, match=r"'x' is already used by a coordinate"):
        m.parameter("x", 1.0)
    with pytest.raises(ModelError, match=r"'k' is already used by a parameter"):
        m.element("k", x, stiffness=k)
    with pytest.raises(ModelError, match=r"not usable"):
        m.coordinates("2fast")
    with pytest.raises(ModelError, match=r"not usable"):
        m.parameter("_hidden", 1.0)
    with pytest.raises(ModelError, match=r"keyword"):
        m.inputs("lambda")
    with pytest.raises(ModelError, match=r"reserved for the time symbol"):
        m.parameter("t", 1.0)
    with pytest.raises(ModelError, match=r"valid Python identifier"):
        lg.Model("half car")


def test_unknown_unit():
    m, *_ = base()
    with pytest.raises(ModelError, match=r"parameter 'c'.*unknown unit 'furlongs'"):
        m.parameter("c", 3.0, unit="furlongs/s")
    with pytest.raises(ModelError, match=r"parameter 'c2'.*cannot parse unit"):
        m.parameter("c2", 3.0, unit="N//m")


def test_kinetic_energy_not_quadratic_in_velocities():
    m, x, y, mass, k = base()
    m.kinetic_energy = mass * x.diff(m.t) ** 4 + mass * y.diff(m.t) ** 2
    with pytest.raises(ModelError, match=r"not a quadratic form in the velocities.*x'\*x'"):
        lg.derive(m)


def test_singular_mass_matrix_names_the_coordinates():
    m, x, y, mass, k = base()
    z = m.coordinates("z")
    t = m.t
    # x and y only ever move together: their difference carries no inertia
    m.kinetic_energy = mass * (x.diff(t) + y.diff(t)) ** 2 / 2 + mass * z.diff(t) ** 2 / 2
    m.element("s", x, stiffness=k)
    m.element("s2", y, stiffness=k)
    m.element("s3", z, stiffness=k)
    with pytest.raises(lg.DerivationError, match=r"singular.*x, y|singular.*y, x") as exc:
        lg.derive(m)
    assert "z" not in str(exc.value).split("combination of")[1].split("carries")[0]


def test_massless_undamped_nonlinear_coordinate_is_refused():
    m, x, y, mass, k = base()
    m.kinetic_energy = mass * x.diff(m.t) ** 2 / 2
    m.element("s", x - y, stiffness=k)
    m.element("hard", y, force=lambda d, v: k * d**3)
    with pytest.raises(ModelError, match=r"'y' has no inertia and no damping.*nonlinear"):
        lg.derive(m)


def test_constraint_errors():
    m, x, y, mass, k = base()
    w = m.inputs("w")
    stray = sp.Function("ghost")(m.t)
    with pytest.raises(ModelError, match=r"declared coordinate"):
        m.constrain(stray, x)
    with pytest.raises(ModelError, match=r"declared coordinate"):
        m.constrain(w, x)
    z = m.coordinates("z")
    m.constrain(z, x)
    with pytest.raises(ModelError, match=r"'z' is constrained twice"):
        m.constrain(z, y)
    with pytest.raises(ModelError, match=r"rate"):
        m.constrain(y, x.diff(m.t))


def test_constraint_loop_is_refused():
    m, x, y, mass, k = base()
    z = m.coordinates("z")
    m.constrain(x, y + 1)
    m.constrain(y, z)
    m.constrain(z, 2 * x)
    m.kinetic_energy = mass * (x.diff(m.t) ** 2) / 2
    with pytest.raises(ModelError, match=r"loop back: x -> y -> z -> x"):
        lg.derive(m)


def test_force_law_with_python_control_flow_is_explained():
    m, x, y, mass, k = base()
    with pytest.raises(ModelError, match=r"force law raised TypeError.*sympy functions"):
        m.element("bad_law", x, force=lambda d, v: k if d > 0 else 0)


def test_output_using_missing_element():
    m, x, y, mass, k = base()
    m.kinetic_energy = mass * (x.diff(m.t) ** 2 + y.diff(m.t) ** 2) / 2
    m.output("f", m.force_of("nowhere"))
    with pytest.raises(ModelError, match=r"force_of\('nowhere'\).*no element 'nowhere'"):
        lg.derive(m)


def test_model_file_errors_give_file_and_line(tmp_path):
    bad = tmp_path / "bad_model.py"
    bad.write_text(textwrap.dedent("""\
        import sympy as sp
        from lagrange_gen import Model
        model = Model("bad_file")
        x = model.coordinates("x")
        model.kinetic_energy = sp.Symbol("mass") * x.diff(model.t)**2 / 2
    """))
    with pytest.raises(ModelError, match=r"bad_model.py:5: the kinetic energy uses 'mass'"):
        lg.load_model(bad)
    crash = tmp_path / "crash.py"
    crash.write_text("from lagrange_gen import Model\nmodel = Model('c')\n1/0\n")
    with pytest.raises(ModelError, match=r"crash.py:3: running the model file raised ZeroDivisionError"):
        lg.load_model(crash)
    empty = tmp_path / "empty.py"
    empty.write_text("x = 1\n")
    with pytest.raises(ModelError, match=r"must bind a lagrange_gen.Model"):
        lg.load_model(empty)
    with pytest.raises(ModelError, match=r"does not exist"):
        lg.load_model(tmp_path / "nope.py")


def test_decouple_refuses_state_dependent_coupling():
    m = lg.Model("dp")
    t = m.t
    a, b = m.coordinates("a b")
    m.kinetic_energy = (a.diff(t) ** 2 + b.diff(t) ** 2 + sp.cos(a - b) * a.diff(t) * b.diff(t)) / 2
    eom = lg.derive(m)
    with pytest.raises(ModelError, match=r"depends on the coordinates"):
        lg.decouple(eom, a, b)
