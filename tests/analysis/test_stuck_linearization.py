"""Linearisation of DryFriction contacts about the stuck state, or sliding (issue 26, item 4).

Closed forms: two masses ``m1``, ``m2``; ``m1`` on a spring ``k1`` to ground, ``m2`` on ``m1``
through a spring ``k2`` in parallel with a dry-friction link.  Stuck, the link makes them one
rigid body: ``omega^2 = k1 / (m1 + m2)`` (and a zero eigenvalue: the stuck deflection is
arbitrary).  Sliding, Coulomb's constant force adds nothing: the two-mass frequencies of
``M = diag(m1, m2)``, ``K = [[k1 + k2, -k2], [-k2, k2]]``.  No compiled module.
"""
from __future__ import annotations

import numpy as np
import pytest

import lagrange_gen as lg
from lagrange_gen import components
from lagrange_gen.common.errors import ModelError

M1, M2, K1, K2, F = 2.0, 3.0, 400.0, 900.0, 50.0
K3 = 1e5  # cubic term of the ground spring in the gravity variant (equilibrium off q = 0)


def two_mass(gravity: bool = False, normal: float | None = None, damper: bool = False) -> lg.Model:
    """The two masses of the module docstring (``gravity``: vertical, a cubic ground spring)."""
    m = lg.Model("two_mass_stuck")
    m1, m2, k1, k2, g = m.parameters(m1=M1, m2=M2, k1=K1, k2=K2, g=9.81 if gravity else 0.0)
    x1, x2 = m.coordinates("x1 x2")
    t = m.t
    m.kinetic_energy = m1 * x1.diff(t) ** 2 / 2 + m2 * x2.diff(t) ** 2 / 2
    m.potential_energy = -(m1 * x1 + m2 * x2) * g
    if gravity:
        m.element("s1", deflection=x1, force=lambda d, v: k1 * d + K3 * d ** 3)
    else:
        m.element("s1", deflection=x1, stiffness=k1)
    m.element("s2", deflection=x2 - x1, stiffness=k2)
    if damper:  # a relative damper whose coefficient c0 - a V turns negative above V = c0 / a
        c0, a, V = m.parameters(c0=30.0, a=2.0, V=1.0)
        m.element("d2", deflection=x2 - x1, damping=c0 - a * V)
    if normal is None:
        law = components.DryFriction(static=F, kinetic=F)
    else:
        law = components.DryFriction(static=0.5, kinetic=0.4, normal=m.parameter("N", normal))
    m.element("link", deflection=x2 - x1, force=law)
    return m


def two_mass_frequencies(k1: float) -> np.ndarray:
    Mm = np.diag([M1, M2])
    Kk = np.array([[k1 + K2, -K2], [-K2, K2]])
    return np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(Mm, Kk)).real)) / (2 * np.pi)


@pytest.fixture(scope="module")
def eom():
    return lg.derive(two_mass())


def test_a_stuck_link_linearises_to_one_rigid_body(eom):
    lin = lg.linearize(eom)
    assert lin.stuck == ("link",)
    w = np.linalg.eigvals(lin.A)
    osc = w[np.abs(w) > 1e-6]
    np.testing.assert_allclose(np.sort(osc.imag), np.array([-1.0, 1.0]) * np.sqrt(K1 / (M1 + M2)), rtol=1e-12)
    np.testing.assert_allclose(osc.real, 0.0, atol=1e-10)
    # the reduced system: 3 states (x1, x2 free; one rate: x1' = x2'), a zero eigenvalue (the stuck deflection)
    assert lin.A_reduced.shape == (3, 3) and lin.basis.shape == (4, 3)
    ms = lg.modes(eom)
    assert len(ms) == 1
    assert ms[0].natural_frequency == pytest.approx(np.sqrt(K1 / (M1 + M2)) / (2 * np.pi), rel=1e-12)
    assert ms[0].shape["x1"] == pytest.approx(1.0) and ms[0].shape["x2"] == pytest.approx(1.0)


def test_sliding_gives_the_two_mass_frequencies(eom):
    lin = lg.linearize(eom, friction="sliding")
    assert lin.stuck == () and lin.basis is None
    f = [m.natural_frequency for m in lg.modes(eom, friction="sliding")]
    np.testing.assert_allclose(f, two_mass_frequencies(K1), rtol=1e-12)


