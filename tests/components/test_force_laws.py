"""Force-law library lagrange_gen.components: registry, closed forms, seed-000 numbers, and two
compiled end-to-end runs (a mass dropped on a Hertz contact; a mass hitting a preloaded two-sided
polynomial buffer through a Table-3 damper).  Adding an element force law touches one file plus
its test."""
from __future__ import annotations

import inspect
import sys
import textwrap
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import lagrange_gen as lg
from lagrange_gen import components as comp
from lagrange_gen.components.piecewise_linear_damper import TABLE3_PRIMARY, TABLE3_SECONDARY
from lagrange_gen.components.polynomial_buffer import EQ8_LATERAL_BUFFER
from lagrange_gen.derivation.differentiate import smooth_pieces
from lagrange_gen.runtime.reference import ReferenceSystem
from lagrange_gen.runtime.simulate import static_equilibrium

d_, v_ = sp.symbols("d v", real=True)


# ------------------------------------------------------------------ registry and contract
def test_available_lists_every_law_module():
    assert {"hertz", "piecewise_linear_damper", "polynomial_buffer"} <= set(comp.available())
    pkg = Path(comp.__file__).parent
    modules = {p.stem for p in pkg.glob("*.py") if not p.stem.startswith("_")}
    assert modules <= set(comp.available())  # every law file registers a law under its file name
    assert comp.get("hertz") is comp.Hertz
    with pytest.raises(lg.ModelError, match=r"unknown force law 'herz'; available: .*hertz"):
        comp.get("herz")


@pytest.mark.slow
@pytest.mark.parametrize("name", comp.available())
def test_law_contract(name):
    """Every registered law: documented (equation, parameters, source), SI units of real fields,
    exported by name, and callable as element(force=...) giving a sympy Expr.  (Not checked: a
    section in docs/components.md, so that a new law stays one file plus its test.)"""
    cls = comp.get(name)
    doc = inspect.getdoc(cls)
    for part in (".. math::", "Parameters", "Source"):
        assert part in doc, f"{cls.__name__} docstring lacks {part!r}"
    assert getattr(comp, cls.__name__) is cls
    assert set(cls.units) <= {f.name for f in fields(cls)}
    assert cls.__doc__.strip().splitlines()[0].endswith(".")  # a one-line summary
    # in a model: one mass on the element; the reference right-hand side is -F(d, v) / m
    law = cls.example()
    m = lg.Model(f"lgc_contract_{name}")
    mass = m.parameter("mass", 7.0)
    z = m.coordinates("z")
    m.kinetic_energy = mass * z.diff(m.t) ** 2 / 2
    m.element("law", deflection=z, force=law)
    ref = ReferenceSystem(lg.derive(m))
    p = np.array([7.0])
    expr = smooth_pieces(law(d_, v_))
    jac = sp.lambdify((d_, v_), [sp.diff(expr, d_), sp.diff(expr, v_)], modules="numpy")
    for d in (-0.05, -0.03, -0.02, -1e-3, 0.0, 1e-3, 0.02, 0.03, 0.045):
        for v in (-0.3, -0.07, 0.0, 0.02, 0.3):
            with np.errstate(invalid="ignore"):  # numpy evaluates every Piecewise branch
                acc = ref.rhs(0.0, np.array([d, v]), p, np.zeros(0), np.zeros(0), np.zeros(0))[1]
                dfd, dfv = jac(d, v)
            assert acc == pytest.approx(-law.evaluate(d, v) / 7.0, rel=1e-12, abs=1e-12)
            assert np.isfinite(dfd) and np.isfinite(dfv), f"{name}: no finite derivative at d={d}, v={v}"


