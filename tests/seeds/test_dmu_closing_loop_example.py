"""examples/dmu_closing_loop.py: the data it fits come from the nonlinear DMU car with the APU load.

The fit itself (minutes) is left to the script (``docs/studies/closing_the_loop_dmu.md``).  Here, one
compiled module and a 2.5 s run check what the record holds, against the mass line: at 50 Hz the
car body (bounce 1.1 Hz, pitch 2.3 Hz, air-mass resonance 6.7 Hz) responds as a free rigid body,
so the APU unbalance F0 = m e (2 pi 50)^2 = 1974 N at x = -3 m gives the 50 Hz acceleration
amplitude F0 / m_c at the centre and F0 / m_c + F0 x_apu x / J_c at x = -9.5 m (over bogie 2).
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow  # builds and runs the DMU example

FILE = Path(__file__).resolve().parents[2] / "examples" / "dmu_closing_loop.py"


@pytest.fixture(scope="module")
def loop():
    spec = importlib.util.spec_from_file_location("dmu_closing_loop_example", FILE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _amplitude(t, y, f):
    """Amplitude of the ``f`` line by projection over a whole number of periods."""
    c, s = np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t)
    return float(np.hypot(2 * np.mean(y * c), 2 * np.mean(y * s)))


def test_record_carries_the_apu_line_at_the_mass_line_amplitude(loop, tmp_path):
    path = tmp_path / "dmu.csv"
    facts = loop.make_data(path, seconds=2.5, rate=1000.0, speed=44.0, noise=0.0, seed=0)
    assert facts["coordinates"] == 14
    data = np.genfromtxt(path, delimiter=",", names=True)
    assert list(data.dtype.names) == ["t", "w1", "w2", "w3", "w4", *loop.CHANNELS]
    # the wheelsets see one profile, delayed by their distance at 44 m/s
    t = data["t"]
    late = t >= 0.5
    np.testing.assert_allclose(data["w3"][late], np.interp(t[late] - loop.WHEELSETS[2] / 44.0, t, data["w1"]),
                               atol=5e-6)  # linear interpolation of a 4 mm profile
    sel = t >= 0.5                                     # 2 s = 100 periods of 50 Hz
    F0 = 0.02 * (2 * np.pi * 50.0) ** 2
    mc, Jc = 33142.0, 687231.0
    centre = _amplitude(t[sel], data["acc_body_center"][sel], 50.0)
    rear = _amplitude(t[sel], data["acc_body_b2"][sel], 50.0)
    assert centre == pytest.approx(F0 / mc, rel=0.03)                    # 0.0596 m/s^2
    assert rear == pytest.approx(F0 / mc + F0 * 3.0 * 9.5 / Jc, rel=0.03)  # 0.1414 m/s^2
    assert _amplitude(t[sel], data["acc_body_center"][sel], 37.0) < 0.1 * centre   # a line, not broadband