@pytest.mark.filterwarnings("ignore:q = q' = 0 is not an equilibrium")
def test_off_zero_equilibrium_stuck_and_sliding_without_the_jump_of_sign():
    """Gravity and a cubic spring: the rest state is off q = 0, so the state matrix is the
    evaluator's Jacobian; a central difference across v = 0 would see sign's jump (a spurious
    MHz mode on the old main)."""
    eom = lg.derive(two_mass(gravity=True))
    lin = lg.linearize(eom)
    x1 = lin.q0[0]
    assert K1 * x1 + K3 * x1 ** 3 == pytest.approx((M1 + M2) * 9.81, rel=1e-9)
    k_eff = K1 + 3 * K3 * x1 ** 2
    ms = lg.modes(eom)
    assert [m.natural_frequency for m in ms] == pytest.approx([np.sqrt(k_eff / (M1 + M2)) / (2 * np.pi)], rel=1e-6)
    f = [m.natural_frequency for m in lg.modes(eom, friction="sliding")]
    np.testing.assert_allclose(f, two_mass_frequencies(k_eff), rtol=1e-6)


def test_a_contact_with_zero_limit_slides_unless_chosen_stuck():
    """Lift-off (normal force N < 0): the limits are of max(N, 0) = 0, it cannot stick."""
    eom = lg.derive(two_mass(normal=-10.0))
    assert lg.linearize(eom).stuck == ()
    np.testing.assert_allclose([m.natural_frequency for m in lg.modes(eom)], two_mass_frequencies(K1), rtol=1e-12)
    lin = lg.linearize(eom, friction={"link": "stuck"})
    assert lin.stuck == ("link",)
    assert [m.natural_frequency for m in lg.modes(eom, friction={"link": "stuck"})] == pytest.approx(
        [np.sqrt(K1 / (M1 + M2)) / (2 * np.pi)], rel=1e-12)
    eom_n = lg.derive(two_mass(normal=10.0))   # in compression: stuck by default
    assert lg.linearize(eom_n).stuck == ("link",)
    assert lg.linearize(eom_n, friction={"link": "sliding"}).stuck == ()


def test_critical_speed_stuck_and_sliding():
    """A relative damper c0 - a V: sliding, the relative mode loses its damping at V = c0 / a;
    stuck, the relative motion is frozen and nothing goes unstable."""
    eom = lg.derive(two_mass(damper=True))
    cs = lg.critical_speed(eom, "V", (1.0, 40.0), friction="sliding")
    assert cs.speed == pytest.approx(30.0 / 2.0, rel=1e-6)
    info: dict = {}
    assert lg.critical_speed(eom, "V", (1.0, 40.0), info=info) is None and info["reason"] == "stable"


@pytest.mark.parametrize("bad, match", [
    ("stick", "friction must be 'stuck' or 'sliding'"),
    (1, "friction must be 'stuck' or 'sliding'"),
    ({"wedge": "stuck"}, "'wedge', not a DryFriction contact of model 'two_mass_stuck'; its contacts: link"),
    ({"link": "locked"}, r"friction\['link'\] must be 'stuck' or 'sliding', got 'locked'"),
])
def test_a_bad_friction_choice_is_a_clear_error(eom, bad, match):
    for call in (lambda: lg.linearize(eom, friction=bad), lambda: lg.modes(eom, friction=bad),
                 lambda: lg.critical_speed(eom, "k1", (1.0, 2.0), friction=bad)):
        with pytest.raises(ModelError, match=match):
            call()


def test_implicit_constraints_and_a_stuck_contact():
    """Two bodies on an implicit rigid link, a spring to ground, dry friction of the first on a
    third mass m3 on its own spring: stuck, one body m1 + m2 + m3 on k + k3; sliding, the link's
    body m1 + m2 on k and m3 on k3."""
    m = lg.Model("link_stuck")
    m1, m2, m3, k, k3, ll = m.parameters(m1=1.0, m2=1.5, m3=0.5, k=250.0, k3=80.0, L=0.2)
    x1, x2, x3 = m.coordinates("x1 x2 x3")
    t = m.t
    m.kinetic_energy = (m1 * x1.diff(t) ** 2 + m2 * x2.diff(t) ** 2 + m3 * x3.diff(t) ** 2) / 2
    m.constraint("link", x2 - x1 - ll)
    m.element("spring", deflection=x2 - ll, stiffness=k)
    m.element("s3", deflection=x3, stiffness=k3)
    m.element("rub", deflection=x1 - x3, force=components.DryFriction(static=5.0, kinetic=4.0))
    eom = lg.derive(m)
    q0 = [0.0, 0.2, 0.0]
    stuck = [md.natural_frequency for md in lg.modes(eom, q0=q0)]
    assert stuck == pytest.approx([np.sqrt((250.0 + 80.0) / 3.0) / (2 * np.pi)], rel=1e-9)
    sliding = sorted(md.natural_frequency for md in lg.modes(eom, q0=q0, friction="sliding"))
    assert sliding == pytest.approx(sorted([np.sqrt(250.0 / 2.5) / (2 * np.pi), np.sqrt(80.0 / 0.5) / (2 * np.pi)]),
                                    rel=1e-9)


