"""Model definition and derivation checks: half-DOF outputs, energies, bounds, imports, names, masses, linearisation.

Each test fails on the code before the fix: a silent wrong answer, an unclear message or a
wrong refusal (rows of docs/bad_inputs.md).
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen.common.errors import DerivationError, ModelError


def _series_quarter_car(name: str = "lg_series_qc") -> lg.Model:
    """The README quarter car with its damper in series with a top-mount spring (node y: half DOF)."""
    m = lg.Model(name)
    t = m.t
    ms, mu = m.parameters(ms=250.0, mu=40.0)
    ks = m.parameter("ks", 16.0, unit="kN/m")
    kd = m.parameter("kd", 30.0, unit="kN/m")
    cs = m.parameter("cs", 1.0, unit="kN*s/m")
    kt = m.parameter("kt", 160.0, unit="kN/m")
    zs, zu, y = m.coordinates("z_s z_u y")
    w = m.input("w")
    m.kinetic_energy = (ms * zs.diff(t) ** 2 + mu * zu.diff(t) ** 2) / 2
    m.element("susp", deflection=zs - zu, stiffness=ks)
    m.element("top", deflection=zs - y, stiffness=kd)
    m.element("damper", deflection=y - zu, damping=cs)
    m.element("tyre", deflection=zu - w, stiffness=kt)
    m.output("acc_y", y.diff(t, 2))
    m.output("vel_y", y.diff(t))
    return m


# ---------------------------------------------------------------- accelerations of half DOF
def test_half_dof_acceleration_output_closed_form():
    # y'' of a half DOF was left as a symbol the generated code sets to 0
    eom = lg.derive(_series_quarter_car())
    assert [c.func.__name__ for c in eom.half_dof] == ["y"]
    tab = eom.table
    zs, zu, y = eom.q
    acc = eom.outputs["acc_y"]
    assert tab.a[y] not in acc.free_symbols
    # closed form: cs (y' - zu') = kd (zs - y)  =>  y'' = zu'' + kd/cs (zs' - y')
    kd, cs = sp.Symbol("kd"), sp.Symbol("cs")
    expected = tab.a[zu] + kd / cs * (tab.rates[zs] - tab.rates[y])
    assert sp.simplify(acc - expected) == 0


@pytest.mark.slow
def test_half_dof_acceleration_output_matches_finite_differences():
    # the compiled output equals d/dt of the simulated half-DOF rate
    system = lg.build(lg.derive(_series_quarter_car()))
    t = np.linspace(0.0, 1.0, 4001)
    w = 0.01 * np.sin(2 * np.pi * 3.0 * t)
    r = lg.simulate(system, t, inputs={"w": w}, rtol=1e-10, atol=1e-12)
    acc, vel = r.outputs["acc_y"], r.outputs["vel_y"]
    fd = np.gradient(vel, t)
    rms = np.sqrt(np.mean(acc ** 2))
    assert rms > 0.1  # it was exactly 0.0 at every time
    assert np.max(np.abs(acc[5:-5] - fd[5:-5])) < 1e-3 * np.max(np.abs(acc))


# ---------------------------------------------------------------- rates in the potential, none in the dissipation
def test_potential_energy_with_a_rate_is_refused_naming_the_term():
    m = lg.Model("lg_v_rate")
    t = m.t
    k, c = m.parameters(k=10.0, c=2.0)
    z = m.coordinates("z")
    with pytest.raises(ModelError, match=r"potential energy has the term .*Derivative\(z\(t\), t\)"):
        m.potential_energy = k * z ** 2 / 2 + c * z * z.diff(t)
    m.potential_energy = k * z ** 2 / 2  # without the rate term it is fine


def test_dissipation_without_a_rate_is_refused_naming_the_term():
    m = lg.Model("lg_d_norate")
    t = m.t
    k, c = m.parameters(k=10.0, c=2.0)
    z = m.coordinates("z")
    with pytest.raises(ModelError, match=r"dissipation function has the term k\*z\(t\)\*\*2/2 without a coordinate rate"):
        m.dissipation = c * z.diff(t) ** 2 / 2 + k * z ** 2 / 2
    with pytest.raises(ModelError, match=r"without a coordinate rate"):
        m.dissipation = c * (z.diff(t) + z) ** 2 / 2  # hides c z^2/2 inside a square
    with pytest.raises(ModelError, match=r"dissipation function c\*z\(t\)\*\*2 contains no coordinate rate"):
        m.dissipation = c * z ** 2
    m.dissipation = c * z.diff(t) ** 2 / 2 * (1 + z ** 2)  # position-dependent damping is fine
    w = m.input("w")
    m.dissipation = c * (z.diff(t) - w.diff(t)) ** 2 / 2  # its c w'^2/2 part is free of q and q': harmless


# ---------------------------------------------------------------- units of bounds
def test_bounds_are_in_the_value_unit_or_per_bound_pairs():
    # one definition of the unit of bounds, two spellings
    m = lg.Model("lg_bounds_units")
    m.parameter("ka", 20.0, unit="kN/m", free=True, bounds=(10.0, 30.0))
    m.parameter("kb", 20.0, unit="kN/m", free=True, bounds=((1e4, "N/m"), (30.0, "kN/m")))
    m.parameter("kc", 20.0, unit="kN/m", free=True, bounds=((10.0, "N/mm"), math.inf))
    info = m.parameter_info
    assert info["ka"].bounds == pytest.approx((1e4, 3e4))
    assert info["kb"].bounds == pytest.approx((1e4, 3e4))
    assert info["kc"].bounds[0] == pytest.approx(1e4) and info["kc"].bounds[1] == math.inf


def test_bounds_given_in_si_with_a_unit_default_is_refused_not_rescaled():
    # bounds in SI with unit="kN/m" became (1e7, 3e7) and pinned the fit
    m = lg.Model("lg_bounds_si")
    with pytest.raises(ModelError, match=r"default 20000 \(SI\) lies outside its bounds .*in the value's unit 'kN/m'"):
        m.parameter("ks", 20.0, unit="kN/m", free=True, bounds=(1e4, 3e4))
    assert m.name_kind("ks") is None


@pytest.mark.parametrize("bounds, msg", [
    ((3.0, 1.0), "inverted or empty"),
    ((2.0, 2.0), "inverted or empty"),
    ((0.0, 0.5), "lies outside its bounds"),
    ((float("nan"), 3.0), "NaN"),
    (((1.0, "N*s/m"), (3.0, "N/m")), "not a unit of the same quantity"),
    (((1.0, "furlong"), 3.0), "unknown unit"),
    ((1.0, 2.0, 3.0), "bounds must be two numbers"),
])
def test_bad_bounds_are_errors(bounds, msg):
    # a default outside its bounds, or inverted bounds, is an error
    m = lg.Model("lg_bad_bounds")
    with pytest.raises(ModelError, match=msg):
        m.parameter("k", 1.0, unit="N/m", bounds=bounds)


# ---------------------------------------------------------------- an element without a force law
def test_element_without_a_force_law_is_refused():
    m = lg.Model("lg_empty_element")
    z = m.coordinates("z")
    with pytest.raises(ModelError, match=r"element 'gap' has no stiffness, damping or force"):
        m.element("gap", deflection=z)
    assert m.name_kind("gap") is None


# ---------------------------------------------------------------- modules imported by model files
_MODEL_SRC = '''
import vehicle_params
from lagrange_gen import Model
model = Model("lg_imports_{tag}")
k = model.parameter("k", vehicle_params.K)
'''


def test_model_files_in_different_folders_get_their_own_imports(tmp_path):
    paths = {}
    for tag, value in (("a", 100.0), ("b", 200.0)):
        d = tmp_path / tag
        d.mkdir()
        (d / "vehicle_params.py").write_text(f"K = {value}\n")
        (d / "model.py").write_text(_MODEL_SRC.format(tag=tag))
        paths[tag] = d / "model.py"

    def k_of(tag):
        return lg.load_model(paths[tag]).parameter_info["k"].value

    assert (k_of("a"), k_of("b"), k_of("a")) == (100.0, 200.0, 100.0)


def test_a_module_imported_elsewhere_does_not_shadow_the_model_folder(tmp_path, monkeypatch):
    # a same-named module already in sys.modules is set aside, then put back
    import sys
    import types

    other = types.ModuleType("vehicle_params")
    other.K = -1.0
    other.__file__ = str(tmp_path / "elsewhere" / "vehicle_params.py")  # a user module of another folder
    monkeypatch.setitem(sys.modules, "vehicle_params", other)
    (tmp_path / "vehicle_params.py").write_text("K = 300.0\n")
    (tmp_path / "model.py").write_text(_MODEL_SRC.format(tag="c"))
    assert lg.load_model(tmp_path / "model.py").parameter_info["k"].value == 300.0
    assert sys.modules["vehicle_params"] is other


def test_standard_library_names_in_the_model_folder_are_not_set_aside(tmp_path):
    # a helper named like a stdlib module must not replace it for everyone
    import random
    import sys

    (tmp_path / "random.py").write_text("K = 1.0\n")
    (tmp_path / "model.py").write_text(_MODEL_SRC.replace("vehicle_params", "random").format(tag="d"))
    with pytest.raises(ModelError, match="has no attribute 'K'"):
        lg.load_model(tmp_path / "model.py")  # as in a fresh run: `random` is already imported
    assert sys.modules["random"] is random


# ---------------------------------------------------------------- output names against result columns
def test_output_names_may_not_repeat_result_columns():
    # simulate --out names its columns t, q..., <q>_dot..., outputs...
    m = lg.Model("lg_columns")
    t = m.t
    zs = m.coordinates("z_s")
    with pytest.raises(ModelError, match=r"output name 'z_s_dot' is the generated result column of the rate of coordinate 'z_s'"):
        m.output("z_s_dot", zs.diff(t))
    m.output("v_s", zs.diff(t))
    m.output("z_u_dot", zs.diff(t))  # no coordinate z_u yet: a plain name
    with pytest.raises(ModelError, match=r"coordinate name 'z_u' would name its rate column 'z_u_dot', which is already a output"):
        m.coordinates("z_u")
    with pytest.raises(ModelError, match=r"coordinate name 'z_s_dot' is the generated result column"):
        m.coordinates("z_s_dot")


# ---------------------------------------------------------------- negative masses
def test_negative_mass_names_the_parameter_and_the_sign():
    # the message was "the combination of z_s carries no inertia"
    m = lg.Model("lg_negative_mass")
    t = m.t
    ms, k = m.parameters(ms=-250.0, k=1000.0)
    zs = m.coordinates("z_s")
    m.kinetic_energy = ms * zs.diff(t) ** 2 / 2
    m.element("spring", deflection=zs, stiffness=k)
    with pytest.raises(DerivationError, match=r"negative inertia .*parameter 'ms' has the negative default -250"):
        lg.derive(m)


# ---------------------------------------------------------------- model names too long
def test_model_name_too_long_for_a_file_name_is_refused_at_definition():
    # it failed with an OSError after the derivation
    with pytest.raises(ModelError, match=r"is 300 characters long; at most 64"):
        lg.Model("m" * 300)
    assert lg.Model("m" * 64).name == "m" * 64


# ---------------------------------------------------------------- rates in deflections
def test_deflection_with_a_rate_names_the_element():
    # it reported "contains accelerations (internal error)" at build time
    m = lg.Model("lg_rate_deflection")
    t = m.t
    c = m.parameter("c", 5.0)
    z = m.coordinates("z")
    with pytest.raises(ModelError, match=r"element 'visc': its deflection contains Derivative\(z\(t\), t\): it must be "
                                         r"a function d\(q, inputs, t\) of the coordinates, inputs and t only"):
        m.element("visc", deflection=z.diff(t), stiffness=c)
    with pytest.raises(ModelError, match=r"load 'push': its displacement 'along' contains"):
        m.load("push", along=z.diff(t), force=c)


# ---------------------------------------------------------------- unicode names
@pytest.mark.parametrize("define", [
    lambda: lg.Model("größe"),
    lambda: lg.Model("lg_uni").coordinates("θ"),
    lambda: lg.Model("lg_uni").parameter("μ", 1.0),
    lambda: lg.Model("lg_uni").output("ä", 1),
])
def test_one_name_rule_for_model_and_symbols(define):
    # a unicode model name was accepted while unicode coordinates were refused
    with pytest.raises(ModelError, match=r"non-ASCII characters: names become C and Python identifiers and file names"):
        define()


def test_model_name_follows_the_same_rule_as_symbol_names():
    # the rule is the shared check_name
    from lagrange_gen.definition.model import check_name

    for bad in ("_hidden", "1st", "a b", "abc\n", "class"):
        with pytest.raises(ModelError):
            lg.Model(bad)
        with pytest.raises(ModelError):
            check_name(bad, "coordinate")


# ---------------------------------------------------------------- singular mass matrices
def _spherical_pendulum() -> lg.Model:
    m = lg.Model("lg_spherical_pendulum")
    t = m.t
    mp, ln, g = m.parameters(mp=1.0, l=1.0, g=9.81)
    th, ph = m.coordinates("theta phi")
    x, y, z = ln * sp.sin(th) * sp.cos(ph), ln * sp.sin(th) * sp.sin(ph), -ln * sp.cos(th)
    m.kinetic_energy = mp * (x.diff(t) ** 2 + y.diff(t) ** 2 + z.diff(t) ** 2) / 2
    m.potential_energy = mp * g * z
    return m


def test_spherical_pendulum_is_a_coordinate_singularity_not_an_error():
    # singular only at theta = 0, which the motion never visits
    with pytest.warns(UserWarning, match=r"singular at q = 0 but regular at generic configurations: a coordinate singularity"):
        eom = lg.derive(_spherical_pendulum())
    from lagrange_gen.runtime.reference import ReferenceSystem

    ref = ReferenceSystem(eom)
    t = np.linspace(0.0, 2.0, 201)
    x0 = np.array([0.6, 0.0, 0.0, 1.5])  # theta, phi, theta', phi': a conical swing
    q, qd, _ = ref.simulate(t, y0=x0)
    th, thd, phd = q[0], qd[0], qd[1]
    energy = 0.5 * (thd ** 2 + np.sin(th) ** 2 * phd ** 2) - 9.81 * np.cos(th)
    assert np.ptp(energy) < 1e-6 and np.all(th > 0.05)


def test_mass_check_switch_and_state_check():
    # check_mass is reachable from a model file; a given state is checked
    from lagrange_gen.derivation.reduce import check_mass_matrix

    m = _spherical_pendulum()
    m.check_mass = False
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        eom = lg.derive(m)
    with pytest.raises(DerivationError, match=r"singular at the given state: the combination of phi"):
        check_mass_matrix(eom, at={"theta": 0.0, "phi": 0.3})
    check_mass_matrix(eom, at={"theta": 0.4})


def test_missing_inertia_is_still_an_error():
    # singular everywhere (not only at q = 0) is a missing inertia
    m = lg.Model("lg_missing_inertia")
    t = m.t
    mm = m.parameter("mm", 2.0)
    a, b = m.coordinates("a b")
    m.kinetic_energy = mm * (a.diff(t) + b.diff(t)) ** 2 / 2
    with pytest.raises(DerivationError, match=r"singular .* at q = 0 and at generic configurations: the combination of a, b"):
        lg.derive(m)


# ---------------------------------------------------------------- linearisation away from equilibrium
def test_linearisation_about_a_non_equilibrium_warns():
    # a cart pendulum lying horizontal: K silently zero
    m = lg.Model("lg_cart_pendulum_flat")
    t = m.t
    mc, mp, ln, g = m.parameters(mc=2.0, mp=0.5, l=1.0, g=9.81)
    x, th = m.coordinates("x th")
    xp, yp = x + ln * sp.cos(th), ln * sp.sin(th)
    m.kinetic_energy = (mc * x.diff(t) ** 2 + mp * (xp.diff(t) ** 2 + yp.diff(t) ** 2)) / 2
    m.potential_energy = mp * g * yp
    eom = lg.derive(m)
    with pytest.warns(UserWarning, match=r"q = q' = 0 is not an equilibrium .* on th is -g\*l\*mp = -4\.905 .*lg\.linearize"):
        assert eom.K == sp.zeros(2, 2)


def test_linear_model_with_constant_load_does_not_warn():
    # a constant load on a linear model only shifts the rest point
    m = lg.Model("lg_hanging_mass")
    t = m.t
    mass, k, g = m.parameters(mass=1.0, k=100.0, g=9.81)
    z = m.coordinates("z")
    m.kinetic_energy = mass * z.diff(t) ** 2 / 2
    m.potential_energy = mass * g * z
    m.element("spring", deflection=z, stiffness=k)
    eom = lg.derive(m)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert eom.K[0, 0] == sp.Symbol("k")



def test_preload_balancing_the_weight_to_rounding_does_not_warn():
    # 0.1 * 3.0 != 0.3 in floating point: the rest point holds to rounding, which is no reason to warn
    m = lg.Model("lg_preloaded_hardening")
    t = m.t
    mass, g, f0, k = m.parameters(mass=0.1, g=3.0, f0=0.3, k=1.0e4)
    z = m.coordinates("z")
    m.kinetic_energy = mass * z.diff(t) ** 2 / 2
    m.potential_energy = mass * g * z
    m.element("nest", deflection=-z, force=lambda d, v: f0 + k * d ** 3)
    eom = lg.derive(m)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert eom.K[0, 0] == 0


def test_non_equilibrium_of_a_tabled_function_is_evaluated_and_named():
    # an implemented function (how the contact tables enter a model) in the force at q = 0
    class h_tab(sp.Function):                                   # a rise table with slope 0.1 at 0
        _imp_ = staticmethod(lambda x: 0.5 + 0.1 * x)

        def fdiff(self, argindex=1):
            return sp.Float(0.1)

    m = lg.Model("lg_tabled_pendulum")
    t = m.t
    mass, g = m.parameters(mass=2.0, g=9.81)
    th = m.coordinates("th")
    h = h_tab
    m.kinetic_energy = mass * th.diff(t) ** 2 / 2
    m.potential_energy = mass * g * h(sp.sin(th))
    eom = lg.derive(m)
    with pytest.warns(UserWarning, match=r"not an equilibrium .* on th .* = -1\.962 "):
        eom.K

# ----------------------------------------------------- the public, read-only names of a model
def test_model_names_is_a_public_read_only_view():
    m = lg.Model("lg_names_view")
    m.coordinates("z")
    m.parameter("k", 1.0)
    assert dict(m.names) == {"z": "coordinate", "k": "parameter"}
    with pytest.raises(TypeError):
        m.names["w"] = "input"


def test_symbol_table_rates_do_not_clash_with_model_inputs():
    m = lg.Model("lg_rates_name")
    z = m.coordinates("z")
    w = m.input("w")
    assert m.u == (w,)
    eom = lg.derive(_series_quarter_car("lg_series_qc"))
    assert eom.table.rates[eom.q[0]] == eom.us[0]
    assert not hasattr(eom.table, "u")
    del z


_SPHERICAL_SRC = '''
import sympy as sp
from lagrange_gen import Model
model = Model("lg_spherical_cli")
t = model.t
mp, l, g = model.parameters(mp=1.0, l=1.0, g=9.81)
th, ph = model.coordinates("theta phi")
x, y, z = l*sp.sin(th)*sp.cos(ph), l*sp.sin(th)*sp.sin(ph), -l*sp.cos(th)
model.kinetic_energy = mp*(x.diff(t)**2 + y.diff(t)**2 + z.diff(t)**2)/2
model.potential_energy = mp*g*z
'''


def test_inspect_no_check_mass_flag(tmp_path, capsys):
    # the mass check can be switched off from the command line (inspect)
    from lagrange_gen.cli.main import main

    path = tmp_path / "spherical.py"
    path.write_text(_SPHERICAL_SRC)
    with pytest.warns(UserWarning, match="coordinate singularity"):
        assert main(["inspect", str(path)]) == 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["inspect", str(path), "--no-check-mass"]) == 0
    assert "theta" in capsys.readouterr().out


def test_generic_mass_check_skips_points_outside_the_domain():
    # a generic point where sqrt(L^2 - y^2) is not real gives no information
    m = lg.Model("lg_domain")
    t = m.t
    mm, L = m.parameters(mm=1.0, L=0.02)
    x, y = m.coordinates("x y")
    m.constrain(x, sp.sqrt(L ** 2 - y ** 2))
    m.kinetic_energy = mm * (x.diff(t) ** 2 + y.diff(t) ** 2) / 2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert lg.derive(m).n == 1


def test_coupled_half_dof_accelerations_match_finite_differences():
    # two coupled half DOF (the A u_h = b system solved as a whole)
    from lagrange_gen.runtime.reference import ReferenceSystem

    m = lg.Model("lg_two_half_dof")
    t = m.t
    mass, k, kd, c1, c2, c3 = m.parameters(mass=5.0, k=2000.0, kd=1500.0, c1=60.0, c2=40.0, c3=25.0)
    z, y1, y2 = m.coordinates("z y1 y2")
    w = m.input("w")
    m.kinetic_energy = mass * z.diff(t) ** 2 / 2
    m.element("main", deflection=z - w, stiffness=k)
    m.element("top", deflection=z - y1, stiffness=kd)
    m.element("d1", deflection=y1 - y2, damping=c1)
    m.element("d2", deflection=y2 - w, damping=c2)
    m.element("d3", deflection=y1 - w, damping=c3, stiffness=kd / 3)
    for c in (y1, y2):
        m.output(f"acc_{c.func.__name__}", c.diff(t, 2))
        m.output(f"vel_{c.func.__name__}", c.diff(t))
    eom = lg.derive(m)
    assert len(eom.half_dof) == 2
    tt = np.linspace(0.0, 1.0, 2001)
    _, _, out = ReferenceSystem(eom).simulate(tt, inputs={"w": 0.01 * np.sin(2 * np.pi * 2.0 * tt)}, rtol=1e-11, atol=1e-13)
    for c in ("y1", "y2"):
        acc, fd = out[f"acc_{c}"], np.gradient(out[f"vel_{c}"], tt)
        assert np.max(np.abs(acc)) > 0.05
        assert np.max(np.abs(acc[5:-5] - fd[5:-5])) < 2e-3 * np.max(np.abs(acc))


def test_force_law_using_other_coordinates_is_converted():
    """A law F(d, v) that also uses a coordinate directly (k d (1 + y^2)) enters the equations in the
    internal symbols (it kept the user's y(t) before: a raw TypeError with half DOF, junk otherwise)."""
    import numpy as np

    from lagrange_gen.runtime.reference import ReferenceSystem

    m = lg.Model("lg_law_coords")
    t = m.t
    mass, k = m.parameters(m=1.0, k=100.0)
    z, y = m.coordinates("z y")
    m.kinetic_energy = mass * z.diff(t) ** 2 / 2 + mass * y.diff(t) ** 2 / 2
    m.element("s", deflection=z - y, force=lambda d, v: k * d * (1 + y ** 2))
    e = lg.derive(m)
    assert not e.forcing.atoms(sp.Function)
    x = np.array([0.3, -0.2, 0.0, 0.0])
    acc = ReferenceSystem(e).rhs(0.0, x, np.array([1.0, 100.0]), np.zeros(0), np.zeros(0), np.zeros(0))[2:]
    f = 100.0 * (0.3 + 0.2) * (1 + 0.04)
    assert np.allclose(acc, [-f, f])

    # between two half DOF (massless, damped), the state-dependent damper derives as first-order states
    m2 = lg.Model("lg_law_half")
    t = m2.t
    mass, k, c1, c2 = m2.parameters(m=1.0, k=100.0, c1=2.0, c2=3.0)
    z, h1, h2 = m2.coordinates("z h1 h2")
    m2.kinetic_energy = mass * z.diff(t) ** 2 / 2
    m2.element("s", deflection=z - h1, stiffness=k)
    m2.element("d1", deflection=h1 - h2, force=lambda d, v: c1 * v * (1 + h1 ** 2))
    m2.element("d2", deflection=h2, damping=c2)
    assert [c.func.__name__ for c in lg.derive(m2).half_dof] == ["h1", "h2"]
