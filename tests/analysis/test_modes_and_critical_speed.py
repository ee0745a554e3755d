"""The analysis layer (lagrange_gen.analysis): modes, sweeps, critical speeds, their command lines.

Checked against closed forms: a damped 2-DOF chain with stiffness-proportional damping, the free
conical wheelset (Klingel's kinematic frequency), a wheelset on lateral and yaw springs (the
Routh-Hurwitz critical speed), a first-order (half-DOF) relaxation mode.  No compiled module.
"""
from __future__ import annotations

import io
import json
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import lagrange_gen as lg
from lagrange_gen.analysis import LinearPoint, eigen_sweep
from lagrange_gen.cli.main import main as cli_main
from lagrange_gen.common.errors import LagrangeGenError, ModelError, SimulationError
from _vehicle_models import wheelset

ROOT = Path(__file__).resolve().parents[2]

TWO_DOF = '''
from lagrange_gen import Model
model = Model("two_dof")
t = model.t
m, k, kc, beta = model.parameters(m=10.0, k=4000.0, kc=1000.0, beta=0.002)
x1, x2 = model.coordinates("x1 x2")
model.kinetic_energy = m * (x1.diff(t)**2 + x2.diff(t)**2) / 2
model.element("s1", x1, stiffness=k, damping=beta * k)
model.element("s2", x2, stiffness=k, damping=beta * k)
model.element("sc", x1 - x2, stiffness=kc, damping=beta * kc)
'''

WHEELSET_FILE = '''
import sys
sys.path.insert(0, {tests!r})
from _vehicle_models import wheelset
model = wheelset()
'''


def _two_dof(tmp_path=None):
    ns: dict = {}
    exec(TWO_DOF, ns)
    return ns["model"]


def free_wheelset(scale: float = 1.0) -> lg.Model:
    """A free conical wheelset (lateral y, yaw psi), linear creep forces scaled by ``scale``."""
    m = lg.Model("free_wheelset")
    t = m.t
    mw, Iw = m.parameters(mw=1250.0, Iw=700.0)
    f11, f22, lam, b, r0, V = m.parameters(f11=7.0e6 * scale, f22=7.5e6 * scale, lam=0.15, b=0.75, r0=0.46, V=30.0)
    y, psi = m.coordinates("y psi")
    m.kinetic_energy = (mw * y.diff(t) ** 2 + Iw * psi.diff(t) ** 2) / 2
    m.load("lateral_creep", along=y, force=-2 * f11 * (y.diff(t) / V - psi))
    m.load("yaw_creep", along=psi, force=-2 * f22 * b * (b * psi.diff(t) / V + lam * y / r0))
    return m


# ----------------------------------------------------------------------------- modes
def test_two_dof_closed_form_modes():
    """M = m I, K = [[k+kc, -kc], [-kc, k+kc]], C = beta K: omega_1^2 = k/m, omega_2^2 = (k + 2 kc)/m,
    zeta_i = beta omega_i / 2; shapes [1, 1] and [1, -1]; energy shares 1/2 each."""
    eom = lg.derive(_two_dof())
    ms = lg.modes(eom)
    m, k, kc, beta = 10.0, 4000.0, 1000.0, 0.002
    w = np.sqrt([k / m, (k + 2 * kc) / m])
    assert len(ms) == 2
    for mode, wi, sign in zip(ms, w, (1, -1)):
        zeta = beta * wi / 2
        assert mode.natural_frequency == pytest.approx(wi / (2 * np.pi), rel=1e-10)
        assert mode.damping_ratio == pytest.approx(zeta, rel=1e-9)
        assert mode.frequency == pytest.approx(wi * np.sqrt(1 - zeta**2) / (2 * np.pi), rel=1e-10)
        assert mode.kind == "oscillatory" and mode.stable
        assert mode.shape["x1"] == pytest.approx(1.0)
        assert mode.shape["x2"] == pytest.approx(sign, abs=1e-9)
        assert mode.energy["x1"] == pytest.approx(0.5, abs=1e-9)
        assert sum(mode.energy.values()) == pytest.approx(1.0, abs=1e-12)
    # the eigenvalue re-derived from the reported numbers
    lam = ms[1].eigenvalue
    assert abs(lam) == pytest.approx(w[1], rel=1e-10)


