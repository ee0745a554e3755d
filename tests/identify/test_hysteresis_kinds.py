"""Hysteresis kinds with an internal state: ``bouc_wen`` and ``jenkins``.

Records are simulated (adaptive DOPRI5, tight tolerances) from the force-driven mass on a spring
and damper of ``tests/_holds.py`` with the effect attached to the model object at the spring
(``attach``, what ``fit`` compiles), 1 % noise.  ``fit`` must name exactly that kind at ``spring``,
with its identifiable parameters within 5 %, the NRMSE at the noise floor, and no stand-in (an
``input_delay`` of the measured force, a cubic stiffness) of its own.  The closed-form checks of
the laws (the loops they trace) are quick; the recoveries run ``fit`` in full (``slow``).
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import sympy as sp
from scipy.signal import butter, lfilter

import lagrange_gen as lg
from lagrange_gen.identify import identify, write_report
from lagrange_gen.identify.effects import KINDS, At, Candidate, attach

from _holds import TRUE, model_file
from _records import write_record

N, DT, NOISE = 3000, 0.005, 0.01


def _loop(kind: str, p: dict, d: np.ndarray) -> np.ndarray:
    """The kind's force along the deflection history ``d`` (explicit Euler on a fine grid of ``d``)."""
    k = KINDS[kind]
    s_, v_ = sp.symbols("s v")
    at = At(d=sp.Symbol("d"), v=v_, s=(s_,))
    ps = {key: sp.Float(val) for key, val in p.items()}
    rate = sp.lambdify((s_, v_), k.state_laws(ps, {}, at)[0])
    force = sp.lambdify((s_, sp.Symbol("d")), k.law(ps, {}, at))
    s, out = 0.0, []
    for i in range(1, d.size):
        dd = d[i] - d[i - 1]
        s += rate(s, dd) if dd else 0.0  # the law is rate independent: ds = rate(s, dd) for a step dd
        out.append(force(s, d[i]))
    return np.array(out)


def test_bouc_wen_softens_and_stiffens():
    """Loading from rest: the tangent of the hysteretic branch ``alpha (1 - (bg + bd) s)`` falls (softening)
    or rises (stiffening); the element's own stiffness stays the initial one (the added force starts at 0)."""
    d = np.linspace(0.0, 0.02, 20001)
    soft = _loop("bouc_wen", {"alpha": 1000.0, "beta_gamma": 50.0, "beta_delta": 25.0}, d) + 1000.0 * d[1:]
    stiff = _loop("bouc_wen", {"alpha": 1000.0, "beta_gamma": 25.0, "beta_delta": -75.0}, d) + 1000.0 * d[1:]
    # closed form of the loading branch: s = (1 - exp(-c d))/c with c = bg + bd
    for F, c in ((soft, 75.0), (stiff, -50.0)):
        want = 1000.0 * (1.0 - np.exp(-c * d[1:])) / c
        assert np.allclose(F, want, rtol=2e-3, atol=1e-6)
    assert soft[-1] < 1000.0 * 0.02 < stiff[-1]


def test_jenkins_is_elastoplastic():
    """Up to the slip deflection the spring; then the slip force; unloading elastic from the turning point."""
    delta, kj = 0.004, 2.0e4
    up = np.linspace(0.0, 0.02, 40001)
    down = np.linspace(0.02, 0.0, 40001)[1:]
    d = np.concatenate([up, down])
    F = _loop("jenkins", {"stiffness": kj, "slip_deflection": delta}, d) + kj * d[1:]  # the element's k = k_J
    assert F[np.searchsorted(up, 0.001) - 1] == pytest.approx(kj * 0.001, rel=1e-3)  # stuck
    assert F[up.size - 2] == pytest.approx(kj * delta, rel=0.02)  # slipping at the slip force
    i = up.size - 1 + np.searchsorted(-down, -0.016)  # 4 mm back from the turning point: elastic unloading
    assert F[i] == pytest.approx(kj * delta - kj * 0.004, abs=0.05 * kj * delta)
    rep = Candidate("jenkins", ("e",), {}).report_params({"stiffness": kj, "slip_deflection": delta})
    assert rep == {"stiffness": kj, "slip_force": kj * delta, "slip_deflection": delta}


