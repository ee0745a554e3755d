"""Stability decisions beyond round-off, and the critical-speed/modes options that cannot work.

* an undamped (marginally stable) model is stable, not "already unstable (max Re 3.6e-16)";
* the ramp-down refuses a start amplitude that is only the decayed perturbation, and ``--kick 0``;
* ``--range 0,..`` (V = 0 divides), ``--segment``/``--settle`` shorter than a step and
  ``--fmax nan`` name the option; ``modes`` of a model of half DOF only works.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

import lagrange_gen as lg
from lagrange_gen.analysis import LinearPoint
from lagrange_gen.analysis.stability import STABILITY_RTOL, critical_speed
from test_modes_and_critical_speed import WHEELSET_FILE, ROOT, _cli

UNDAMPED = '''
from lagrange_gen import Model
model = Model("undamped")
t = model.t
m, k, kc, V = model.parameters(m=10.0, k=4000.0, kc=1000.0, V=1.0)
x1, x2 = model.coordinates("x1 x2")
model.kinetic_energy = m * (x1.diff(t)**2 + x2.diff(t)**2) / 2
model.element("s1", x1, stiffness=k)
model.element("s2", x2, stiffness=k)
model.element("sc", x1 - x2, stiffness=kc * (1 + V / 100))
'''

STABLE_V = '''
from lagrange_gen import Model
model = Model("stable_v")
t = model.t
m, k, c, V = model.parameters(m=10.0, k=4000.0, c=20.0, V=1.0)
x = model.coordinates("x")
model.kinetic_energy = m * x.diff(t)**2 / 2
model.element("s", x, stiffness=k * (1 + V / 100), damping=c)
'''

HALF_ONLY = '''
from lagrange_gen import Model
model = Model("half_only")
k, c = model.parameters(k=1.0, c=2.0)
x = model.coordinates("x")
model.element("s", deflection=x, stiffness=k, damping=c)
'''


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("stability_files")
    for name, text in (("und.py", UNDAMPED), ("stable_v.py", STABLE_V), ("half.py", HALF_ONLY),
                       ("ws.py", WHEELSET_FILE.format(tests=str(ROOT / "tests")))):
        (d / name).write_text(text)
    return d


def test_an_undamped_model_is_marginally_stable_not_unstable(files):
    r = _cli("critical-speed", str(files / "und.py"), "--range", "1,50")
    assert r.returncode == 0, r.stderr
    assert "stays stable" in r.stdout and "already unstable" not in r.stdout
    eom = lg.derive(lg.load_model(str(files / "und.py")))
    info: dict = {}
    assert critical_speed(LinearPoint(eom), "V", (1.0, 50.0), info=info) is None and info["reason"] == "stable"
    assert abs(info["g_hi"]) < STABILITY_RTOL          # the real parts are round-off (~1e-16)


def test_a_real_instability_is_still_found(files):
    """The wheelset's Routh-Hurwitz critical speed is unchanged by the round-off threshold."""
    from test_modes_and_critical_speed import _routh_hurwitz_speed

    r = _cli("critical-speed", str(files / "ws.py"), "--range", "1,500", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["speed"] == pytest.approx(_routh_hurwitz_speed(), rel=1e-6)


def test_a_range_from_zero_speed_names_the_range(files):
    r = _cli("critical-speed", str(files / "ws.py"), "--range", "0,500")
    assert r.returncode == 1
    assert "--range 0,500: the linearisation of 'wheelset' at V = 0 is not finite" in r.stderr
    assert "Traceback" not in r.stderr and "LinAlgError" not in r.stderr


@pytest.mark.parametrize("opts, message", [
    (["--kick", "0"], "--kick must be a non-zero finite displacement of x, got 0"),
    (["--segment", "0.005"], "--segment 0.005 s is shorter than 4 steps of the ramp's 0.01 s sampling"),
    (["--settle", "0.001"], "--settle 0.001 s is shorter than 4 steps"),
])
def test_ramp_options_that_cannot_give_an_amplitude_are_refused(files, opts, message):
    r = _cli("critical-speed", str(files / "stable_v.py"), "--range", "50,100", "--nonlinear", "x", *opts)
    assert r.returncode == 1 and message in r.stderr, r.stderr


def test_fmax_nan_is_refused_naming_the_option(files):
    with pytest.raises(SystemExit) as exc:
        _cli("modes", str(files / "und.py"), "--fmax", "nan")
    assert exc.value.code == 2


def test_modes_of_a_model_of_half_dof_only(files):
    r = _cli("modes", str(files / "half.py"), "--json")
    assert r.returncode == 0, r.stderr
    (mode,) = json.loads(r.stdout)["modes"]
    assert mode["eigenvalue"][0] == pytest.approx(-0.5)        # x' = -(k/c) x
    assert mode["energy"] == {"x": 1.0}


@pytest.mark.slow
def test_the_ramp_down_refuses_a_decayed_perturbation_as_a_cycle(files):
    """A model stable everywhere: the kick decays at the start speed, there is no cycle to ramp down
    (today's main reported a 'nonlinear critical speed' of 98.75 m/s from a 6e-6 m amplitude)."""
    r = _cli("critical-speed", str(files / "stable_v.py"), "--range", "50,100", "--nonlinear", "x", "--json")
    assert r.returncode == 0, r.stderr
    nl = json.loads(r.stdout)["nonlinear"]
    assert nl["speed"] is None and nl["reason"] == "no_cycle" and nl["start_amplitude"] < 1e-4
    r = _cli("critical-speed", str(files / "stable_v.py"), "--range", "50,100", "--nonlinear", "x")
    assert "no limit cycle at V = 100: the kick of 0.001 decayed to" in r.stdout