def test_a_new_law_is_one_file(tmp_path):
    """Discovery: a module dropped into the package's path is imported and its law exported."""
    (tmp_path / "linear_test_spring.py").write_text(textwrap.dedent('''
        """A test law."""
        from dataclasses import dataclass
        from typing import ClassVar
        from lagrange_gen.components import ForceLaw, quantity, register

        @register
        @dataclass
        class LinearTestSpring(ForceLaw):
            """F = k d.  Parameters: k (N/m).  Source: none (test)."""
            k: float
            name: ClassVar[str] = "linear_test_spring"
            units: ClassVar[dict] = {"k": "N/m"}

            def __post_init__(self):
                self.k = quantity(self.k, "N/m", "k")

            def force(self, d, v):
                return self.k * d

            @classmethod
            def example(cls):
                return cls(k=1.0)
        '''))
    comp.__path__.append(str(tmp_path))
    try:
        comp._discover()
        assert "linear_test_spring" in comp.available()
        law = comp.LinearTestSpring(k=(2.0, "N/mm"))
        assert law.evaluate(0.01) == pytest.approx(20.0)
    finally:
        comp.__path__.remove(str(tmp_path))
        comp.LAWS.pop("linear_test_spring", None)
        sys.modules.pop("lagrange_gen.components.linear_test_spring", None)
        vars(comp).pop("LinearTestSpring", None)
        if "LinearTestSpring" in comp.__all__:
            comp.__all__.remove("LinearTestSpring")


def test_register_refuses_bad_laws():
    class NoExample(comp.ForceLaw):
        """Doc."""
        name = "noexample"

        def force(self, d, v):
            return d
    with pytest.raises(lg.ModelError, match="must define force\\(d, v\\) and the classmethod example"):
        comp.register(NoExample)

    class NotADataclass(NoExample):
        """Doc."""
        name = "notadataclass"

        @classmethod
        def example(cls):
            return cls()
    with pytest.raises(lg.ModelError, match="must be a dataclass"):
        comp.register(NotADataclass)

    class NoDoc(comp.ForceLaw):
        name = "nodoc"
    NoDoc.__doc__ = None
    with pytest.raises(lg.ModelError, match="needs a docstring"):
        comp.register(NoDoc)

    class Twice(comp.ForceLaw):
        """Doc."""
        name = "hertz"
    with pytest.raises(lg.ModelError, match="'hertz' is used twice"):
        comp.register(Twice)

    class BadName(comp.ForceLaw):
        """Doc."""
        name = "Bad-Name"
    with pytest.raises(lg.ModelError, match="lower-case identifier"):
        comp.register(BadName)
    with pytest.raises(lg.ModelError, match="takes a ForceLaw subclass"):
        comp.register(dict)


@pytest.mark.parametrize("value,match", [
    ((1.0, "N/mm"), "does not have the dimension of 'N/m\\*\\*\\(3/2\\)'"),
    ((1.0, "furlong"), "unknown unit 'furlong'"),
    (-5.0, "must be > 0"),
    ("stiff", "is not a number"),
    (float("nan"), "must be finite"),
    ((1.0, 2.0, 3.0), "give a number"),
])
def test_bad_parameter_values(value, match):
    with pytest.raises(lg.ModelError, match=match):
        comp.Hertz(C_H=value)


# ------------------------------------------------------------------ Hertz: closed forms
def test_hertz_closed_form_and_units():
    law = comp.Hertz(C_H=(1.2e5, "N/mm**1.5"))
    assert law.C_H == pytest.approx(1.2e5 * 1e3 ** 1.5)
    # F(1 mm) = 1.2e5 N; no force out of contact (loss of contact), zero at touch
    np.testing.assert_allclose(law.evaluate([1e-3, 4e-3, 0.0, -1e-3]), [1.2e5, 1.2e5 * 8, 0.0, 0.0])
    # static deflection (W / C_H)^(2/3) inverts the law
    w = 9.81 * 1.0e4
    assert law.evaluate(law.static_deflection(w)) == pytest.approx(w, rel=1e-12)
    # exact, differentiable: dF/dd = 3/2 C_H sqrt(d) in contact, 0 apart (continuous at 0)
    dF = sp.diff(law(d_, v_), d_)
    assert float(dF.subs(d_, 4e-6)) == pytest.approx(1.5 * law.C_H * 2e-3)
    assert float(dF.subs(d_, -1e-6)) == 0.0