def test_energy_shares_sum_to_one_and_rigid_mode_left_out():
    """A wheelset on springs plus a free longitudinal mass (rigid body: double zero, left out)."""
    m = wheelset()
    x = m.coordinates("x_free")
    m.kinetic_energy = m.kinetic_energy + 900.0 * x.diff(m.t) ** 2 / 2
    eom = lg.derive(m)
    lin = lg.linearize(eom)
    w = np.linalg.eigvals(lin.A)
    assert np.sum(np.abs(w) < 1e-9) == 2          # the free mass
    ms = lg.modes(eom)
    assert len(ms) == 2                            # two folded complex pairs, no rigid mode
    for mode in ms:
        assert sum(mode.energy.values()) == pytest.approx(1.0, abs=1e-9)
        assert max(abs(v) for v in mode.shape.values()) == pytest.approx(1.0)
        assert abs(mode.energy["x_free"]) < 1e-12
    f = [mode.natural_frequency for mode in ms]
    assert f == sorted(f)
    assert ms[0].name.split()[0] in {"y", "psi"} and "%" in ms[0].name


def test_half_dof_first_order_mode():
    """Mass m on spring k1 to a massless node h, h on a damper c and a spring k2 to ground: h is
    a half DOF; the three eigenvalues (one real, one pair) are the roots of the characteristic
    polynomial (m s^2 + k1)(c s + k1 + k2) - k1^2."""
    mdl = lg.Model("half")
    t = mdl.t
    m, k1, c = mdl.parameters(m=2.0, k1=800.0, c=30.0)
    x, h = mdl.coordinates("x h")
    mdl.kinetic_energy = m * x.diff(t) ** 2 / 2
    mdl.element("spring", x - h, stiffness=k1)
    mdl.element("damper", h, damping=c)
    mdl.element("ground", h, stiffness=50.0)
    eom = lg.derive(mdl)
    assert [s.func.__name__ for s in eom.half_dof] == ["h"]
    ms = lg.modes(eom)
    # characteristic polynomial of m x'' = -k1 (x - h), c h' + 50 h = k1 (x - h):
    # (m s^2 + k1)(c s + 50 + k1) - k1^2 = 0
    roots = np.roots(np.polymul([2.0, 0, 800.0], [30.0, 850.0]) - np.array([0, 0, 0, 800.0**2]))
    got = sorted((mode.eigenvalue for mode in ms), key=lambda z: (z.real, z.imag))
    want = sorted((r for r in roots if r.imag >= -1e-12), key=lambda z: (z.real, z.imag))
    assert len(ms) == 2 and {mode.kind for mode in ms} == {"real", "oscillatory"}
    np.testing.assert_allclose(np.array(got), np.array(want), rtol=1e-9)
    real = next(mode for mode in ms if mode.kind == "real")
    assert real.frequency == 0 and real.damping_ratio == pytest.approx(1.0)
    assert sum(real.energy.values()) == pytest.approx(1.0)


# ----------------------------------------------------------------------------- wheelsets
def test_free_wheelset_tends_to_klingel():
    """The free conical wheelset's unstable mode: f -> V sqrt(lambda / (b r0)) / 2 pi as creep grows."""
    V, lam, b, r0 = 30.0, 0.15, 0.75, 0.46
    f_kl = V * np.sqrt(lam / (b * r0)) / (2 * np.pi)
    errs = []
    for scale in (1.0, 10.0, 100.0):
        ms = lg.modes(lg.derive(free_wheelset(scale)), {"V": V})
        unstable = [mode for mode in ms if mode.eigenvalue.real > 0]
        assert len(unstable) == 1 and unstable[0].kind == "oscillatory"
        errs.append(abs(unstable[0].frequency / f_kl - 1))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-5
    # kinematic mode shape: |psi / y| = 2 pi f / V
    ms = lg.modes(lg.derive(free_wheelset(100.0)), {"V": V})
    mode = next(mo for mo in ms if mo.eigenvalue.real > 0)
    ratio = abs(mode.shape["psi"] / mode.shape["y"])
    assert ratio == pytest.approx(2 * np.pi * f_kl / V, rel=5e-3)


def _routh_hurwitz_speed() -> float:
    d = {s.name: v for s, v in wheelset().defaults.items()}
    mw, Iw, ky, kp = d["mw"], d["Iw"], d["ky"], d["kpsi"]
    alpha, beta = 2 * d["f11"], 2 * d["f22"] * d["b"] ** 2
    a0 = ky * kp + 4 * d["f11"] * d["f22"] * d["lam"] * d["b"] / d["r0"]
    A = mw * kp + Iw * ky
    s1 = mw * beta + Iw * alpha
    s2 = alpha * kp + beta * ky
    return float(np.sqrt(s1 * s2 * alpha * beta / (s1**2 * a0 + mw * Iw * s2**2 - s1 * s2 * A)))


@pytest.fixture(scope="module")
def ws_eom():
    return lg.derive(wheelset())