def _force(seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(N) * DT
    rng = np.random.default_rng(seed)
    b, a = butter(2, 2 * 6.0 * DT)
    u = lfilter(b, a, rng.standard_normal(N))
    return t, 10.0 * u / np.std(u)


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    d = tmp_path_factory.mktemp("hyst")
    mp = model_file(d)
    t, u = _force()
    r = lg.simulate(lg.build(lg.derive(lg.load_model(mp))), t, {"u": u}, params=TRUE, rtol=1e-9, atol=1e-12)
    return {"dir": d, "model": mp, "t": t, "u": u, "d_rms": float(np.sqrt(np.mean(np.asarray(r.outputs["pos"]) ** 2)))}


def _record(base, kind: str, truth: dict, path):
    m = lg.load_model(base["model"])
    attach(m, Candidate(kind, ("spring",), {}, label="spring_truth"), truth)
    r = lg.simulate(lg.build(lg.derive(m)), base["t"], {"u": base["u"]}, params=TRUE, rtol=1e-9, atol=1e-12)
    rng = np.random.default_rng(7)
    cols = {"t": base["t"], "u": base["u"]}
    for c in ("pos", "vel"):
        y = np.asarray(r.outputs[c])
        cols[c] = y + NOISE * np.std(y) * rng.standard_normal(y.size)
    return write_record(path, cols)


def _fit(base, kind, truth, tmp_path):
    rec = _record(base, kind, truth, tmp_path / "d.csv")
    o = identify(str(base["model"]), [str(rec)], log=lambda m: None, max_effects=2)
    rep = json.loads((write_report(o, tmp_path / "fit") / "report.json").read_text())
    return o, rep


def _check(rep, kind, want: dict):
    assert [(e["kind"], e["site"]) for e in rep["effects"]] == [(kind, "spring")], rep["effects"]
    got = rep["effects"][0]["params"]
    for key, val in want.items():
        assert got[key] == pytest.approx(val, rel=0.05), (key, got, want)
    for n, v in TRUE.items():
        assert rep["after"]["params"][n] == pytest.approx(v, rel=0.01)
    assert rep["after"]["nrmse_total"] < 1.1 * NOISE


@pytest.mark.slow
@pytest.mark.parametrize("case,bg,bd", [("softening", 1.0, 0.5), ("stiffening", 0.5, -1.2)])
def test_bouc_wen_found_at_its_element(base, tmp_path, case, bg, bd):
    dr = base["d_rms"]
    truth = {"alpha": 400.0, "beta_gamma": bg / dr, "beta_delta": bd / dr}
    _, rep = _fit(base, "bouc_wen", truth, tmp_path)
    _check(rep, "bouc_wen", truth)
    assert (truth["beta_gamma"] + truth["beta_delta"] > 0) == (case == "softening")


@pytest.mark.slow
def test_jenkins_found_at_its_element_and_augmented_file_reproduces_it(base, tmp_path):
    dr = base["d_rms"]
    truth = {"stiffness": 600.0, "slip_deflection": 0.4 * dr}
    o, rep = _fit(base, "jenkins", truth, tmp_path)
    _check(rep, "jenkins", {**truth, "slip_force": 600.0 * 0.4 * dr})
    # model_augmented.py (written source) derives to the fitted model made of objects (declared file,
    # fitted values, the effects attached), term for term
    written = lg.load_model(tmp_path / "fit" / "model_augmented.py")
    obj = lg.load_model(base["model"])
    for n in o.free:
        obj.parameter_info[n].value = float(o.after.values[n])
    for step in o.steps:
        attach(obj, step.scored.cand, step.values, free=True)
    ew, eo = lg.derive(written), lg.derive(obj)
    assert ew.mass == eo.mass and list(ew.forcing) == list(eo.forcing) and ew.outputs == eo.outputs
    assert ew.parameter_vector() == pytest.approx(eo.parameter_vector(), rel=1e-12)
    assert math.isclose(written.parameter_info["spring_jenkins_stiffness"].value, rep["effects"][0]["params"]["stiffness"])


def test_a_measured_force_has_no_delay_of_its_own(tmp_path):
    """``input_delay`` acts only where a rig can deliver an input late: a kinematic input, or one the
    model names in ``model.input_delays``; the force of a force-driven rig is neither (a hysteretic
    force-driven record used to get an ``input_delay`` of its own)."""
    from lagrange_gen.identify.effects.superset import delayable_inputs

    assert delayable_inputs(lg.load_model(model_file(tmp_path))) == []
    assert delayable_inputs(lg.load_model(model_file(tmp_path, delayable=True))) == ["u"]
    src = '''from lagrange_gen import Model
model = Model("lg_base_input")
t = model.t
m, k = model.parameters(m=1.0, k=100.0)
x = model.coordinate("x")
w, f = model.inputs("w f")
model.kinetic_energy = m*x.diff(t)**2/2
model.element("spring", deflection=x - w, stiffness=k)
model.load("push", along=x, force=f)
model.output("pos", x)
'''
    p = tmp_path / "base.py"
    p.write_text(src)
    assert delayable_inputs(lg.load_model(p)) == ["w"]