def test_hertz_takes_a_model_parameter():
    m = lg.Model("lgc_hertz_symbolic")
    ch = m.parameter("C_H", 3.0, unit="kN/mm**1.5", free=True)
    law = comp.Hertz(C_H=ch)
    assert law(d_, v_) == ch * sp.Max(0, d_) ** sp.Rational(3, 2)
    with pytest.raises(lg.ModelError, match="cannot evaluate numerically"):
        law.evaluate(1e-3)


# ------------------------------------------------------------------ damper: seed 000 Table 3
def test_table3_dampers_hand_values():
    prim = comp.PiecewiseLinearDamper(**TABLE3_PRIMARY)
    sec = comp.PiecewiseLinearDamper(**TABLE3_SECONDARY)
    assert prim.knee_forces() == pytest.approx((-4080.0, 4080.0), abs=1e-9)
    assert sec.knee_forces() == pytest.approx((-3068.75, 3068.75), abs=1e-9)
    # by hand: 40800*0.05; 19163*0.3 + 2163.7; 19025*(-0.3) - 2177.5; 18221*0.2 + 2157.7
    np.testing.assert_allclose(prim.evaluate(0.0, [0.0, 0.05, 0.1, 0.3, -0.1, -0.3]),
                               [0.0, 2040.0, 4080.0, 7912.6, -4080.0, -7885.0], rtol=1e-12)
    np.testing.assert_allclose(sec.evaluate(0.0, [0.2, -0.2, 0.05, -0.05]),
                               [5801.9, -5190.2, 3068.75, -3068.75], rtol=1e-12)
    # the deflection does not enter; the expression is one Piecewise in v
    assert prim(d_, v_).free_symbols == {v_}


def test_damper_table_units():
    si = comp.PiecewiseLinearDamper(**TABLE3_PRIMARY)
    mm_kn = comp.PiecewiseLinearDamper(knees=(-100.0, 100.0), slopes=(0.019025, 0.0408, 0.019163),
                                       offsets=(-2.1775, 0.0, 2.1637), velocity_unit="mm/s", force_unit="kN")
    np.testing.assert_allclose(mm_kn.knees, si.knees)
    np.testing.assert_allclose(mm_kn.slopes, si.slopes)
    np.testing.assert_allclose(mm_kn.offsets, si.offsets)
    linear = comp.PiecewiseLinearDamper(knees=(), slopes=(1500.0,), offsets=(0.0,))
    assert linear(d_, v_) == 1500.0 * v_


@pytest.mark.parametrize("kw,match", [
    (dict(knees=(0.1,), slopes=(1000.0, 500.0), offsets=(0.0, 10.0)),
     r"not continuous at knee 1 \(v = 0.1 m/s\): the range below gives 100 N, the range above 60 N"),
    (dict(knees=(-0.1, 0.1), slopes=(19025.0, 40800.0, 19163.0), offsets=(-2177.5, 0.0, 2263.7)),
     "not continuous at knee 2"),
    (dict(knees=(0.1,), slopes=(1.0,), offsets=(0.0, 0.0)), "1 knee\\(s\\) need 2 slopes and offsets"),
    (dict(knees=(0.1, 0.1), slopes=(1.0, 1.0, 1.0), offsets=(0.0, 0.0, 0.0)), "strictly increasing"),
    (dict(knees=(0.1,), slopes=(1.0, "x"), offsets=(0.0, 0.0)), r"slopes\[1\]: 'x' is not a number"),
    (dict(knees=0.1, slopes=(1.0, 1.0), offsets=(0.0, 0.0)), "expected a sequence"),
    (dict(**TABLE3_PRIMARY, velocity_unit="mm"), "does not have the dimension of 'm/s'"),
])
def test_damper_table_errors(kw, match):
    with pytest.raises(lg.ModelError, match=match):
        comp.PiecewiseLinearDamper(**kw)