def test_wheelset_critical_speed_routh_hurwitz(ws_eom):
    vc = _routh_hurwitz_speed()
    cs = lg.critical_speed(ws_eom, "V", (1.0, 500.0))
    assert cs is not None
    assert cs.speed == pytest.approx(vc, rel=1e-6)
    assert abs(cs.mode.damping_ratio) < 1e-5 and cs.mode.kind == "oscillatory"
    assert cs.frequency == pytest.approx(cs.mode.frequency) and cs.frequency > 0
    assert cs.bracket[0] <= cs.speed <= cs.bracket[1]
    # the sweep agrees: stable below, unstable above
    sw = eigen_sweep(ws_eom, "V", [0.9 * vc, 1.1 * vc])
    mr = sw.max_real()
    assert mr[0] < 0 < mr[1]
    assert min(mo.damping_ratio for mo in sw.modes[1]) < 0


def test_no_crossing_and_unknown_parameter(ws_eom):
    vc = _routh_hurwitz_speed()
    info: dict = {}
    assert lg.critical_speed(ws_eom, "V", (1.0, 0.5 * vc), info=info) is None
    assert info["reason"] == "stable"
    info = {}
    assert lg.critical_speed(ws_eom, "V", (1.5 * vc, 2 * vc), info=info) is None
    assert info["reason"] == "unstable_at_lo"
    with pytest.raises(ModelError, match=r"no parameter 'speed'.*kpsi.*V"):
        lg.critical_speed(ws_eom, "speed", (1.0, 100.0))
    with pytest.raises(ModelError, match="lo < hi"):
        lg.critical_speed(ws_eom, "V", (100.0, 1.0))
    with pytest.raises(ModelError, match="unknown parameter 'nope'"):
        lg.modes(ws_eom, {"nope": 1.0})


def test_equilibrium_under_gravity_and_no_equilibrium():
    """A mass on a cubic-hardening spring under gravity: linearised at the sag, not at q = 0;
    a force with no zero near q = 0 gives a clear error."""
    mdl = lg.Model("sag")
    t = mdl.t
    m, k, k3, g = mdl.parameters(m=1.0, k=100.0, k3=1.0e5, g=9.81)
    z = mdl.coordinates("z")
    mdl.kinetic_energy = m * z.diff(t) ** 2 / 2
    mdl.potential_energy = m * g * z + k * z**2 / 2 + k3 * z**4 / 4
    with pytest.warns(UserWarning):
        eom = lg.derive(mdl)
        eom.M
    ms = lg.modes(eom)
    zs = np.roots([1e5, 0, 100.0, 9.81]).real[np.abs(np.roots([1e5, 0, 100.0, 9.81]).imag) < 1e-9][0]
    w = np.sqrt(100.0 + 3e5 * zs**2)
    assert ms[0].natural_frequency == pytest.approx(w / (2 * np.pi), rel=1e-5)

    bad = lg.Model("no_rest")
    x = bad.coordinates("x")
    bad.kinetic_energy = x.diff(bad.t) ** 2 / 2
    bad.load("push", along=x, force=-(x**2 + 1.0))
    with pytest.warns(UserWarning):
        beom = lg.derive(bad)
        beom.M
    with pytest.raises(SimulationError, match="no static equilibrium of 'no_rest' found near q = 0"):
        lg.modes(beom)


# ----------------------------------------------------------------------------- command line
def _cli(*args) -> SimpleNamespace:
    """``python -m lagrange_gen ARGS`` in this process: returncode, stdout, stderr."""
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        rc = cli_main(list(args))
    return SimpleNamespace(returncode=rc, stdout=out.getvalue(), stderr=err.getvalue())


@pytest.fixture(scope="module")
def model_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("analysis_models")
    (d / "two_dof.py").write_text(TWO_DOF)
    (d / "ws.py").write_text(WHEELSET_FILE.format(tests=str(ROOT / "tests")))
    return d


def test_cli_modes_text_json_and_sweep(model_files, tmp_path):
    r = _cli("modes", str(model_files / "two_dof.py"))
    assert r.returncode == 0, r.stderr
    assert "2 modes" in r.stdout and "x1 50 %, x2 50 %" in r.stdout
    r = _cli("modes", str(model_files / "two_dof.py"), "--params", "k=9000", "--json")
    data = json.loads(r.stdout)
    assert data["modes"][0]["natural_frequency"] == pytest.approx(np.sqrt(900.0) / (2 * np.pi))
    png = tmp_path / "sweep.png"
    r = _cli("modes", str(model_files / "ws.py"), "--sweep", "V=10:60:10", "--plot", str(png))
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("\n") >= 7 and png.stat().st_size > 1000
    r = _cli("modes", str(model_files / "two_dof.py"), "--sweep", "V=1:2:1")
    assert r.returncode == 1 and "no parameter 'V'" in r.stderr and "Traceback" not in r.stderr
    r = _cli("modes", str(model_files / "two_dof.py"), "--sweep", "k=1:2")
    assert r.returncode == 1 and "NAME=LO:HI:STEP" in r.stderr