def test_the_frequency_response_of_a_model_with_contacts_is_refused_in_one_line(eom):
    """Its input columns would be central differences across sign's jump: refused, not wrong."""
    from lagrange_gen.analysis import frf

    with pytest.raises(ModelError, match=r"frequency response of 'two_mass_stuck' is not available: its "
                                         r"DryFriction contacts \(link\)"):
        frf(eom, f=[1.0])


def test_eigen_sweep_takes_the_choice(eom):
    from lagrange_gen.analysis import eigen_sweep

    stuck = eigen_sweep(eom, "k1", [400.0, 1600.0])
    sliding = eigen_sweep(eom, "k1", [400.0, 1600.0], friction="sliding")
    for k, ms in zip((400.0, 1600.0), stuck.modes):
        assert [m.natural_frequency for m in ms] == pytest.approx([np.sqrt(k / (M1 + M2)) / (2 * np.pi)], rel=1e-12)
    for k, ms in zip((400.0, 1600.0), sliding.modes):
        np.testing.assert_allclose([m.natural_frequency for m in ms], two_mass_frequencies(k), rtol=1e-12)


MODEL_FILE = '''
from lagrange_gen import Model, components
model = Model("cli_stuck")
t = model.t
m1, m2, k1, k2, c0, a, V = model.parameters(m1=2.0, m2=3.0, k1=400.0, k2=900.0, c0=30.0, a=2.0, V=1.0)
x1, x2 = model.coordinates("x1 x2")
model.kinetic_energy = (m1 * x1.diff(t)**2 + m2 * x2.diff(t)**2) / 2
model.element("s1", deflection=x1, stiffness=k1)
model.element("s2", deflection=x2 - x1, stiffness=k2, damping=c0 - a * V)
model.element("link", deflection=x2 - x1, force=components.DryFriction(static=50.0, kinetic=50.0))
'''


def test_command_lines_take_friction(tmp_path):
    import io
    import json
    from contextlib import redirect_stderr, redirect_stdout

    from lagrange_gen.cli.main import main as cli_main

    path = tmp_path / "cli_stuck.py"
    path.write_text(MODEL_FILE)

    def cli(*args):
        out, err = io.StringIO(), io.StringIO()
        with redirect_stdout(out), redirect_stderr(err):
            rc = cli_main(list(args))
        return rc, out.getvalue(), err.getvalue()

    rc, out, err = cli("modes", str(path), "--json")
    assert rc == 0, err
    assert [m["natural_frequency"] for m in json.loads(out)["modes"]] == pytest.approx(
        [np.sqrt(400.0 / 5.0) / (2 * np.pi)], rel=1e-12)
    rc, out, err = cli("modes", str(path), "--json", "--friction", "sliding")
    assert rc == 0, err
    assert len(json.loads(out)["modes"]) == 2
    rc, out, err = cli("critical-speed", str(path), "--range", "1,40", "--json", "--friction", "sliding")
    assert rc == 0, err
    assert json.loads(out)["speed"] == pytest.approx(15.0, rel=1e-6)
    rc, out, err = cli("critical-speed", str(path), "--range", "1,40", "--json")
    assert rc == 0 and json.loads(out)["speed"] is None
    err = io.StringIO()
    with redirect_stderr(err), pytest.raises(SystemExit) as exc:   # argparse's one-line usage error
        cli_main(["modes", str(path), "--friction", "stick"])
    assert exc.value.code == 2 and "argument --friction: invalid choice: 'stick'" in err.getvalue()


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:q = q' = 0 is not an equilibrium")
def test_the_compiled_evaluator_gives_the_same_linearisations():
    """Builds the gravity variant: the compiled Jacobian (its mode parameters set to +-1) against numpy's."""
    from lagrange_gen.runtime.evaluators.compiled import CompiledEvaluator

    eom = lg.derive(two_mass(gravity=True))
    ev = CompiledEvaluator.from_eom(eom)
    for fr in ("stuck", "sliding"):
        got = [m.natural_frequency for m in lg.modes(eom, evaluator=ev, friction=fr)]
        ref = [m.natural_frequency for m in lg.modes(eom, friction=fr)]
        assert len(got) == (1 if fr == "stuck" else 2)
        np.testing.assert_allclose(got, ref, rtol=1e-8)