def test_damper_continuity_tolerance_on_rounded_tables():
    # a table printed with 4 digits: 1000*0.1 = 100 vs 500*0.1 + 50.004 (4e-5 relative): refused at
    # the default rtol, accepted with rtol=1e-4
    kw = dict(knees=(0.1,), slopes=(1000.0, 500.0), offsets=(0.0, 50.004))
    with pytest.raises(lg.ModelError, match="not continuous"):
        comp.PiecewiseLinearDamper(**kw)
    assert comp.PiecewiseLinearDamper(**kw, rtol=1e-4).knee_forces()[0] == pytest.approx(100.0)


# ------------------------------------------------------------------ buffer: seed 000 eq. (8)
def eq8_kN(x_mm):
    """Eq. (8) as printed (x in mm, F in kN), for the tests."""
    x = np.asarray(x_mm, dtype=float) - 17.0
    f = 5e-5 * x ** 4 - 0.0019 * x ** 3 + 0.0144 * x ** 2 + 1.1525 * x + 0.100
    return np.where(x >= 0, f, 0.0)


def test_eq8_buffer_paper_numbers():
    law = comp.PolynomialBuffer(**EQ8_LATERAL_BUFFER)
    assert law.evaluate(0.040) == pytest.approx(25.10e3, abs=0.5)  # F(40 mm) = 25.10 kN (paper)
    assert law.evaluate(0.017) == pytest.approx(100.0)  # the 100 N preload at first contact
    assert law.evaluate(0.0169) == 0.0 and law.evaluate(-0.030) == 0.0  # the 17 mm air gap; one-sided
    x = np.linspace(17.0, 40.0, 47)
    np.testing.assert_allclose(law.evaluate(x * 1e-3), eq8_kN(x) * 1e3, rtol=1e-11)
    assert np.all(np.diff(law.evaluate(x * 1e-3)) > 0)  # stiffening, monotonic over its range


def test_buffer_stop_two_sided_and_generic_closed_form():
    law = comp.PolynomialBuffer(**EQ8_LATERAL_BUFFER, stop=40.0, stop_stiffness=5.0, two_sided=True)
    f40 = eq8_kN(40.0) * 1e3
    # beyond the stop: F(40) + 5 kN/mm * (x - 40 mm), continuous at the stop; odd law
    np.testing.assert_allclose(law.evaluate([0.040, 0.042, -0.042, -0.020, 0.020, 0.010]),
                               [f40, f40 + 10e3, -(f40 + 10e3), -eq8_kN(20.0) * 1e3, eq8_kN(20.0) * 1e3, 0.0])
    # generic law in SI against its closed form: F = F0 + c1 x + c2 x^2, x = d - g
    gen = comp.PolynomialBuffer(coefficients=(2.0e5, 3.0e7), gap=0.01, preload=50.0)
    for d in (0.0, 0.0099, 0.01, 0.02, 0.05):
        x = d - 0.01
        assert gen.evaluate(d) == pytest.approx(0.0 if x < 0 else 50.0 + 2.0e5 * x + 3.0e7 * x * x)
    # coefficients may be model parameters (SI)
    c1 = sp.Symbol("c1")
    f = comp.PolynomialBuffer(coefficients=(c1,), gap=0.01)(d_, v_)
    assert sp.diff(f.subs(d_, 0.02), c1) == pytest.approx(0.01)


@pytest.mark.parametrize("kw,match", [
    (dict(coefficients=()), "non-empty sequence"),
    (dict(coefficients=(1.0,), gap=-1.0), "gap must be >= 0"),
    (dict(coefficients=(1.0,), gap=0.02, stop=0.01, stop_stiffness=1.0), "must lie beyond the gap"),
    (dict(coefficients=(1.0,), stop=0.05), "needs stop_stiffness"),
    (dict(coefficients=(1.0,), stop_stiffness=1.0), "without a stop"),
    (dict(coefficients=(1.0,), force_unit="kg"), "does not have the dimension of 'N'"),
    (dict(coefficients=(1.0,), two_sided="yes"), "two_sided must be True or False"),
    (dict(coefficients=(1.0,), preload=(100.0, "N")), "give a number in the table's units"),
    (dict(coefficients=(1.0, "a")), r"coefficients\[1\]: 'a' is not a number"),
    (dict(coefficients=(1.0,), stop=0.05, stop_stiffness=-1.0), "stop_stiffness must be > 0"),
])
def test_buffer_errors(kw, match):
    with pytest.raises(lg.ModelError, match=match):
        comp.PolynomialBuffer(**kw)