def test_cli_critical_speed(model_files):
    vc = _routh_hurwitz_speed()
    f = str(model_files / "ws.py")
    r = _cli("critical-speed", f, "--speed", "V", "--range", "1,500")
    assert r.returncode == 0, r.stderr
    assert f"{vc:.5g}" in r.stdout and "unstable mode" in r.stdout
    r = _cli("critical-speed", f, "--speed", "V", "--range", "1,500", "--json")
    assert json.loads(r.stdout)["speed"] == pytest.approx(vc, rel=1e-6)
    r = _cli("critical-speed", f, "--speed", "V", "--range", "1,5")
    assert r.returncode == 0 and "no critical speed in [1, 5] m/s" in r.stdout and "stays stable" in r.stdout
    r = _cli("critical-speed", f, "--speed", "V", "--range", "1,5", "--json")
    assert json.loads(r.stdout)["speed"] is None
    r = _cli("critical-speed", f, "--speed", "U", "--range", "1,5")
    assert r.returncode == 1 and "no parameter 'U'" in r.stderr and "its parameters" in r.stderr
    r = _cli("critical-speed", f, "--range", "5,1")
    assert r.returncode == 1 and "LO < HI" in r.stderr


def test_linear_point_reuse_is_consistent(ws_eom):
    """LinearPoint (lambdified once) gives the same state matrix as lg.linearize."""
    lp = LinearPoint(ws_eom)
    A, _, q = lp.state_matrix({"V": 40.0})
    lin = lg.linearize(ws_eom, {"V": 40.0})
    np.testing.assert_allclose(A, lin.A, rtol=1e-12, atol=1e-9)
    assert not np.any(q)
    assert isinstance(ModelError("x"), LagrangeGenError)


def test_module_cli_entry_point(model_files):
    """One real ``python -m lagrange_gen modes`` process (the lazy command table wiring)."""
    import os
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "lagrange_gen", "modes", str(model_files / "two_dof.py"), "--json"],
                       capture_output=True, text=True, cwd=str(ROOT), env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 0, r.stderr
    assert len(json.loads(r.stdout)["modes"]) == 2


def test_describing_function_smoothing():
    """v_eq -> v_s for small amplitudes (stuck), -> pi U / 4 (Coulomb) for large; the Coulomb law exactly."""
    from lagrange_gen.analysis import equivalent_smoothing, friction_params

    assert equivalent_smoothing(0.01, 1e-5) == pytest.approx(0.01, rel=1e-6)
    assert equivalent_smoothing(0.01, 10.0) == pytest.approx(np.pi * 10.0 / 4, rel=2e-3)
    assert equivalent_smoothing(0.01, 0.05, "coulomb") == pytest.approx(np.pi * 0.05 / 4, rel=1e-15)
    # the first harmonic of F tanh(U sin th / v_s) by brute force at U / v_s = 3
    th = np.linspace(0.0, 2 * np.pi, 200001)
    from scipy.integrate import trapezoid

    b1 = trapezoid(np.tanh(3.0 * np.sin(th)) * np.sin(th), th) / np.pi
    assert equivalent_smoothing(1.0, 3.0) == pytest.approx(3.0 / b1, rel=1e-6)
    assert friction_params(("v_f",), None, defaults={"v_f": 0.01}) == {}
    assert set(friction_params({"v_f": 0.01, "w_f": 0.02}, 0.1)) == {"v_f", "w_f"}
    with pytest.raises(ModelError, match="amplitude must be positive"):
        equivalent_smoothing(0.01, -1.0)
    with pytest.raises(ModelError, match="no value for the smoothing parameter"):
        friction_params(("v_x",), 0.1, defaults={"v_f": 0.01})


WHEELSET_NL_FILE = WHEELSET_FILE + '''
y = model.q[0]
model.element("flange", y, force=lambda d, v: 4.0e9 * d**3)
'''


@pytest.mark.slow
def test_cli_nonlinear_ramp_down(model_files, tmp_path):
    """A wheelset with a hardening lateral spring (supercritical Hopf): the ramp-down cycle dies
    at the linear critical speed (within the ramp's resolution); figure and JSON written."""
    vc = _routh_hurwitz_speed()
    f = model_files / "ws_nl.py"
    f.write_text(WHEELSET_NL_FILE.format(tests=str(ROOT / "tests")))
    png = tmp_path / "ramp.png"
    r = _cli("critical-speed", str(f), "--range", f"{0.6 * vc},{1.3 * vc}", "--nonlinear", "y", "--steps", "14",
             "--segment", "3", "--settle", "6", "--json", "--plot", str(png))
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["speed"] == pytest.approx(vc, rel=1e-6)       # the cubic term leaves the linearisation alone
    nl = data["nonlinear"]
    assert nl["start_amplitude"] > 1e-4
    assert nl["speed"] is not None and 0.85 * vc < nl["speed"] < 1.0 * vc
    assert png.stat().st_size > 1000