# ------------------------------------------------------------------ compiled: Hertz drop
@pytest.fixture(scope="module")
def hertz_eom():
    """A 2 kg mass dropped onto a Hertz contact; C_H and a (default zero) drag are parameters."""
    m = lg.Model("lgc_hertz_drop")
    t = m.t
    mass, g, ch, c = m.parameters(mass=2.0, g=9.81, C_H=1.0e8, c=0.0)
    z = m.coordinates("z")
    m.kinetic_energy = mass * z.diff(t) ** 2 / 2
    m.potential_energy = mass * g * z
    m.element("contact", deflection=-z, force=comp.Hertz(C_H=ch))
    m.element("drag", deflection=z, damping=c)
    m.output("f_contact", m.force_of("contact"))
    return lg.derive(m)


@pytest.fixture(scope="module")
def hertz_drop(hertz_eom):
    return lg.build(hertz_eom)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["dopri5", "rosenbrock"])
def test_hertz_drop_bounces_and_loses_contact(hertz_drop, hertz_eom, method):
    h, mg, ch = 0.05, 2.0 * 9.81, 1.0e8
    t = np.linspace(0.0, 0.4, 8001)
    r = lg.simulate(hertz_drop, t, y0=[h, 0.0], method=method, rtol=1e-10, atol=1e-13)
    z, f = r.q[0], r.outputs["f_contact"]
    # largest penetration from energy: m g (h + d) = 2/5 C_H d^(5/2)
    dmax = brentq(lambda d: mg * (h + d) - 0.4 * ch * d ** 2.5, 1e-9, 1e-2)
    assert -z.min() == pytest.approx(dmax, rel=1e-4)
    assert f.max() == pytest.approx(ch * dmax ** 1.5, rel=2e-4)
    # loss of contact: exactly zero force whenever the mass is above the ground, C_H |z|^1.5 below
    np.testing.assert_array_equal(f[z > 0], 0.0)
    np.testing.assert_allclose(f[z < 0], ch * (-z[z < 0]) ** 1.5, rtol=1e-9)
    # it left the ground again and, without damping, rebounds to the drop height
    t_free = np.sqrt(2 * h / 9.81)
    after = t > 1.5 * t_free
    assert z[after].max() == pytest.approx(h, rel=1e-4)
    assert np.count_nonzero(np.diff((z < 0).astype(int)) != 0) >= 2  # contact made and lost
    if method == "dopri5":  # the numpy reference evaluator (lambdified Max) agrees
        # derive rewrites Max as Piecewise((0, d <= 0), (d**1.5, True)); numpy's select evaluates
        # both branches, so the discarded one warns for d < 0 (the compiled code evaluates one)
        with np.errstate(invalid="ignore"):
            q_ref, _, outs = ReferenceSystem(hertz_eom).simulate(t, y0=[h, 0.0], rtol=1e-10,
                                                                                atol=1e-13)
        np.testing.assert_allclose(q_ref[0], z, atol=1e-7)
        np.testing.assert_allclose(outs["f_contact"], f, atol=1e-3 * f.max())


@pytest.mark.slow
def test_hertz_drop_comes_to_rest_at_the_static_deflection(hertz_drop):
    law = comp.Hertz(C_H=1.0e8)
    delta_s = law.static_deflection(2.0 * 9.81)  # (m g / C_H)^(2/3)
    assert delta_s == pytest.approx((2.0 * 9.81 / 1.0e8) ** (2 / 3))
    r = lg.simulate(hertz_drop, np.linspace(0.0, 3.0, 301), y0=[0.01, 0.0], params={"c": 40.0},
                    method="rosenbrock", rtol=1e-8, atol=1e-12)
    assert r.q[0, -1] == pytest.approx(-delta_s, rel=1e-4)
    assert r.outputs["f_contact"][-1] == pytest.approx(2.0 * 9.81, rel=1e-4)
    # Newton on the compiled right-hand side (the Jacobian of Max(0, d)^(3/2)), at another C_H
    q = static_equilibrium(hertz_drop, params={"C_H": 4.0e8}, q0=[-1e-5])
    assert q[0] == pytest.approx(-(2.0 * 9.81 / 4.0e8) ** (2 / 3), rel=1e-9)


# ------------------------------------------------------------------ compiled: buffer + damper
M_LAT, K_LAT, V0 = 3000.0, 2.0e5, 0.85


def damper_hand(v):
    """Table 3 secondary damper, written out by hand."""
    return np.where(v <= -0.05, 14143 * v - 2361.6, np.where(v <= 0.05, 61375 * v, 18221 * v + 2157.7))


def buffer_hand(y):
    """Eq. (8) buffers left and right with a 5 kN/mm stop beyond 40 mm (SI)."""
    x = np.abs(y) * 1e3
    f = np.where(x > 40.0, eq8_kN(40.0) + 5.0 * (x - 40.0), eq8_kN(x))
    return np.sign(y) * f * 1e3


@pytest.fixture(scope="module")
def lateral_stop():
    """A carbody mass on a lateral spring, the Table-3 secondary damper and two eq.-(8) buffers."""
    m = lg.Model("lgc_lateral_buffer")
    t = m.t
    mass, k, p = m.parameters(mass=M_LAT, k=K_LAT, P=0.0)
    y = m.coordinates("y")
    m.kinetic_energy = mass * y.diff(t) ** 2 / 2
    m.element("spring", deflection=y, stiffness=k)
    m.element("damper", deflection=y, force=comp.PiecewiseLinearDamper(**TABLE3_SECONDARY))
    m.element("buffer", deflection=y, force=comp.PolynomialBuffer(**EQ8_LATERAL_BUFFER, stop=40.0,
                                                                  stop_stiffness=5.0, two_sided=True))
    m.load("push", along=y, force=p)
    return lg.build(lg.derive(m))


@pytest.mark.slow
def test_buffer_and_damper_end_to_end(lateral_stop):
    t = np.linspace(0.0, 1.5, 3001)
    r = lg.simulate(lateral_stop, t, y0=[0.0, V0], method="dopri5", rtol=1e-10, atol=1e-13)
    y, v = r.q[0], r.qd[0]
    # the run crosses every piece: both damper knees, both buffers, the stop on the right
    assert y.max() > 0.040 and y.min() < -0.017 and v.min() < -0.05
    # the compiled element forces are the laws, point by point
    np.testing.assert_allclose(r.forces["damper"], damper_hand(v), rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(r.forces["buffer"], buffer_hand(y), rtol=1e-9, atol=1e-6)
    # and the trajectory is that of the hand-written equation of motion
    ref = solve_ivp(lambda _t, s: [s[1], -(K_LAT * s[0] + buffer_hand(s[0]) + damper_hand(s[1])) / M_LAT],
                    (0.0, 1.5), [0.0, V0], t_eval=t, rtol=1e-11, atol=1e-14, method="DOP853", max_step=1e-3)
    np.testing.assert_allclose(y, ref.y[0], atol=1e-7)


@pytest.mark.slow
def test_buffer_static_deflection_under_a_load(lateral_stop):
    P = 2.0e4  # beyond spring + preload: k y + F_eq8(y) = P, in the polynomial range
    y_hand = brentq(lambda y: K_LAT * y + buffer_hand(y) - P, 0.0171, 0.040)
    q = static_equilibrium(lateral_stop, params={"P": P}, q0=[0.025])
    assert q[0] == pytest.approx(y_hand, rel=1e-9)
